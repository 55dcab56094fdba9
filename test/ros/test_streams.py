"""ros/streams.py: the compiled pose values against the NumPy expression they replaced."""

import numpy as np

from compressor_vib_ros.ros.streams import _pose_values


def test_pose_values_are_the_numpy_expression_bit_for_bit():
    """Position copied, q = (theta/2, sqrt(max(1 - |theta/2|^2, 0))): the same products and
    sums in the same order, so the same bits; rows with |theta/2| > 1 give w = 0, a NaN
    rotation a NaN w, as np.maximum gives them.
    """
    rng = np.random.default_rng(11)
    q6 = rng.standard_normal((300, 6)) * 10.0 ** rng.integers(-12, 1, (300, 1))
    q6[:3, 3:] = [[3.0, 0.0, 0.0], [2.0, 1e-3, -1e-3], [np.nan, 0.0, 0.0]]
    half = 0.5 * q6[:, 3:6]
    expected = np.column_stack(
        [q6[:, :3], half, np.sqrt(np.maximum(1.0 - (half * half).sum(axis=1), 0.0))]
    )
    out = np.full((300, 9), 7.0)
    _pose_values(q6, out[:, 2:])
    assert np.array_equal(out[:, 2:], expected, equal_nan=True)
    assert (out[:, :2] == 7.0).all() and out[0, 8] == 0.0 and np.isnan(out[2, 8])
