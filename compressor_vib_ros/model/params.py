"""The compressor's parameters: typed sections, SI units, loaded and validated from YAML.

Frame: every position is in the reference frame O_ref, the kit centre of mass at rest;
x = cylinder (piston) axis, y = transverse, z = vertical along the crankshaft (REP 103).
Body DOFs are ordered ``{x, y, z, rx, ry, rz}`` (the paper's eq. 6 orders them
``{y, x, z, ...}`` in its own letters; GUIDE.md section 1 gives the mapping).

Load with :func:`load_compressor`; problems are collected and raised together as
:class:`~compressor_vib_ros.model.schema.ConfigError`.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml

from .kloss import kloss_fit
from .line import LINE_RANGE, synchronous_speed
from .sampling import rate_problem
from .schema import (
    BOOL,
    CHOICE,
    INTEGER,
    MATRIX3,
    NAME,
    VECTOR3,
    ConfigError,
    build,
    known,
    param,
    section,
    section_list,
)

INF = math.inf


def _pos(desc: str, default=dataclasses.MISSING):
    return param(default, kind=VECTOR3, unit='m', lo=-1.0, hi=1.0, desc=desc)


def _unit_vector_problem(v) -> str | None:
    n = float(np.linalg.norm(v))
    return None if n > 1e-9 else f'direction {v!r} has zero length'


def _direction_problems(obj, name: str):
    """The check of a direction field: (name, message) if it has zero length."""
    problem = _unit_vector_problem(getattr(obj, name)) if known(obj, name) else None
    if problem:
        yield name, problem


def _normalised(obj, name: str) -> None:
    """Set the 3-vector field ``name`` of a frozen section to unit length (if it has a length)."""
    v = getattr(obj, name)
    n = float(np.linalg.norm(v)) if v is not None else 0.0
    if n > 1e-9:
        object.__setattr__(obj, name, tuple(float(c) / n for c in v))


def _tagged(spec: dict, kinds: str) -> dict:
    """A shared parameter spec whose description names the fault kinds that use it."""
    return spec | {'desc': f'{spec["desc"]} ({kinds})'}


BEARING_NOISE = dict(
    unit='N',
    lo=0.0,
    hi=100.0,
    desc='RMS of the random journal-on-block impact force of a worn main bearing at the rated '
    'speed, in the plane normal to the shaft (proportional to the shaft speed; 0: none); time '
    'domain only',
)
# Intermittent contact (a rattling discharge tube); shared by the Contact section and the
# tube_rattle fault.
MAX_CONTACT_OMEGA_H = (
    0.5  # contact frequency x step: the explicit contact keeps its restitution to 1 % up to here
)
CONTACT_GAP = dict(
    unit='m',
    lo=0.0,
    hi=0.02,
    desc='clearance along the normal at rest; the contact force is zero while it stays open',
)
CONTACT_STIFFNESS = dict(
    unit='N/m',
    lo=0.0,
    hi=1e7,
    desc='contact stiffness once the gap is closed; the force is explicit in time, so '
    'sqrt(k / m_eff) / '
    f'internal_rate must be <= {MAX_CONTACT_OMEGA_H} (checked; m_eff = effective mass of kit and '
    'housing at the point along the normal: 0.8-1.3 kg by default, so the whole range is fine '
    'at 20 kHz)',
)
CONTACT_DAMPING = dict(
    unit='N s/m',
    lo=0.0,
    hi=2000.0,
    desc='contact damping while in contact (the force only pushes: no adhesion)',
)
CONTACT_NORMAL = dict(
    kind=VECTOR3,
    unit='1',
    lo=-1.0,
    hi=1.0,
    desc='direction in which kit-minus-housing motion of the point closes the gap '
    '(normalised on load)',
)
CONTACT_SIDES = dict(
    kind=CHOICE,
    unit='',
    choices=('one', 'both'),
    desc="'one': a wall on the normal's side only; 'both': the point rattles between two "
    'walls (a tube in a bracket hole)',
)


@dataclass(frozen=True, kw_only=True)
class Mechanism:
    """Slider-crank, crankshaft, rotor (paper section 2.1, eq. 1-2, 10-11)."""

    bore: float = param(unit='m', lo=1e-3, hi=0.2, desc='cylinder bore D')
    crank_radius: float = param(unit='m', lo=1e-4, hi=0.1, desc='crank radius r (half stroke)')
    rod_length: float = param(
        unit='m', lo=1e-3, hi=0.5, desc='connecting-rod length L, centre to centre'
    )
    clearance_fraction: float = param(
        unit='1', lo=1e-4, hi=0.5, desc='clearance volume V_c as a fraction of the swept volume'
    )
    piston_mass: float = param(unit='kg', lo=0.0, hi=5.0, desc='piston + wrist pin mass')
    rod_mass: float = param(unit='kg', lo=0.0, hi=5.0, desc='connecting-rod mass')
    rod_cm_from_big_end: float = param(
        unit='1', lo=0.0, hi=1.0, desc='rod CoM distance from the big end, as a fraction of L'
    )
    rod_inertia: float = param(
        unit='kg m^2', lo=0.0, hi=1.0, desc='rod moment of inertia about its CoM (z)'
    )
    crank_pin_mass: float = param(
        unit='kg', lo=0.0, hi=5.0, desc='crank-pin (eccentric) mass at radius r'
    )
    counterweight_mass: float = param(unit='kg', lo=0.0, hi=5.0, desc='counterweight mass')
    counterweight_radius: float = param(
        unit='m', lo=0.0, hi=0.2, desc='counterweight CoM radius, opposite the pin'
    )
    counterweight_height: float = param(
        unit='m', lo=-0.5, hi=0.5, desc='counterweight CoM height z in O_ref'
    )
    rotor_inertia: float = param(
        unit='kg m^2', lo=1e-7, hi=1.0, desc='polar inertia of rotor + shaft about the crank axis'
    )
    crank_axis: tuple = param(
        kind=VECTOR3,
        unit='m',
        lo=-0.5,
        hi=0.5,
        desc='a point of the (vertical) crank axis in O_ref; its z is ignored',
    )
    crank_plane_height: float = param(
        unit='m', lo=-0.5, hi=0.5, desc='height z of the cylinder axis / crank-pin plane in O_ref'
    )
    piston_damping: float = param(
        unit='N s/m', lo=0.0, hi=1e3, desc='viscous piston-cylinder friction C_p'
    )
    bearing_friction: float = param(
        unit='N m s', lo=0.0, hi=1.0, desc='viscous bearing friction of the shaft'
    )
    boundary_friction: float = param(
        0.0,
        unit='N m',
        lo=0.0,
        hi=5.0,
        desc='dry (boundary-lubrication) friction torque T_c of the shaft line',
    )
    boundary_speed: float = param(
        1.0,
        unit='rad/s',
        lo=0.01,
        hi=100.0,
        desc='speed over which dry friction builds up: T_c tanh(w / w_c)',
    )
    static_friction: float = param(
        0.0,
        unit='N m',
        lo=0.0,
        hi=5.0,
        desc='breakaway torque of the shaft line at rest (Karnopp stick-slip; 0: none): '
        'a shaft at rest stays at rest while the torque on it is smaller',
    )
    stick_speed: float = param(
        0.01,
        unit='rad/s',
        lo=1e-6,
        hi=10.0,
        desc='speed below which a shaft that is not driven past static_friction sticks',
    )
    bearing_noise_force: float = param(0.0, **BEARING_NOISE)
    main_bearing_height: float = param(
        0.02,
        unit='m',
        lo=-0.5,
        hi=0.5,
        desc='height z in O_ref of the main journal bearing on the crank axis, '
        'where bearing_noise_force acts',
    )

    @property
    def lam(self) -> float:
        """Crank ratio lambda = r / L."""
        return self.crank_radius / self.rod_length

    @property
    def piston_area(self) -> float:
        """Piston area A = pi D^2 / 4 [m^2]."""
        return math.pi * self.bore**2 / 4.0

    @property
    def clearance_volume(self) -> float:
        """V_c [m^3] (eq. 11)."""
        return self.clearance_fraction * self.piston_area * 2.0 * self.crank_radius

    def check(self):
        if known(self, 'crank_radius', 'rod_length') and self.lam >= 1.0:
            yield (
                'crank_radius',
                (
                    f'crank ratio r/L = {self.lam:.3g} must be < 1 '
                    f'(r = {self.crank_radius} m, L = {self.rod_length} m)'
                ),
            )


@dataclass(frozen=True, kw_only=True)
class GasCycle:
    """Idealised polytropic compression cycle (paper section 3.2.1, eq. 11-15)."""

    suction_pressure: float = param(
        unit='Pa', lo=1e3, hi=1e7, desc='suction pressure P_S (shell pressure)'
    )
    discharge_pressure: float = param(unit='Pa', lo=1e3, hi=1e8, desc='discharge pressure P_D')
    polytropic_index: float = param(
        unit='1', lo=1.0, hi=1.67, desc='polytropic exponent n of P V^n = const'
    )
    enabled: bool = param(
        True, kind=BOOL, unit='', desc='false: no gas load (frictional shaft only)'
    )
    suction_leak_time: float = param(
        0.0,
        unit='s',
        lo=0.0,
        hi=1e4,
        desc='time constant of a leaking suction valve (0: tight); time domain only',
    )
    discharge_leak_time: float = param(
        0.0,
        unit='s',
        lo=0.0,
        hi=1e4,
        desc='time constant of a leaking discharge valve (0: tight); time domain only',
    )

    def check(self):
        if not known(self, 'discharge_pressure', 'suction_pressure'):
            return
        if self.discharge_pressure <= self.suction_pressure:
            yield (
                'discharge_pressure',
                (
                    f'P_D = {self.discharge_pressure:g} Pa must exceed '
                    f'P_S = {self.suction_pressure:g} Pa'
                ),
            )


@dataclass(frozen=True, kw_only=True)
class Motor:
    """Torque-speed characteristic (paper section 3.2.2, eq. 16)."""

    model: str = param(
        'induction',
        kind=CHOICE,
        unit='',
        choices=('paper_line', 'induction'),
        desc="'paper_line': eq. 16 capped at torque_cap_ratio; 'induction': Kloss curve",
    )
    poles: int = param(
        2, kind=INTEGER, unit='1', lo=2, hi=12, desc='number of magnetic poles (even)'
    )
    nominal_line_frequency: float = param(
        unit='Hz',
        lo=LINE_RANGE[0],
        hi=LINE_RANGE[1],
        desc='line frequency at which the rated point is given',
    )
    rated_speed: float = param(
        unit='Hz', lo=0.1, hi=400.0, desc='steady shaft speed at the rated point (paper: 58.5 Hz)'
    )
    rated_torque: float = param(
        unit='N m', lo=1e-4, hi=100.0, desc='shaft torque at the rated point T_e'
    )
    torque_cap_ratio: float = param(
        2.5,
        unit='1',
        lo=1.0,
        hi=50.0,
        desc='paper_line only: torque cap as a multiple of rated torque',
    )
    breakdown_torque_ratio: float = param(
        2.5,
        unit='1',
        lo=1.05,
        hi=5.0,
        desc='induction only: breakdown (pull-out) torque / rated torque',
    )
    starting_torque_ratio: float = param(
        1.2, unit='1', lo=0.1, hi=5.0, desc='induction only: locked-rotor torque / rated torque'
    )

    @property
    def nominal_sync_speed(self) -> float:
        """Synchronous shaft speed at the nominal line frequency [rad/s]."""
        return self.synchronous_speed_at(self.nominal_line_frequency)

    def synchronous_speed_at(self, line_hz: float) -> float:
        """Synchronous shaft speed on a line of ``line_hz`` [Hz], in rad/s."""
        return synchronous_speed(line_hz, self.poles)

    @property
    def rated_slip(self) -> float:
        """Slip at the rated point, (w_s - w_e) / w_s [1]."""
        return 1.0 - 2.0 * math.pi * self.rated_speed / self.nominal_sync_speed

    def check(self):
        if known(self, 'poles') and self.poles % 2:
            yield 'poles', f'pole count must be even, got {self.poles}'
        slip_ok = False
        if known(self, 'poles', 'rated_speed', 'nominal_line_frequency'):
            slip_ok = 0.0 < self.rated_slip < 0.5
            if not slip_ok:
                yield (
                    'rated_speed',
                    (
                        f'rated speed {self.rated_speed} Hz gives slip {self.rated_slip:.3g} at '
                        f'{self.nominal_line_frequency} Hz line; expected 0 < slip < 0.5'
                    ),
                )
        if self.model != 'induction' or not known(
            self, 'starting_torque_ratio', 'breakdown_torque_ratio'
        ):
            return
        if self.starting_torque_ratio >= self.breakdown_torque_ratio:
            yield (
                'starting_torque_ratio',
                (
                    f'{self.starting_torque_ratio} must be below the breakdown '
                    f'ratio {self.breakdown_torque_ratio}'
                ),
            )
        elif slip_ok:
            try:
                kloss_fit(self.rated_slip, self.breakdown_torque_ratio, self.starting_torque_ratio)
            except ValueError as exc:
                yield 'starting_torque_ratio', str(exc)


@dataclass(frozen=True, kw_only=True)
class RigidBody:
    """Mass and inertia of a rigid body (kit or housing)."""

    mass: float = param(unit='kg', lo=1e-3, hi=1e3, desc='mass')
    inertia: tuple = param(
        kind=MATRIX3,
        unit='kg m^2',
        lo=-100.0,
        hi=100.0,
        desc='inertia tensor about the CoM, axes of O_ref',
    )
    cm: tuple = param(
        (0.0, 0.0, 0.0), kind=VECTOR3, unit='m', lo=-1.0, hi=1.0, desc='CoM position in O_ref'
    )

    def check(self):
        if not known(self, 'inertia'):
            return
        inertia = np.array(self.inertia)
        if not np.allclose(inertia, inertia.T, rtol=0, atol=1e-12):
            yield 'inertia', 'inertia tensor must be symmetric'
        elif np.linalg.eigvalsh(inertia).min() <= 0.0:
            yield (
                'inertia',
                'inertia tensor is not positive definite '
                f'(eigenvalues {np.linalg.eigvalsh(inertia)})',
            )
        else:
            ev = np.sort(np.linalg.eigvalsh(inertia))
            if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
                yield 'inertia', f'principal inertias {ev} violate the triangle inequality'


@dataclass(frozen=True, kw_only=True)
class Link:
    """A massless visco-elastic link at one point (its elastic centre).

    Stiffness is ``axial`` along ``axis`` and ``lateral`` in the two perpendicular directions
    (a coil spring, a rubber foot), each the *storage* stiffness at ``reference_frequency``.
    Damping is hysteretic with loss factor ``eta`` at every frequency (causal constant-Q law,
    :mod:`~compressor_vib_ros.model.damping`): the dynamic stiffness is ``k (1 + i eta)`` at
    f_ref and its storage part rises as ``(f / f_ref)^((2 / pi) arctan eta)`` around it.
    """

    position: tuple = _pos('elastic centre of the link in O_ref')
    axis: tuple = param(
        (0.0, 0.0, 1.0),
        kind=VECTOR3,
        unit='1',
        lo=-1.0,
        hi=1.0,
        desc='axial direction (normalised on load)',
    )
    axial_stiffness: float = param(unit='N/m', lo=0.0, hi=1e8, desc='stiffness along the axis')
    lateral_stiffness: float = param(unit='N/m', lo=0.0, hi=1e8, desc='stiffness across the axis')
    loss_factor: float = param(
        0.03,
        unit='1',
        lo=0.0,
        hi=0.3,
        desc='hysteretic loss factor eta, frequency independent from 2 Hz to 1 kHz '
        '(realised within 3.6 % up to 0.3)',
    )
    reference_frequency: float = param(
        10.0,
        unit='Hz',
        lo=1.0,
        hi=1e3,
        desc='frequency at which the stiffnesses are the storage stiffness '
        '(dynamic stiffness k (1 + i eta) there)',
    )

    def __post_init__(self):
        _normalised(self, 'axis')

    def check(self):
        yield from _direction_problems(self, 'axis')

    @property
    def unit_axis(self) -> np.ndarray:
        a = np.asarray(self.axis, dtype=float)
        return a / np.linalg.norm(a)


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
    position: tuple = _pos('mount point on that body in O_ref (at rest)', (0.0, 0.0, 0.10))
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
class Simulation:
    """Time-domain integration settings (paper section 4.2)."""

    internal_rate: float = param(
        20000.0, unit='Hz', lo=1000.0, hi=1e6, desc='fixed internal step rate'
    )
    line_frequency: float = param(
        60.0, unit='Hz', lo=LINE_RANGE[0], hi=LINE_RANGE[1], desc='operating line frequency'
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


@dataclass(frozen=True, kw_only=True)
class Circuit:
    """Refrigerant circuit seen by the compressor: suction and discharge pressures in time.

    Running, both relax to the gas cycle's nominal P_S, P_D with ``pull_down_time``; stopped,
    both relax to ``equalised_pressure`` with ``equalisation_time`` (the capillary tube
    equalises the sides). First-order lags, updated every ``update_period``.
    """

    enabled: bool = param(
        False, kind=BOOL, unit='', desc='false: pressures stay at the gas-cycle values'
    )
    initial: str = param(
        'nominal',
        kind=CHOICE,
        unit='',
        choices=('nominal', 'equalised'),
        desc='pressures at t = 0: running values or equalised (after a long stop)',
    )
    equalised_pressure: float = param(
        500e3, unit='Pa', lo=1e3, hi=1e8, desc='pressure both sides reach after a long stop'
    )
    pull_down_time: float = param(
        30.0,
        unit='s',
        lo=0.01,
        hi=1e5,
        desc='time constant of the pressures towards nominal while running',
    )
    equalisation_time: float = param(
        60.0,
        unit='s',
        lo=0.01,
        hi=1e5,
        desc='time constant of pressure equalisation while stopped',
    )
    update_period: float = param(
        0.01, unit='s', lo=1e-4, hi=1.0, desc='step of the slow circuit dynamics'
    )


@dataclass(frozen=True, kw_only=True)
class Protector:
    """Thermal overload protector of the motor (bimetal disc in series with the windings).

    While the motor is energised and the shaft turns slower than ``stall_speed_fraction`` of
    synchronous speed the protector heats up; after ``trip_time`` accumulated it trips and
    de-energises the motor for ``reset_time``. Otherwise it cools at ``cooling_ratio`` x the
    heating rate.
    """

    enabled: bool = param(False, kind=BOOL, unit='', desc='false: no overload protection')
    stall_speed_fraction: float = param(
        0.2,
        unit='1',
        lo=0.0,
        hi=1.0,
        desc='below this fraction of synchronous speed an energised motor stalls',
    )
    trip_time: float = param(
        8.0, unit='s', lo=0.1, hi=600.0, desc='locked-rotor time until the protector trips'
    )
    reset_time: float = param(
        90.0, unit='s', lo=0.1, hi=3600.0, desc='time a tripped protector stays open'
    )
    cooling_ratio: float = param(
        0.5,
        unit='1',
        lo=0.0,
        hi=100.0,
        desc='cooling rate relative to the heating rate when not stalled',
    )


@dataclass(frozen=True, kw_only=True)
class OilDrag:
    """Viscous drag of the kit moving in the shell's oil and oil mist, its own term besides the
    links' hysteresis: a force ``-c_t v`` and moment ``-c_r Omega`` on the kit's velocity relative
    to the housing at the kit CoM (equal and opposite on the housing).
    """

    translational: float = param(
        0.5, unit='N s/m', lo=0.0, hi=100.0, desc='drag per unit relative velocity of the kit CoM'
    )
    rotational: float = param(
        0.001,
        unit='N m s/rad',
        lo=0.0,
        hi=1.0,
        desc='drag moment per unit relative angular velocity of the kit',
    )


def _point_mobility(body: RigidBody, r, n) -> float:
    """Translational mobility 1 / m + (r x n)^T I^-1 (r x n) [1/kg] of a body at r from its CoM
    along n.
    """
    a = np.cross(r, n)
    return 1.0 / body.mass + float(a @ np.linalg.solve(np.array(body.inertia), a))


@dataclass(frozen=True, kw_only=True)
class Contact:
    """An intermittent kit <-> housing contact (a discharge tube rattling against the shell).

    The kit point at ``position`` moves by ``delta = n . (d_kit - d_housing)`` along ``normal``
    relative to the housing; the contact closes when ``delta > gap`` (``sides = 'both'``: also
    when ``delta < -gap``) and then pushes the two bodies apart with ``k p + c p'`` (p the
    penetration), never pulling. Nonlinear: time domain only; the frequency domain ignores it.
    """

    position: tuple = _pos('kit point that strikes the shell, in O_ref at rest')
    normal: tuple = param((0.0, -1.0, 0.0), **CONTACT_NORMAL)
    gap: float = param(**CONTACT_GAP)
    stiffness: float = param(**CONTACT_STIFFNESS)
    damping: float = param(0.0, **CONTACT_DAMPING)
    sides: str = param('one', **CONTACT_SIDES)

    def __post_init__(self):
        _normalised(self, 'normal')

    def check(self):
        yield from _direction_problems(self, 'normal')

    def effective_mass(self, kit: RigidBody, housing: RigidBody) -> float:
        """Mass [kg] the contact force sees: 1 / (kit + housing point mobility along the
        normal).
        """
        r, n = np.asarray(self.position, dtype=float), np.asarray(self.normal, dtype=float)
        return 1.0 / (
            _point_mobility(kit, r, n) + _point_mobility(housing, r - np.asarray(housing.cm), n)
        )

    def stability_problem(self, kit: RigidBody, housing: RigidBody, rate: float) -> str | None:
        """Why the explicit contact would be inaccurate at ``rate`` [Hz] (None if it is fine)."""
        m_eff = self.effective_mass(kit, housing)
        omega_h = math.sqrt(self.stiffness / m_eff) / rate
        if omega_h <= MAX_CONTACT_OMEGA_H and self.damping / (m_eff * rate) <= MAX_CONTACT_OMEGA_H:
            return None
        return (
            f'stiffness {self.stiffness:g} N/m and damping {self.damping:g} N s/m '
            f'on m_eff = {m_eff:.3g} kg '
            f'give omega h = {omega_h:.3g}, c h / m = {self.damping / (m_eff * rate):.3g} '
            f'at {rate:g} Hz; '
            f'both must be <= {MAX_CONTACT_OMEGA_H} (lower them or raise simulation.internal_rate)'
        )


FAULT_KINDS = (
    'spring',
    'foot',
    'unbalance',
    'bearing',
    'tube_contact',
    'valve_leak',
    'tube_rattle',
)


@dataclass(frozen=True, kw_only=True)
class Fault:
    """A machine fault (see :mod:`~compressor_vib_ros.model.faults` for each physical model)."""

    kind: str = param(
        kind=CHOICE,
        unit='',
        choices=FAULT_KINDS,
        desc='spring / foot: stiffness change; unbalance: counterweight error; bearing: '
        'friction increase and impact noise; tube_contact: discharge tube touching the '
        'shell; tube_rattle: tube striking the shell across a gap',
    )
    index: int = param(
        0, kind=INTEGER, unit='1', lo=0, hi=63, desc='which spring or foot (spring, foot)'
    )
    factor: float = param(
        1.0,
        unit='1',
        lo=0.0,
        hi=100.0,
        desc='stiffness multiplier (spring, foot; 0 = broken) or friction multiplier (bearing)',
    )
    counterweight_error: float = param(
        0.0, unit='1', lo=-1.0, hi=1.0, desc='relative counterweight mass error (unbalance)'
    )
    stiffness: float = param(
        2.0e5,
        unit='N/m',
        lo=0.0,
        hi=1e8,
        desc='contact stiffness between tube and shell (tube_contact)',
    )
    valve: str = param(
        'discharge',
        kind=CHOICE,
        unit='',
        choices=('suction', 'discharge'),
        desc='which valve leaks (valve_leak)',
    )
    leak_time: float = param(
        0.02,
        unit='s',
        lo=1e-4,
        hi=1e4,
        desc='time constant of the leak through the valve (valve_leak)',
    )
    noise_force: float = param(0.0, **_tagged(BEARING_NOISE, 'bearing'))
    gap: float = param(1e-4, **_tagged(CONTACT_GAP, 'tube_rattle'))
    contact_stiffness: float = param(2e6, **_tagged(CONTACT_STIFFNESS, 'tube_rattle'))
    contact_damping: float = param(100.0, **_tagged(CONTACT_DAMPING, 'tube_rattle'))
    normal: tuple = param((0.0, -1.0, 0.0), **_tagged(CONTACT_NORMAL, 'tube_rattle'))
    sides: str = param('one', **_tagged(CONTACT_SIDES, 'tube_rattle'))

    def __post_init__(self):
        _normalised(self, 'normal')

    def check(self):
        yield from _direction_problems(self, 'normal')

    def contact(self, position) -> Contact:
        """The intermittent contact of a tube_rattle fault at the tube's ``position`` [m]."""
        return Contact(
            position=position,
            normal=self.normal,
            gap=self.gap,
            stiffness=self.contact_stiffness,
            damping=self.contact_damping,
            sides=self.sides,
        )


