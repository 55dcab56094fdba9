"""runtime/timebase.py: the compiled stamps against the NumPy expression they replaced."""

import numpy as np
import pytest

from compressor_vib_ros.runtime import timebase

CASES = ((20000.0, 1_700_000_000_123_456_789), (3.0, 7), (1.6e9, 0), (2e9, 5), (4e8, -1234))


@pytest.mark.parametrize('rate, t0', CASES)
def test_stamps_and_split_are_the_numpy_expression_bit_for_bit(rate, t0):
    """The same double product, rounded half to even (rates 1.6e9, 2e9 and 4e8 put index
    products on halves), far from and below zero; sec and nanosec as NumPy's floor divmod.
    """
    rng = np.random.default_rng(5)
    index = np.concatenate([np.arange(5000), rng.integers(0, 1 << 32, 5000)])
    expected = t0 + np.round(index.astype(np.float64) * (1e9 / rate)).astype(np.int64)
    split = np.full((len(index), 4), 0.5)
    st = timebase.stamps(t0, index, rate, split=split)
    assert st.dtype == np.int64 and np.array_equal(st, expected)
    assert np.array_equal(timebase.stamps(t0, index, rate), expected)
    sec, nsec = np.divmod(expected, 1_000_000_000)
    assert np.array_equal(split[:, 0], sec) and np.array_equal(split[:, 1], nsec)
    assert (split[:, 2:] == 0.5).all()  # the caller's columns untouched


def test_a_split_of_the_wrong_shape_is_refused():
    with pytest.raises(ValueError, match='split must be'):
        timebase.stamps(0, np.arange(3), 2000.0, split=np.empty((2, 2)))
    with pytest.raises(ValueError, match='split must be'):
        timebase.stamps(0, np.arange(3), 2000.0, split=np.empty((3, 1)))
