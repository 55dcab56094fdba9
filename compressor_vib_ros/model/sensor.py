"""Streaming accelerometer model: mount-point kinematics at the internal rate -> sensor samples.

Signal chain for every block handed to :meth:`AccelerometerModel.process`:

1. **Specific force** (REP 145) ``f = a - g`` in O_ref, ``g = (0, 0, -9.80665) m/s^2`` when
   ``spec.gravity``, seen from the sensor::

       f_sensor = R_s^T R_b^T f,   R_b^T f ~= f - tilt x f   (first order in the tilt of the
                                                             body, housing or kit, the sensor is
                                                             fixed to)

   ``R_s`` is the sensor orientation ``spec.rpy`` (roll, pitch, yaw about the fixed x, y, z axes,
   REP 103: ``R_s = Rz(yaw) Ry(pitch) Rx(roll)``). A still, level sensor reads
   ``(0, 0, +9.80665)``. The tilt term varies in time and is applied at the internal rate;
   ``R_s`` is constant, so it commutes with the (linear, time-invariant) filter and is applied
   after decimation.
2. **Anti-alias low-pass** at the internal rate (:func:`antialias_sos`): Chebyshev type II,
   monotonic passband, equiripple stop band. With the defaults (output 2 kHz, internal 20 kHz),
   measured on a dense grid: loss <= 0.1 dB up to 0.4 fs_out (800 Hz) and < 1e-7 dB up to
   0.2 fs_out (400 Hz, where the compressor's 1x..5x orders lie); -3 dB at 0.455 fs_out; >= 60 dB
   attenuation from 0.6 fs_out (1.2 kHz) up to the internal Nyquist frequency, so whatever
   aliases into [0, 0.4 fs_out] is at least 60 dB down. Order 10 (5 sections). The filter delays
   the signal by :attr:`AccelerometerModel.group_delay_s` (0.712 ms at DC with the defaults;
   0.714 ms at 58.5 Hz, 0.775 ms at 300 Hz). It filters the deviation from the very first
   sample, so a constant input (gravity) passes exactly, with no start-up transient (the same as
   starting from ``sosfilt_zi`` scaled by the first sample, without its rounding).
3. **Decimation** by ``D = internal_rate / output_rate``: output sample ``k`` is the filtered
   value at internal sample ``k D`` counted from the first sample fed since construction/reset.
4. **Sensor noise** at the output rate, drawn per emitted sample in order from
   ``Generator(PCG64(seed))`` (6 normals per sample: 3 white, 3 random-walk increments)::

       y_k = x_k + bias + w_k + sigma n_k,     sigma = noise_density sqrt(fs_out / 2)
       w_k = w_{k-1} + sigma_w m_k,            sigma_w = bias_random_walk / sqrt(2 fs_out),
                                               w_{-1} = 0

   Both densities are one-sided (datasheet convention): white noise of density ``N`` spread
   over [0, fs_out/2] has variance ``N^2 fs_out / 2``; a random walk driven by a rate of one-sided
   density ``K`` grows its variance as ``K^2 t / 2``. (Kalibr/RotorS use the two-sided
   ``sigma = N sqrt(fs)``: multiply their N and K by sqrt(2) to get ours.)
5. **Clip** to ``+-range``, then **quantise** to multiples of ``resolution`` (0: none), with the
   codes limited to ``+-floor(range / resolution)`` so the output stays within the range.

Steps 1-5 run as one compiled pass per block (:mod:`.sensor_chain`; the filter computes what
``scipy.signal.sosfilt`` computes, bit for bit, and the normals are drawn from the generator
before the pass, in the order above). The model carries all state (filter, offset, random
walk, RNG, sample phase) between calls: any split of the input into blocks gives bit-identical
output.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import signal
from scipy.spatial.transform import Rotation

from . import params, sensor_chain, snapshot
from .sampling import require_decimation

STANDARD_GRAVITY = 9.80665  # m/s^2


def antialias_sos(spec: params.Accelerometer, internal_rate: float) -> np.ndarray:
    """Anti-alias filter at ``internal_rate`` [Hz] as second-order sections, DC gain exactly 1.

    Chebyshev II of the lowest order meeting: loss <= ``antialias_ripple`` dB below
    ``antialias_passband * output_rate`` and >= ``antialias_attenuation`` dB above
    ``antialias_stopband * output_rate``. With no decimation (output rate = internal rate)
    nothing can alias and the filter is the identity section.
    """
    if round(internal_rate / spec.output_rate) == 1:
        return np.array([[1.0, 0.0, 0.0, 1.0, 0.0, 0.0]])
    sos = signal.iirdesign(
        spec.antialias_passband * spec.output_rate,
        spec.antialias_stopband * spec.output_rate,
        spec.antialias_ripple,
        spec.antialias_attenuation,
        ftype='cheby2',
        output='sos',
        fs=internal_rate,
    )
    sos[0, :3] /= np.prod(sos[:, :3].sum(axis=1) / sos[:, 3:].sum(axis=1))
    return sos


def dc_group_delay(sos: np.ndarray) -> float:
    """Group delay at 0 Hz of a cascade of sections [samples].

    For ``H = B(z^-1) / A(z^-1)``: ``tau(0) = sum k b_k / sum b_k - sum k a_k / sum a_k``, summed
    over the sections (a ramp ``n`` comes out, in steady state, as ``n - tau(0)``).
    """
    k = np.arange(3.0)
    b, a = sos[:, :3], sos[:, 3:]
    return float(np.sum(b @ k / b.sum(axis=1) - a @ k / a.sum(axis=1)))


class AccelerometerModel:
    """One accelerometer: streaming specific force -> filtered, decimated, noisy samples.

    :param spec: the sensor's parameters (``params.Accelerometer``).
    :param internal_rate: rate of the kinematics fed to :meth:`process` [Hz]; ``spec.output_rate``
        must divide it.
    :param seed: seed of the sensor's noise generator.
    """

    def __init__(self, spec: params.Accelerometer, internal_rate: float, seed: int = 0):
        self._decimation = require_decimation('output_rate', internal_rate, spec.output_rate)
        self._spec, self._seed = spec, seed
        self._sos = antialias_sos(spec, internal_rate)
        self._group_delay_s = dc_group_delay(self._sos) / internal_rate
        self._gravity = STANDARD_GRAVITY if spec.gravity else 0.0
        self._sigma = spec.noise_density * math.sqrt(spec.output_rate / 2.0)
        self._sigma_walk = spec.bias_random_walk / math.sqrt(2.0 * spec.output_rate)
        top = math.floor(spec.range / spec.resolution * (1.0 + 1e-12)) if spec.resolution else 0
        self._rot_errors = (  # R_s, and sensor_chain's (bias, sigma, sigma_walk, range, res, top)
            Rotation.from_euler('xyz', spec.rpy).as_matrix(),
            np.array(
                [*spec.bias, self._sigma, self._sigma_walk, spec.range, spec.resolution, top]
            ),
        )
        self.reset()

    SNAPSHOT_FIELDS = (
        '_zi',
        '_offset',
        '_walk',
        '_rng',
        '_fed',
        '_emitted',
    )  # filter, noise, counters

    def snapshot(self) -> dict:
        """Filter, noise generator and sample counters now (:mod:`.snapshot`)."""
        return snapshot.capture(self, self.SNAPSHOT_FIELDS)

    def restore(self, saved: dict) -> None:
        """Back to a :meth:`snapshot`: the same input gives the same samples again."""
        snapshot.restore(self, saved)

    @property
    def spec(self) -> params.Accelerometer:
        """The sensor's parameters."""
        return self._spec

    def reset(self):
        """Forget all history: the next sample fed is internal sample 0, the noise restarts."""
        self._zi = np.zeros((len(self._sos), 3, 2))
        self._offset = None
        self._walk = np.zeros(3)
        self._rng = np.random.Generator(np.random.PCG64(self._seed))
        self._fed = 0
        self._emitted = 0

    @property
    def decimation(self) -> int:
        """Internal samples per output sample, ``internal_rate / output_rate``."""
        return self._decimation

    @property
    def samples_emitted(self) -> int:
        """Output samples returned since construction/reset."""
        return self._emitted

    @property
    def group_delay_s(self) -> float:
        """Low-frequency (0 Hz) group delay of the anti-alias filter [s]."""
        return self._group_delay_s

    @property
    def filter_sos(self) -> np.ndarray:
        """The anti-alias filter (second-order sections at the internal rate), a copy."""
        return self._sos.copy()

    def linear_acceleration_covariance(self) -> tuple:
        """Row-major 3x3 covariance of one output sample [(m/s^2)^2] (sensor_msgs/Imu, REP 145).

        Diagonal ``sigma^2 + resolution^2 / 12`` (white noise over [0, fs_out/2] plus uniform
        quantisation error); the axes' noises are independent. The constant bias and the bias
        random walk are not part of it. An ideal sensor gives all zeros, which sensor_msgs/Imu
        reads as "covariance unknown".
        """
        var = self._sigma**2 + self._spec.resolution**2 / 12.0
        return tuple(float(v) for v in (np.eye(3) * var).ravel())

    def process(self, accel: np.ndarray, tilt: np.ndarray) -> np.ndarray:
        """Feed N internal-rate samples; return the M sensor samples they complete.

        :param accel: (N, 3) acceleration of the mount point in O_ref (world, z up) [m/s^2].
        :param tilt: (N, 3) small rotation vector of the body it is fixed to [rad] (projects
            gravity).
        :returns: (M, 3) specific force in the sensor frame [m/s^2] at ``output_rate``; output
            sample k is internal sample ``k * decimation`` counted from the first sample fed
            since construction/reset (its content lags by :attr:`group_delay_s`).
        :raises ValueError: wrong shapes or non-finite values (the model state is unchanged).
        """
        accel, tilt = self._checked(accel, tilt)
        if self._offset is None:
            if len(accel) == 0:
                return np.empty((0, 3))
            self._offset = np.empty(3)
            sensor_chain.body_force(accel, tilt, self._gravity, 0, self._offset)
        first = -self._fed % self._decimation
        out = np.empty((len(range(first, len(accel), self._decimation)), 3))
        noisy = self._sigma > 0.0 or self._sigma_walk > 0.0
        draws = self._rng.standard_normal((len(out) if noisy else 0, 6))
        sensor_chain.sense_block(
            accel,
            tilt,
            self._gravity,
            self._offset,
            self._sos,
            self._zi,
            first,
            self._decimation,
            self._rot_errors[0],
            self._rot_errors[1],
            self._walk,
            draws,
            out,
        )
        self._fed += len(accel)
        self._emitted += len(out)
        return out

    def _checked(self, accel, tilt) -> tuple[np.ndarray, np.ndarray]:
        accel = np.asarray(accel, dtype=float)
        tilt = np.asarray(tilt, dtype=float)
        if accel.ndim != 2 or accel.shape[1] != 3:
            raise ValueError(f'accel must have shape (N, 3), got {accel.shape}')
        if tilt.shape != accel.shape:
            raise ValueError(f'tilt must have the shape of accel {accel.shape}, got {tilt.shape}')
        row = sensor_chain.first_non_finite(accel, tilt)
        if row >= 0:
            name, arr = ('accel', accel) if not np.isfinite(accel[row]).all() else ('tilt', tilt)
            raise ValueError(
                f'{name} is not finite at row {row} of this block '
                f'(internal sample {self._fed + row}): {arr[row].tolist()}'
            )
        return accel, tilt