@dataclass(frozen=True, kw_only=True)
class Compressor:
    """The whole virtual compressor."""

    mechanism: Mechanism = section(Mechanism, desc='slider-crank, shaft, rotor')
    gas: GasCycle = section(GasCycle, desc='polytropic gas cycle')
    motor: Motor = section(Motor, desc='motor torque-speed curve')
    kit: RigidBody = section(RigidBody, desc='internal assembly: block + motor + mechanism')
    housing: RigidBody = section(RigidBody, desc='hermetic shell')
    springs: tuple = section_list(Link, desc='suspension springs kit <-> housing', min_len=1)
    tubes: tuple = section_list(Link, desc='discharge tube(s) kit <-> housing')
    feet: tuple = section_list(Link, desc='housing feet (grommets) housing <-> ground')
    sensors: tuple = section_list(Accelerometer, desc='accelerometers; the first on the housing')
    simulation: Simulation = section(Simulation, desc='time-domain settings')
    contacts: tuple = section_list(
        Contact,
        max_len=1,
        desc='intermittent kit <-> housing contact, at most one (empty: none); time domain only',
    )
    faults: tuple = section_list(Fault, desc='active machine faults (empty: healthy)')
    oil_drag: OilDrag = field(
        default_factory=OilDrag, metadata={'section': OilDrag, 'desc': 'viscous kit-in-oil drag'}
    )
    circuit: Circuit = field(
        default_factory=Circuit,
        metadata={'section': Circuit, 'desc': 'suction/discharge pressures'},
    )
    protector: Protector = field(
        default_factory=Protector,
        metadata={'section': Protector, 'desc': 'thermal overload protector'},
    )

    def check(self):
        if known(self, 'kit.cm') and np.linalg.norm(self.kit.cm) > 1e-12:
            yield (
                'kit.cm',
                f'O_ref is the kit CoM at rest, so kit.cm must be (0, 0, 0), got {self.kit.cm}',
            )
        sensors = self.sensors or ()
        if known(self, 'simulation.internal_rate'):
            fs = self.simulation.internal_rate
            for i, s in enumerate(sensors):
                if not known(s, 'output_rate'):
                    continue
                problem = rate_problem(f'sensors[{i}].output_rate', fs, s.output_rate)
                if problem:
                    yield f'sensors[{i}].output_rate', problem.split(': ', 1)[1]
        if sensors and known(sensors[0], 'body') and sensors[0].body != 'housing':
            yield (
                'sensors[0].body',
                (
                    'the first accelerometer must be on the housing (it is housing/imu, '
                    "the spectrum's and housing/displacement's sensor)"
                ),
            )
        names = [s.name for s in sensors if known(s, 'name')]
        duplicates = sorted({n for n in names if names.count(n) > 1})
        if duplicates:
            yield (
                'sensors',
                f'sensor names must be unique, got {names} ({", ".join(duplicates)} repeated)',
            )
        yield from self._fault_problems()

    def _fault_problems(self):
        for i, f in enumerate(self.faults or ()):
            group = (
                {'spring': 'springs', 'foot': 'feet'}.get(f.kind)
                if known(f, 'kind', 'index')
                else None
            )
            if group and known(self, group) and f.index >= len(getattr(self, group)):
                yield (
                    f'faults[{i}].index',
                    f'{f.kind} {f.index} does not exist ({len(getattr(self, group))} {group})',
                )
            tube_fault = known(f, 'kind') and f.kind in ('tube_contact', 'tube_rattle')
            if tube_fault and known(self, 'tubes') and not self.tubes:
                yield f'faults[{i}].kind', f'{f.kind} needs a discharge tube'
        yield from self._contact_problems()

    def all_contacts(self) -> list[tuple[str, Contact]]:
        """(key, contact) of the configured contacts and of every tube_rattle fault (at the first
        tube).
        """
        out = [
            (f'contacts[{i}]', c)
            for i, c in enumerate(self.contacts or ())
            if known(c, 'position', 'normal', 'stiffness', 'damping')
        ]
        if not (known(self, 'tubes') and self.tubes and known(self.tubes[0], 'position')):
            return out
        return out + [
            (f'faults[{i}]', f.contact(self.tubes[0].position))
            for i, f in enumerate(self.faults or ())
            if known(f, 'kind', 'gap', 'contact_stiffness', 'contact_damping', 'normal', 'sides')
            and f.kind == 'tube_rattle'
        ]

    def _contact_problems(self):
        contacts = self.all_contacts()
        if len(contacts) > 1:
            yield (
                'faults',
                'at most one intermittent contact (contacts + tube_rattle faults), '
                f'got {len(contacts)}',
            )
        if not known(
            self,
            'kit.mass',
            'kit.inertia',
            'housing.mass',
            'housing.inertia',
            'housing.cm',
            'simulation.internal_rate',
        ):
            return
        for key, c in contacts:
            problem = c.stability_problem(self.kit, self.housing, self.simulation.internal_rate)
            if problem:
                yield key, problem


