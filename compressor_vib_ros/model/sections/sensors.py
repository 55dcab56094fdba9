"""The ``sensors:`` section (accelerometers) and the spectrum settings the node owns."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..schema import BOOL, CHOICE, INTEGER, NAME, VECTOR3, known, param
from .fields import position


@dataclass(frozen=True, kw_only=True)
class Accelerometer:
    """Accelerometer on the housing, or a virtual one inside on the kit (REP 145 specific force,
    gz-sensors-like noise).

    Signal chain (:mod:`~compressor_vib_ros.model.sensor`): specific force in the sensor frame at
    the internal rate -> anti-alias low-pass (Chebyshev II, specified by the ``antialias_*``
    fields relative to ``output_rate``) -> decimation -> bias + bias random walk + white noise
    -> clip to +-range -> quantise.
    """

    name: str = param(
        'housing_top', kind=NAME, unit='', desc='sensor name (topic and frame-id suffix)'
    )
    body: str = param(
        'housing',
        kind=CHOICE,
        unit='',
        choices=('housing', 'kit'),
        desc="the body it is fixed to: 'housing' (the shell, as on a test bench) or 'kit' "
        '(inside, on the block: a virtual sensor no real bench has)',
    )
    position: tuple = position('mount point on that body in O_ref (at rest)', (0.0, 0.0, 0.10))
    rpy: tuple = param(
        (0.0, 0.0, 0.0),
        kind=VECTOR3,
        unit='rad',
        lo=-math.pi,
        hi=math.pi,
        desc='sensor frame orientation (roll, pitch, yaw) relative to O_ref',
    )
    noise_density: float = param(
        0.0, unit='m/s^2/sqrt(Hz)', lo=0.0, hi=10.0, desc='white-noise density of each axis'
    )
    bias: tuple = param(
        (0.0, 0.0, 0.0),
        kind=VECTOR3,
        unit='m/s^2',
        lo=-100.0,
        hi=100.0,
        desc='constant bias per axis',
    )
    bias_random_walk: float = param(
        0.0, unit='m/s^3/sqrt(Hz)', lo=0.0, hi=10.0, desc='bias random-walk density'
    )
    range: float = param(
        160.0, unit='m/s^2', lo=1.0, hi=1e5, desc='full-scale range (output clipped to +-range)'
    )
    resolution: float = param(
        0.0, unit='m/s^2', lo=0.0, hi=10.0, desc='quantisation step (0: none)'
    )
    output_rate: float = param(2000.0, unit='Hz', lo=1.0, hi=1e5, desc='output sample rate')
    gravity: bool = param(
        True, kind=BOOL, unit='', desc='include gravity in the specific force (REP 145)'
    )
    antialias_passband: float = param(
        0.4,
        unit='1',
        lo=0.05,
        hi=0.45,
        desc='anti-alias low-pass passband edge, as a fraction of output_rate',
    )
    antialias_stopband: float = param(
        0.6,
        unit='1',
        lo=0.5,
        hi=0.95,
        desc='anti-alias stop-band edge, as a fraction of output_rate',
    )
    antialias_ripple: float = param(
        0.1, unit='dB', lo=0.001, hi=3.0, desc='largest gain loss below the passband edge'
    )
    antialias_attenuation: float = param(
        60.0, unit='dB', lo=20.0, hi=140.0, desc='smallest attenuation above the stop-band edge'
    )

    def check(self):
        if not known(self, 'antialias_passband', 'antialias_stopband'):
            return
        if self.antialias_passband + self.antialias_stopband > 1.0 + 1e-12:
            yield (
                'antialias_stopband',
                (
                    f'passband {self.antialias_passband:g} + stopband '
                    f'{self.antialias_stopband:g} must not exceed 1: content just above '
                    f'the stop-band edge would alias into the passband'
                ),
            )


@dataclass(frozen=True, kw_only=True)
class SpectrumSettings:
    """Vibration spectra of the accelerometer samples (:mod:`~compressor_vib_ros.model.spectrum`).

    Welch averaging: ``averages`` segments of ``length`` samples, consecutive segments sharing
    ``overlap`` of their samples, each windowed and Fourier transformed; the powers are averaged.
    Bin spacing = sample rate / length (0.488 Hz at 2 kHz with the default 4096 samples); one
    spectrum spans ``length + (averages - 1) * hop`` samples, ``hop = length - round(overlap *
    length)`` (10 240 samples = 5.12 s with the defaults). Owned by the node, not by
    :class:`Compressor`.
    """

    length: int = param(
        4096,
        kind=INTEGER,
        unit='samples',
        lo=256,
        hi=65536,
        desc='samples per FFT segment, a power of two (bin spacing = sample rate / length)',
    )
    window: str = param(
        'hann',
        kind=CHOICE,
        unit='',
        choices=('hann', 'flattop', 'rectangular'),
        desc="segment window: 'hann' (resolution), 'flattop' (amplitude accuracy), "
        "'rectangular' (none)",
    )
    averages: int = param(
        4,
        kind=INTEGER,
        unit='1',
        lo=1,
        hi=64,
        desc='number of segments whose powers are averaged into one spectrum',
    )
    overlap: float = param(
        0.5, unit='1', lo=0.0, hi=0.9, desc='fraction of a segment shared with the next segment'
    )
    scaling: str = param(
        'amplitude',
        kind=CHOICE,
        unit='',
        choices=('amplitude', 'asd'),
        desc="'amplitude': peak amplitude of a sinusoid [m/s^2]; 'asd': one-sided "
        'amplitude spectral density [m/s^2/sqrt(Hz)]',
    )
    detrend: str = param(
        'constant',
        kind=CHOICE,
        unit='',
        choices=('none', 'constant'),
        desc="'constant': remove each segment's mean (gravity) before windowing; "
        "'none': keep it in bin 0",
    )

    @property
    def hop(self) -> int:
        """Samples between the starts of consecutive segments."""
        return self.length - int(round(self.overlap * self.length))

    @property
    def span(self) -> int:
        """Samples one spectrum uses, ``length + (averages - 1) * hop``."""
        return self.length + (self.averages - 1) * self.hop

    def check(self):
        if known(self, 'length') and self.length & (self.length - 1):
            yield 'length', f'segment length {self.length} must be a power of two'
