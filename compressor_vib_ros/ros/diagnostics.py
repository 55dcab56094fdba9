"""Condition monitoring on the virtual compressor: spectra and ``/diagnostics``.

* ``housing/spectrum`` (std_msgs/Float64MultiArray), every ``spectrum_period``: Welch spectrum of
  the first accelerometer. The array is ``(1 + 3) x bins`` row-major: row 0 holds every bin's
  frequency [Hz], rows 1-3 the x, y, z values (peak amplitude [m/s^2] or ASD
  [m/s^2/sqrt(Hz)]). ``layout.dim[0].label`` names the rows, scaling, window, resolution and
  ENBW, so a consumer needs nothing but the message.
* ``/diagnostics`` (diagnostic_msgs/DiagnosticArray), every ``diagnostics_period``: machine state
  (stopped / starting / running / stopping), speed, line frequency, RMS per axis and the 1x/2x/3x
  order amplitudes per axis over the last period, plus whatever the caller adds (the node:
  real-time lag, overruns, rejected inputs, bag file and size).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ..model.params import SpectrumSettings
from ..model.plant import Plant, PlantBlock
from ..model.schema import param
from ..model.spectrum import SpectrumAnalyzer, order_amplitudes, rms, to_rows
from .streams import Batch, stamps

ORDERS = (1, 2, 3)
LEVELS = {'OK': DiagnosticStatus.OK, 'WARN': DiagnosticStatus.WARN, 'ERROR': DiagnosticStatus.ERROR,
          'STALE': DiagnosticStatus.STALE}


@dataclass(frozen=True, kw_only=True)
class MonitorSettings:
    """Periods of the spectrum and diagnostics topics, and the spectrum's settings."""

    spectrum_period: float = param(0.5, unit='s', lo=0.05, hi=3600.0, desc='period of housing/spectrum')
    diagnostics_period: float = param(1.0, unit='s', lo=0.1, hi=3600.0, desc='period of /diagnostics')
    spectrum: SpectrumSettings = field(default_factory=SpectrumSettings,
                                       metadata={'section': SpectrumSettings, 'desc': 'Welch spectrum settings'})


def machine_state(plant: Plant) -> str:
    """tripped / stalled / starting / running / stopping / stopped from the motor and the shaft."""
    if plant.tripped:
        return 'tripped'
    if plant.stalled and plant.motor_on:
        return 'stalled'
    sim, motor = plant.sim, plant.comp.motor
    w = abs(sim.state.w)
    running = 4.0 * math.pi * sim.line_frequency / motor.poles * (1.0 - 2.0 * motor.rated_slip)
    if sim.motor_on:
        return 'running' if w >= running else 'starting'
    return 'stopping' if w > 0.01 * running else 'stopped'