def from_mapping(raw, source: str = '<config>') -> Compressor:
    """Build a :class:`Compressor` from a parsed mapping; raise ConfigError listing all
    problems.
    """
    problems: list[str] = []
    comp = build(Compressor, raw, '', problems)
    if problems or comp is None:
        raise ConfigError(problems or ['invalid configuration'], source)
    return comp


def to_mapping(obj):
    """A validated dataclass tree (e.g. a :class:`Compressor`) as plain YAML-safe data, the
    inverse of :func:`from_mapping`: tuples -> lists, numpy scalars -> Python numbers.
    """
    if dataclasses.is_dataclass(obj):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


MAX_FILE_BYTES = 1 << 20  # a compressor file is a few kB
MAX_ALIASES = 1000
MAX_NODES = 100_000  # YAML nodes after expanding aliases (the default file has ~300)


def load_compressor(path: str | Path | None = None) -> Compressor:
    """Load and validate a compressor YAML file (default: ``config/compressor.yaml``).

    Every failure is a :class:`ConfigError` naming the file: unreadable, larger than
    ``MAX_FILE_BYTES``, not UTF-8, malformed YAML, duplicate keys, alias bombs (more than
    ``MAX_ALIASES`` aliases, more than ``MAX_NODES`` nodes once expanded, or a recursive alias),
    and every schema problem.
    """
    raw, source, problems = load_raw(path)
    try:
        comp = from_mapping(raw, source)
    except ConfigError as exc:
        raise ConfigError(problems + exc.problems, source) from None
    if problems:
        raise ConfigError(problems, source)
    return comp


