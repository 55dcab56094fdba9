"""runtime/batch_spectrum.py: the offline recording's spectra against the node's streaming
analyzer (model/spectrum.py) and against scipy.signal.welch.

Tolerances. BatchSpectrum repeats the analyzer's operations on every value in the same order
(mean, window product, rfft of each segment, ``acc += re^2; acc += im^2`` segment by segment,
the same scale); only the transforms run batched. pocketfft computes every 1-D transform of a
batch with the same arithmetic, so the values come out identical here; were a batched
transform rounded differently, it would be within the FFT's error, ``O(eps log2 N)`` of the
largest coefficient: the bound used, ``64 eps`` of each channel's largest value, covers
``log2 4096 = 12`` stages with margin. scipy.signal.welch sums the segments' powers in another
order and scales the one-sided spectrum by 2 where the amplitude spectrum squares its factor 2:
``amplitude^2 = 2 Pxx`` inside, ``Pxx`` at DC and Nyquist; ``asd^2 = Pxx`` (density). Its values
differ from ours by a few ulp of the largest value per channel: ``1e-12`` relative is the bound.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from compressor_vib_ros.model.params import SpectrumSettings
from compressor_vib_ros.model.plant import Plant
from compressor_vib_ros.model.spectrum import SCIPY_WINDOWS, SpectrumAnalyzer
from compressor_vib_ros.runtime.batch_spectrum import BatchSpectrum, _amplitudes
from compressor_vib_ros.runtime.monitoring import Monitor, MonitorSettings

EPS = np.finfo(float).eps
SETTINGS = [
    SpectrumSettings(),
    SpectrumSettings(length=1024, window='flattop', averages=7, scaling='asd', detrend='none'),
    SpectrumSettings(length=256, window='rectangular', averages=1, overlap=0.0),
    SpectrumSettings(length=512, window='hann', averages=3, overlap=0.75, scaling='asd'),
]


def _signal(n: int, fs: float, seed: int) -> np.ndarray:
    """Three channels: sinusoids on and off bin centres, white noise, an offset."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) / fs
    tones = [2.0 * np.cos(2 * np.pi * 58.5 * t), 0.3 * np.sin(2 * np.pi * 117.3 * t + 1.0)]
    x = np.column_stack([tones[0], tones[1] + 9.81, tones[0] + tones[1]])
    return x + 0.05 * rng.standard_normal((n, 3))


def _within_fft_error(fast: np.ndarray, reference: np.ndarray) -> None:
    scale = reference.max(axis=1, keepdims=True)
    assert np.all(np.abs(fast - reference) <= 64 * EPS * scale)


@pytest.mark.parametrize('settings', SETTINGS, ids=lambda s: f'{s.window}-{s.length}')
def test_the_analyzers_spectra_whatever_the_blocks(settings):
    fs = 2000.0
    x = _signal(4 * settings.span + 777, fs, 1)
    batch, stream = BatchSpectrum(settings, fs), SpectrumAnalyzer(settings, fs)
    rng, at, compared = np.random.default_rng(2), 0, 0
    while at < len(x):
        n = int(rng.choice([1, 37, 500, settings.span + 3]))  # also blocks longer than a span
        block = x[at : at + n]
        batch.push(block)
        stream.push(block)
        at += len(block)
        assert batch.ready == stream.ready
        if stream.ready:
            fast, ref = batch.compute(), stream.compute()
            _within_fft_error(fast.values, ref.values)
            assert (fast.end_sample, fast.segments, fast.enbw_hz) == (
                ref.end_sample,
                ref.segments,
                ref.enbw_hz,
            )
            assert fast.frequencies is ref.frequencies or np.array_equal(
                fast.frequencies, ref.frequencies
            )
            compared += 1
    assert compared > 3


@pytest.mark.parametrize('settings', SETTINGS, ids=lambda s: f'{s.window}-{s.length}')
def test_scipy_welch_gives_the_same_spectrum(settings):
    fs = 2000.0
    x = _signal(settings.span, fs, 3)
    batch = BatchSpectrum(settings, fs)
    batch.push(x)
    ours = batch.compute().values
    _, pxx = signal.welch(
        x.T,
        fs,
        window=SCIPY_WINDOWS[settings.window],
        nperseg=settings.length,
        noverlap=settings.length - settings.hop,
        detrend='constant' if settings.detrend == 'constant' else False,
        scaling='spectrum' if settings.scaling == 'amplitude' else 'density',
        axis=-1,
    )
    if settings.scaling == 'amplitude':
        pxx[:, 1:-1] *= 2.0
    expected = np.sqrt(pxx)
    assert np.all(np.abs(ours - expected) <= 1e-12 * expected.max(axis=1, keepdims=True))


def test_bad_samples_are_refused_and_a_snapshot_restores():
    settings = SETTINGS[2]
    batch = BatchSpectrum(settings, 1000.0)
    with pytest.raises(ValueError, match='finite'):
        batch.push(np.full((4, 3), np.nan))
    with pytest.raises(ValueError, match=r'shape \(n, 3\)'):
        batch.push(np.zeros((4, 2)))
    with pytest.raises(RuntimeError, match='needs 256 samples'):
        batch.compute()
    x = _signal(3 * settings.span, 1000.0, 4)
    batch.push(x[: settings.span + 10])
    saved = batch.snapshot()
    before = batch.compute().values
    batch.push(x[settings.span + 10 :])
    assert not np.array_equal(batch.compute().values, before)
    batch.restore(saved)
    assert np.array_equal(batch.compute().values, before)


def test_an_offline_monitor_reports_what_the_nodes_does(comp):
    """The same plant blocks into the node's monitor and a recording's (offline=True): the same
    outputs come due, the spectra agree within the FFT's error and the summaries are equal up
    to the RMS's summation order (relative 1e-13).
    """
    plant = Plant(comp, seed=5)
    plant.motor_on = True
    settings = MonitorSettings(spectrum_period=0.3, diagnostics_period=0.7)
    node, offline = Monitor(plant, settings), Monitor(plant, settings, offline=True)
    spectra = 0
    for _ in range(40):
        pb = plant.advance(int(0.25 * plant.rate))
        due = node.push(pb)
        assert offline.push(pb) == due
        if due.spectrum:
            _within_fft_error(offline.spectrum().values, node.spectrum().values)
            spectra += 1
        if due.diagnostics:
            a, b = node.close_period(), offline.close_period()
            assert a.keys() == b.keys()
            for key, value in a.items():
                if isinstance(value, float):
                    assert b[key] == pytest.approx(value, rel=1e-13, abs=1e-13, nan_ok=True), key
                else:
                    assert b[key] == value
    assert spectra > 10


@pytest.mark.parametrize('segments', [1, 4, 7])
def test_compiled_amplitudes_are_the_numpy_sums_bit_for_bit(segments):
    """The compiled pass against the NumPy loop it replaced (the analyzer's): the same
    additions in the same order, so the same bits (no tolerance).
    """
    rng = np.random.default_rng(segments)
    spec = rng.standard_normal((3, segments, 2049)) + 1j * rng.standard_normal((3, segments, 2049))
    spec *= 10.0 ** rng.integers(-8, 8, spec.shape)
    scale = rng.uniform(0.5, 2.0, 2049) * 1e-7
    acc = np.zeros((3, 2049))
    for j in range(segments):
        acc += np.square(spec[:, j].real)
        acc += np.square(spec[:, j].imag)
    expected = np.sqrt(acc * scale)
    out = np.empty((3, 2049))
    _amplitudes(spec, scale, out)
    assert np.array_equal(out, expected)