class Monitor:
    """Spectrum and diagnostics publisher logic over the plant's first accelerometer."""

    def __init__(self, plant: Plant, settings: MonitorSettings, t0_ns: int = 0, name: str = 'compressor'):
        self.plant, self.settings, self.t0_ns, self.name = plant, settings, int(t0_ns), name
        sensors = list(plant.sensor_models.values())
        self.sensor = sensors[0] if sensors else None
        self.analyzer = (SpectrumAnalyzer(settings.spectrum, self.sensor.spec.output_rate)
                         if self.sensor else None)
        self._window: list[tuple[np.ndarray, np.ndarray]] = []  # (samples, crank angles) this period
        self._next_spectrum = settings.spectrum_period
        self._next_diag = settings.diagnostics_period
        self.last_summary: dict[str, float | str] = {}   # of the latest diagnostics message

    def set_periods(self, spectrum_period: float, diagnostics_period: float) -> None:
        """New periods from now on: the next message is due at most one new period from now."""
        s, now = self.settings, self.plant.time
        if (spectrum_period, diagnostics_period) == (s.spectrum_period, s.diagnostics_period):
            return
        self.settings = MonitorSettings(spectrum_period=spectrum_period, diagnostics_period=diagnostics_period,
                                        spectrum=s.spectrum)
        self._next_spectrum = min(self._next_spectrum, now + spectrum_period)
        self._next_diag = min(self._next_diag, now + diagnostics_period)

    def topics(self) -> list[tuple[str, str]]:
        out = [('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray')]
        return out + ([('housing/spectrum', 'std_msgs/msg/Float64MultiArray')] if self.sensor else [])

    def batches(self, pb: PlantBlock,
                status: Callable[[], tuple[dict[str, str], str]] | None = None) -> list[Batch]:
        """Spectrum and diagnostics messages due by the end of this block.

        ``status`` returns the caller's extra diagnostics values and the level ('OK', 'WARN',
        'ERROR'); it is called only when a diagnostics message is due.
        """
        self._collect(pb)
        now = self.plant.time
        stamp = int(stamps(self.t0_ns, np.array([self.plant.sim.state.step]), 1.0 / self.plant.sim.h)[0])
        out = []
        if self.analyzer is not None and now + 1e-12 >= self._next_spectrum:
            self._next_spectrum += self.settings.spectrum_period * math.floor(
                1 + (now - self._next_spectrum) / self.settings.spectrum_period)
            if self.analyzer.ready:
                out.append(Batch('housing/spectrum', 'std_msgs/msg/Float64MultiArray', np.array([stamp]),
                                 [serialize_message(self.spectrum_message())]))
        if now + 1e-12 >= self._next_diag:
            self._next_diag += self.settings.diagnostics_period * math.floor(
                1 + (now - self._next_diag) / self.settings.diagnostics_period)
            extra, level = status() if status is not None else ({}, 'OK')
            msg = self.diagnostics_message(stamp, extra, level)
            out.append(Batch('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', np.array([stamp]),
                             [serialize_message(msg)]))
            self._window.clear()
        return out

    def _collect(self, pb: PlantBlock) -> None:
        if self.sensor is None:
            return
        samples = pb.sensors[self.sensor.spec.name]
        if len(samples.data) == 0:
            return
        self.analyzer.push(samples.data)
        rows = (samples.first + np.arange(len(samples.data))) * self.sensor.decimation - pb.block.index[0]
        inside = rows >= 0  # sample 0 (the state at t = 0) precedes the first block's steps
        self._window.append((samples.data[inside], pb.block.shaft[rows[inside], 0]))

    def spectrum_message(self) -> Float64MultiArray:
        """The latest spectrum as a self-describing Float64MultiArray (see the module docstring)."""
        spec = self.analyzer.compute()
        rows = to_rows(spec)
        label = (f'rows: frequency_hz, x, y, z [{spec.unit}]; scaling={spec.scaling}; window={spec.window}; '
                 f'resolution_hz={spec.resolution_hz:.6g}; enbw_hz={spec.enbw_hz:.6g}; averages={spec.segments}')
        n_rows, n_bins = rows.shape
        msg = Float64MultiArray()
        msg.layout.dim = [MultiArrayDimension(label=label, size=n_rows, stride=n_rows * n_bins),
                          MultiArrayDimension(label='bin', size=n_bins, stride=n_bins)]
        msg.data = rows.ravel().tolist()
        return msg

    def summary(self) -> dict[str, float | str]:
        """State, speed, line frequency, RMS and order amplitudes over the current period."""
        sim = self.plant.sim
        out: dict[str, float | str] = {'state': machine_state(self.plant), 'motor_on': str(self.plant.motor_on).lower(),
                                       'motor_energised': str(sim.motor_on).lower(),
                                       'faults': _faults_text(self.plant.description.faults),
                                       'suction_pressure_pa': float(sim.pressures[0]),
                                       'discharge_pressure_pa': float(sim.pressures[1]),
                                       'speed_hz': sim.state.w / (2 * math.pi), 'line_frequency_hz': sim.line_frequency}
        if not self._window:
            return out
        y = np.vstack([w[0] for w in self._window])
        beta = np.concatenate([w[1] for w in self._window])
        for axis, value in zip('xyz', rms(y)):
            out[f'rms_{axis}_ms2'] = float(value)
        turn = np.diff(beta)
        monotonic = np.all(turn > 0) or np.all(turn < 0)  # orders are undefined while the shaft rocks
        amps = order_amplitudes(y, beta, ORDERS) if monotonic else np.full((len(ORDERS), 3), np.nan)
        for k, row in zip(ORDERS, amps):
            for axis, value in zip('xyz', row):
                out[f'order{k}_{axis}_ms2'] = float(value)
        return out

    def diagnostics_message(self, stamp_ns: int, extra: dict[str, str], level: str) -> DiagnosticArray:
        summary = self.last_summary = self.summary()
        status = DiagnosticStatus(level=LEVELS[level], name=f'{self.name}: virtual compressor',
                                  message=str(summary['state']), hardware_id='compressor_vib_ros')
        status.values = [KeyValue(key=k, value=_fmt(v)) for k, v in (summary | extra).items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(stamp_ns, 1_000_000_000)
        return msg


def _faults_text(faults) -> str:
    """Active faults, e.g. ``spring[0] x0.5; unbalance -30%`` ('none' when healthy)."""
    def one(f):
        if f.kind in ('spring', 'foot'):
            return f'{f.kind}[{f.index}] x{f.factor:g}'
        if f.kind == 'unbalance':
            return f'unbalance {100 * f.counterweight_error:+.0f}%'
        if f.kind == 'bearing':
            return f'bearing friction x{f.factor:g}' + (f', noise {f.noise_force:g} N' if f.noise_force else '')
        if f.kind == 'valve_leak':
            return f'{f.valve} valve leak {f.leak_time:g} s'
        if f.kind == 'tube_rattle':
            return f'tube_rattle gap {1e6 * f.gap:g} um, {f.contact_stiffness:g} N/m'
        return f'tube_contact {f.stiffness:g} N/m'
    return '; '.join(one(f) for f in faults) or 'none'


def _fmt(value) -> str:
    return f'{value:.6g}' if isinstance(value, float) else str(value)