MAX_EXTENDS = 4  # depth of ``extends:`` chains


def load_raw(path: str | Path | None = None, _depth: int = 0) -> tuple[object, str, list[str]]:
    """Read and safely parse a compressor file without validating it, for later edits.

    A file may start from another one: ``extends: compressor.yaml`` (relative to the file)
    loads that file and overrides it section by section (mappings merge key by key, lists such
    as ``sensors`` are replaced whole). Returns (data, source name, duplicate-key problems);
    ConfigError if a file is unusable.
    """
    path = Path(path) if path is not None else default_config_path()
    raw, source, problems = _read_one(path)
    if isinstance(raw, dict) and 'extends' in raw:
        if _depth >= MAX_EXTENDS or not isinstance(raw['extends'], str):
            raise ConfigError(
                [f'extends: expected a file name, at most {MAX_EXTENDS} levels deep'], source
            )
        base, _, base_problems = load_raw(path.parent / raw.pop('extends'), _depth + 1)
        raw, problems = _merged(base, raw), base_problems + problems
    return raw, source, problems


def _merged(base, override):
    """``override`` laid over ``base``: mappings merge recursively, anything else replaces."""
    if not (isinstance(base, dict) and isinstance(override, dict)):
        return override
    return {k: _merged(base[k], v) if k in base else v for k, v in override.items()} | {
        k: v for k, v in base.items() if k not in override
    }


def _read_one(path: Path) -> tuple[object, str, list[str]]:
    source = str(path)
    raw, problems = parse_yaml(read_text(path, 'a compressor description'), source)
    return raw, source, problems


def read_text(path: Path, what: str, max_bytes: int | None = None) -> str:
    """A configuration file's UTF-8 text; ConfigError if unreadable, too large or not UTF-8."""
    source, limit = str(path), MAX_FILE_BYTES if max_bytes is None else max_bytes
    try:
        with path.open('rb') as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ConfigError([f'cannot read file: {exc.strerror or exc}'], source) from exc
    if len(data) > limit:
        raise ConfigError([f'file larger than {limit} bytes: not {what}'], source)
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError([f'not UTF-8 text: {exc}'], source) from exc


def parse_yaml(
    text: str, source: str = '<config>', loader_class=yaml.SafeLoader
) -> tuple[object, list[str]]:
    """Parse one YAML document safely: (data, duplicate-key problems); ConfigError if unusable.

    ``yaml.safe_load`` shares aliased nodes, so an alias bomb parses quickly but any code walking
    the result expands it; the node graph is therefore measured before construction.
    """
    loader = loader_class(text)
    loader.name = source  # YAML error marks name the file
    try:
        node = loader.get_single_node()
        if node is None:
            return None, []
        problems = _node_problems(node)
        return loader.construct_document(node), problems
    except ConfigError as exc:
        raise ConfigError(exc.problems, source) from None
    except yaml.YAMLError as exc:
        raise ConfigError([f'malformed YAML: {exc}'], source) from None
    except RecursionError:
        raise ConfigError(['malformed YAML: nested too deeply'], source) from None
    except (
        ValueError,
        TypeError,
        AttributeError,
        OverflowError,
    ) as exc:  # bad !!tag / timestamp values
        raise ConfigError([f'malformed YAML: cannot construct a value: {exc}'], source) from None
    finally:
        loader.dispose()


def _node_problems(root: yaml.Node) -> list[str]:
    """Duplicate mapping keys of a composed YAML graph; ConfigError for alias bombs/cycles.

    Iterative DFS: a node reached again after it was finished is an alias, one reached while it
    is still open is a recursive alias. Sizes are the node counts with aliases expanded.
    """

    def children(node):
        if isinstance(node, yaml.SequenceNode):
            return node.value
        if isinstance(node, yaml.MappingNode):
            return [n for kv in node.value for n in kv]
        return []

    size: dict[int, int] = {}
    open_nodes: set[int] = set()
    aliases, problems = 0, []
    stack = [(root, False)]
    while stack:
        node, leaving = stack.pop()
        if leaving:
            open_nodes.discard(id(node))
            size[id(node)] = 1 + sum(size[id(c)] for c in children(node))
            if size[id(node)] > MAX_NODES:
                raise ConfigError(
                    [
                        f'line {node.start_mark.line + 1}: more than {MAX_NODES} YAML nodes once '
                        f'aliases are expanded (alias bomb?)'
                    ]
                )
            continue
        if id(node) in size:
            aliases += 1
            if aliases > MAX_ALIASES:
                raise ConfigError([f'more than {MAX_ALIASES} YAML aliases (alias bomb?)'])
            continue
        if id(node) in open_nodes:
            raise ConfigError(
                [
                    f'line {node.start_mark.line + 1}: recursive YAML alias (a value contains '
                    f'itself)'
                ]
            )
        open_nodes.add(id(node))
        if isinstance(node, yaml.MappingNode):
            seen = {}
            for key, _ in node.value:
                if isinstance(key, yaml.ScalarNode) and key.tag != 'tag:yaml.org,2002:merge':
                    ident = (key.tag, key.value)
                    if ident in seen:
                        problems.append(
                            f'line {key.start_mark.line + 1}: duplicate key {key.value!r} '
                            f'(first on line {seen[ident] + 1}); YAML keeps only the last'
                        )
                    seen.setdefault(ident, key.start_mark.line)
        stack.append((node, True))
        stack.extend((c, False) for c in reversed(children(node)))
    return problems


def default_config_path() -> Path:
    """The default compressor file: the source tree's ``config/`` or the installed share dir.

    Installed, this module is ``<prefix>/lib/pythonX.Y/site-packages/compressor_vib_ros/model/``
    and the file ``<prefix>/share/compressor_vib_ros/config/compressor.yaml``, whether the prefix
    is a venv (pip) or a colcon install space (``install/compressor_vib_ros``).
    """
    import sys

    here = Path(__file__).resolve()
    share = Path('share') / 'compressor_vib_ros' / 'config' / 'compressor.yaml'
    candidates = [here.parents[2] / 'config' / 'compressor.yaml', Path(sys.prefix) / share]
    if len(here.parents) > 5:
        candidates.insert(1, here.parents[5] / share)
    return next((c for c in candidates if c.exists()), candidates[-1])


def replace(obj, **changes):
    """``dataclasses.replace`` re-exported for callers that tweak a section."""
    return dataclasses.replace(obj, **changes)
