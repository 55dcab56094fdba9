"""Suspension-geometry optimisation (paper section 6): new spring layouts with a quieter housing.

The paper varies "each spring's length" and "the angular position of each spring, constrained
to [-45 deg, 45 deg]" with a genetic algorithm and reports a 36 % lower RMS of the housing
vibration. This module does the same with :func:`scipy.optimize.differential_evolution` on the
frequency-domain model (eq. 17), under the constraints a designer would insist on. No ROS.

Spring model (:class:`SpringModel`)
-----------------------------------
A helical compression spring, ends closed and ground, of wire diameter d, mean coil diameter D,
shear modulus G, Poisson ratio nu, ``n`` active coils at a fixed pitch p:

* free length ``L0 = n p + 2 d`` (two inactive end coils), solid length ``Ls = (n + 2) d``;
* axial rate ``k_ax = G d^4 / (8 D^3 n)``: with d, D, p fixed, ``n = (L0 - 2 d) / p``, so a longer
  spring is a softer one, ``k_ax ~ 1 / (L0 - 2 d)``;
* lateral rate of the spring with both ends held parallel (guided), as a Timoshenko beam of the
  loaded length ``L1`` with the equivalent rigidities of a coil spring (Haringx 1949; Timoshenko
  & Gere, *Theory of elastic stability*, 1961, buckling of helical springs): shear
  ``S = E I L1 / (pi n R^3)``, bending ``B = E I L1 / (pi n R (2 + nu))``, ``I = pi d^4 / 64``,
  ``R = D / 2``. With ``1 / k_lat = L1^3 / (12 B) + L1 / S`` this is

      k_lat / k_ax = 1 / (c1 (L1 / D)^2 + c2),  c1 = (2 + nu) / (6 (1 + nu)),  c2 = 1 / (2 (1 + nu))

  (c1 = 0.295, c2 = 0.385 for steel) -- the form of Wahl's lateral-rate formula. The axial
  preload's reduction of the lateral rate is not modelled: a baseline spring carries ~13 N, about
  8 % of the buckling load of the shear-flexible equivalent beam (``P_E / (1 + P_E / S)`` with
  ``P_E = 4 pi^2 B / L1^2``, ~170 N). The calibration absorbs that factor at the baseline (it
  reproduces the configured lateral rate); only its change with length and tilt is neglected.

Calibration (:meth:`SpringModel.calibrate`): with D (default 20 mm) and the spring index D/d
(default 9) chosen, the baseline spring's ``k_lat / k_ax`` fixes its loaded length
(1.736 D = 34.7 mm for the default 3163 / 2484 N/m), its axial rate fixes n (9.55 coils) and its
static compression under the kit's weight (2.9-4.6 mm: the kit CoM is off the pattern's
centre) fixes L0 (37.6-39.4 mm) and with it the pitch. Each baseline spring therefore comes
out of the model exactly, at its baseline length (the baseline springs must be vertical).

Geometry convention
-------------------
Each spring's housing-side seat is fixed (in the baseline: the elastic centre minus half the
loaded length, straight down); the spring axis leaves it at the tilt ``phi`` and the kit-side
seat sits at the spring's top, ``seat + L1 a``; the elastic centre (the model's link position)
is the mid-point ``seat + (L1 / 2) a``. The kit keeps its height in the shell: a longer spring
is met by a lower kit-side bracket, so the elastic centre moves up by ``dL1 / 2``.
``L1 = L0 - delta`` with ``delta`` the spring's static compression under the kit's weight
(computed, not assumed: three fixed-point passes between the statics and the loaded length,
exact at the baseline).

"Angular position" = tilt: the spring axis ``a = cos(phi) z - sin(phi) t`` turns by ``phi`` in
the vertical plane through the kit's vertical CoM axis and the spring's seat (``t`` = the
horizontal unit vector from that axis to the seat), ``phi > 0`` leaning the top toward the kit
centre, ``|phi| <= 45 deg`` (the paper's bound).

Design variables (:class:`Settings`, ``variables``; default the paper's ``('length', 'tilt')``)
----------------------------------------------------------------------------------------------
``length``: free length / baseline free length per spring, in ``length_range`` (0.7-1.5);
``tilt``: phi per spring [deg]; ``azimuth``: turns the tilt plane about z [deg], +-90 reaches
tangential tilts; ``position``: housing-seat offset dx, dy per spring [mm], +-``position_limit``;
``feet``: scale of the grommets' axial and lateral rates (not a suspension variable: it is the
only way to move the housing-on-grommet modes, see below). A kind in ``shared`` has one value
for all springs (e.g. one spring part number).

Objective
---------
RMS of the housing displacement at the configured sensor points over the running-speed orders
1..N (full model: periodic shaft orbit with gas and motor, loads computed once per line
frequency), the three axes summed in quadrature: ``RMS^2 = (1 / P) sum_points sum_k |X_k|^2 / 2``
(peak amplitudes ``X_k``). Evaluated at each line frequency (default 60 and 50 Hz) and combined
as their mean (``combine='mean'``) or the worse of the two (``'max'``); ``quantity='acceleration'``
weights each order by ``(k w0)^2``. Start/stop transients are not part of it (see
:func:`time_domain_check`).

Constraints
-----------
* static sag: vertical displacement of the kit CoM under the kit's weight, housing held (the
  kit's stiffness block; exact for the kit-to-housing motion), ``<= sag_limit`` (5 mm);
* kit clearance: horizontal static displacement of every kit-side seat ``<= lateral_clearance``
  (5 mm), static tilt of the kit ``<= static_tilt_limit_deg`` (1 deg), and every spring's loaded
  length ``>= solid length + solid_clearance`` (3 mm of travel left for start/stop);
* the force the grommets pass to the ground (the cabinet), RMS over feet, axes and orders, at
  most ``ground_force_limit`` (1.0) times the baseline's at every line frequency;
* every undamped coupled natural frequency at least ``frequency_margin`` (10 %) away from
  ``k f_run``, k = 1..``harmonic_bands`` (3), at every line frequency. The default compressor's
  housing-on-grommet modes (48.9, 51.8, 52.6 Hz) sit 0.3-8 % from the 48.7 Hz running speed of
  the 50 Hz line whatever the springs do (the springs move them by about 1 %): no spring layout
  meets the margin there. ``inherited_modes`` says what to do with a mode the baseline already
  has inside a band: ``'no_worse'`` (default) -- it must not move closer than it was;
  ``'exempt'`` -- it is free (every other mode still needs the margin); ``'strict'`` -- the margin
  applies regardless (infeasible for the default compressor unless the grommets change);
* positive-definite stiffness: the lowest coupled and kit-on-rigid-base frequencies
  ``>= min_frequency`` (1 Hz).

Search
------
Infeasible candidates score ``PENALTY + sum of normalised violations`` (feasible ones score
``RMS / RMS_baseline < PENALTY``), so any feasible design beats any infeasible one and the
local polish cannot return an infeasible point; the baseline seeds the population, so the
result is never worse than the baseline. Each generation is scored as one batch
(:class:`BatchMap` is DE's ``workers``: in-process or split over a process pool), with
``updating='deferred'``, so the result depends on the seed only, not on ``workers``; then
:func:`polish` (L-BFGS-B with batched finite differences).
"""
from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from scipy.optimize import differential_evolution

from . import harmonic, params, suspension
from ._jit import kernel
from .suspension import KIT

G0 = 9.80665
PENALTY = 10.0  # score floor of infeasible candidates (feasible scores are RMS / RMS_baseline)
FIXED_POINT_PASSES = 3  # statics <-> loaded length: pass 3 is within ~1e-5 of the converged sag and RMS
VARIABLE_KINDS = ('length', 'tilt', 'azimuth', 'position', 'feet')
SEARCH_FIELDS = ('seed', 'workers', 'popsize', 'maxiter', 'tol', 'mutation', 'recombination', 'polish')


# --- spring model ------------------------------------------------------------------------------

@dataclass(frozen=True)
class SpringModel:
    """Helical compression spring, ends closed and ground, fixed wire, coil and pitch (module doc)."""

    wire_diameter: float      # d [m]
    coil_diameter: float      # D, mean [m]
    pitch: float              # p [m]
    shear_modulus: float = 79.3e9   # G [Pa], spring steel
    poisson: float = 0.3            # nu [1]
    inactive_coils: float = 2.0     # closed-and-ground ends

    @property
    def c1(self) -> float:
        return (2.0 + self.poisson) / (6.0 * (1.0 + self.poisson))

    @property
    def c2(self) -> float:
        return 1.0 / (2.0 * (1.0 + self.poisson))

    def active_coils(self, free_length):
        """n = (L0 - 2 d) / p."""
        return (np.asarray(free_length) - self.inactive_coils * self.wire_diameter) / self.pitch

    def axial(self, free_length):
        """Axial rate G d^4 / (8 D^3 n) [N/m]."""
        return self.shear_modulus * self.wire_diameter ** 4 / (8.0 * self.coil_diameter ** 3
                                                                * self.active_coils(free_length))

    def lateral(self, free_length, loaded_length):
        """Lateral rate, both ends guided, at the loaded length L1 [N/m]."""
        ratio = 1.0 / (self.c1 * (np.asarray(loaded_length) / self.coil_diameter) ** 2 + self.c2)
        return self.axial(free_length) * ratio

    def solid_length(self, free_length):
        """Ls = (n + 2) d [m]."""
        return (self.active_coils(free_length) + self.inactive_coils) * self.wire_diameter

    @classmethod
    def calibrate(cls, axial: float, lateral: float, static_compression: float,
                  coil_diameter: float = 0.020, spring_index: float = 9.0, shear_modulus: float = 79.3e9,
                  poisson: float = 0.3) -> tuple['SpringModel', float]:
        """The spring that has rates (axial, lateral) under its static load: (model, free length L0).

        ``lateral / axial`` gives the loaded length ``L1 = D sqrt((axial / lateral - c2) / c1)``,
        ``axial`` the active coils, ``L0 = L1 + static_compression`` the pitch. ValueError when
        no spring of this coil diameter has the ratio, or its coils would be solid.
        """
        probe = cls(coil_diameter / spring_index, coil_diameter, 1.0, shear_modulus, poisson)
        x = axial / lateral - probe.c2
        if not (axial > 0 and lateral > 0 and x > 0):
            raise ValueError(f'no helical spring has k_lat / k_ax = {lateral / axial:.3g} '
                             f'(at most {1 / probe.c2:.3g} for nu = {poisson})')
        loaded = coil_diameter * math.sqrt(x / probe.c1)
        d = probe.wire_diameter
        n = shear_modulus * d ** 4 / (8.0 * coil_diameter ** 3 * axial)
        free = loaded + static_compression
        model = cls(d, coil_diameter, (free - probe.inactive_coils * d) / n, shear_modulus, poisson)
        if model.solid_length(free) >= loaded:
            raise ValueError(f'calibrated spring is solid under its static load (L1 = {loaded * 1e3:.1f} mm, '
                             f'Ls = {model.solid_length(free) * 1e3:.1f} mm); use a larger spring index')
        return model, free


# --- settings ----------------------------------------------------------------------------------

@dataclass(frozen=True)
class Settings:
    """What is varied, what is minimised, what must hold, and how DE searches (module doc)."""

    variables: tuple[str, ...] = ('length', 'tilt')     # any of VARIABLE_KINDS
    shared: tuple[str, ...] = ()                        # kinds with one value for all springs
    length_range: tuple[float, float] = (0.7, 1.5)      # free length / baseline free length
    tilt_limit_deg: float = 45.0                        # |phi| (paper: 45)
    azimuth_limit_deg: float = 90.0                     # |psi|
    position_limit: float = 0.010                       # |dx|, |dy| of each housing seat [m]
    feet_range: tuple[float, float] = (0.5, 2.0)        # grommet vertical / horizontal rate scale
    orders: int = 10                                    # running-speed orders 1..N
    line_frequencies: tuple[float, ...] = (60.0, 50.0)  # Hz
    combine: str = 'mean'                               # 'mean' | 'max' over line frequencies
    quantity: str = 'displacement'                      # 'displacement' | 'acceleration'
    sag_limit: float = 0.005                            # m
    lateral_clearance: float = 0.005                    # m
    static_tilt_limit_deg: float = 1.0                  # deg
    solid_clearance: float = 0.003                      # m of travel left to solid under static load
    frequency_margin: float = 0.10                      # relative distance to k f_run
    harmonic_bands: int = 3                             # k = 1..harmonic_bands
    inherited_modes: str = 'no_worse'                   # 'no_worse' | 'strict' | 'exempt'
    min_frequency: float = 1.0                          # Hz, positive-definiteness margin
    ground_force_limit: float = 1.0                     # grommet force RMS / baseline's, each line
    coil_diameter: float = 0.020                        # spring model calibration [m]
    spring_index: float = 9.0                           # D / d
    # differential evolution
    seed: int = 0
    workers: int = 1
    popsize: int = 12
    maxiter: int = 300
    tol: float = 1e-3
    mutation: tuple[float, float] = (0.5, 1.0)
    recombination: float = 0.7
    polish: bool = True

    def problems(self) -> list[str]:
        out = []
        bad = [v for v in self.variables if v not in VARIABLE_KINDS]
        if bad or not self.variables or len(set(self.variables)) != len(self.variables):
            out.append(f'variables: got {list(self.variables)}, expected distinct names from {list(VARIABLE_KINDS)}')
        if not set(self.shared) <= set(self.variables) - {'feet'}:
            out.append(f'shared: got {list(self.shared)}, expected spring variables among {list(self.variables)}')
        if 'azimuth' in self.variables and 'tilt' not in self.variables:
            out.append("variables: 'azimuth' needs 'tilt'")
        lo, hi = self.length_range
        if not 0.2 <= lo <= 1.0 <= hi <= 3.0:
            out.append(f'length_range: got {self.length_range}, expected 0.2 <= lo <= 1 <= hi <= 3')
        if not 0.0 < self.tilt_limit_deg <= 80.0:
            out.append(f'tilt_limit_deg: got {self.tilt_limit_deg}, expected (0, 80]')
        if not 0.0 < self.azimuth_limit_deg <= 180.0:
            out.append(f'azimuth_limit_deg: got {self.azimuth_limit_deg}, expected (0, 180]')
        if not 0.0 < self.position_limit <= 0.1:
            out.append(f'position_limit: got {self.position_limit}, expected (0, 0.1] m')
        lo, hi = self.feet_range
        if not 0.1 <= lo <= 1.0 <= hi <= 10.0:
            out.append(f'feet_range: got {self.feet_range}, expected 0.1 <= lo <= 1 <= hi <= 10')
        if not self.ground_force_limit > 0:
            out.append(f'ground_force_limit: got {self.ground_force_limit}, expected > 0 (inf: none)')
        if not 1 <= self.harmonic_bands <= 20:
            out.append(f'harmonic_bands: got {self.harmonic_bands}, expected 1..20')
        if not 1 <= self.orders <= 200:
            out.append(f'orders: got {self.orders}, expected 1..200')
        if not self.line_frequencies or not all(1.0 <= f <= 400.0 for f in self.line_frequencies):
            out.append(f'line_frequencies: got {list(self.line_frequencies)}, expected 1..400 Hz each')
        if self.combine not in ('mean', 'max'):
            out.append(f"combine: got {self.combine!r}, expected 'mean' or 'max'")
        if self.quantity not in ('displacement', 'acceleration'):
            out.append(f"quantity: got {self.quantity!r}, expected 'displacement' or 'acceleration'")
        if self.inherited_modes not in ('no_worse', 'strict', 'exempt'):
            out.append(f"inherited_modes: got {self.inherited_modes!r}, expected 'no_worse', 'strict' or 'exempt'")
        for name in ('sag_limit', 'lateral_clearance', 'static_tilt_limit_deg', 'solid_clearance'):
            if not getattr(self, name) > 0:
                out.append(f'{name}: must be > 0')
        if not 0.0 <= self.frequency_margin < 1.0:
            out.append(f'frequency_margin: got {self.frequency_margin}, expected [0, 1)')
        if self.popsize < 2 or self.maxiter < 1 or self.workers == 0 or self.workers < -1:
            out.append('popsize >= 2, maxiter >= 1, workers >= 1 or -1 (all cores)')
        return out


# --- evaluation --------------------------------------------------------------------------------

@dataclass(frozen=True)
class Evaluation:
    """Everything about one design: objective, responses, frequencies, statics, constraints."""

    x: np.ndarray
    objective: float                 # combined RMS [m or m/s^2]
    rms: dict                        # line Hz -> RMS
    amplitudes: dict                 # line Hz -> (orders, points, 3) peak amplitudes
    frequencies: np.ndarray          # 12 undamped coupled natural frequencies [Hz]
    rigid_base: np.ndarray           # 6 kit-on-rigid-base frequencies [Hz]
    static: np.ndarray               # kit static displacement under gravity (6) [m, rad]
    sag: float                       # downward static displacement of the kit CoM [m]
    lateral: float                   # max horizontal static displacement of the kit seats [m]
    static_tilt: float               # static tilt of the kit [rad]
    travel: np.ndarray               # loaded length - solid length, per spring [m]
    ground_force: np.ndarray         # per line: RMS force into the ground through the feet [N]
    separation: dict                 # line Hz -> (12, bands) relative distance to k f_run
    required: dict                   # line Hz -> (12, bands) required distance
    violations: dict                 # constraint -> normalised violation (0 = holds)
    springs: tuple                   # the design's params.Link springs
    free_length: np.ndarray
    loaded_length: np.ndarray
    tilt: np.ndarray                 # rad
    azimuth: np.ndarray              # rad
    offset: np.ndarray               # (n, 2) housing-seat offsets [m]

    @property
    def feasible(self) -> bool:
        return all(v <= 0.0 for v in self.violations.values())

    @property
    def frequency_margin(self) -> dict:
        """line Hz -> smallest (separation - required) over modes and bands (>= 0: holds)."""
        return {f: float((self.separation[f] - self.required[f]).min()) for f in self.separation}


@kernel
def _harmonic_batch(k, c, mass, gyro, big_w, w0, rhs, gather, foot_rows, foot_loss, amp, ground):
    """Eq. 17 for every design s and every (line, order) j, without temporaries.

    Solves ``[K_s - W_j^2 M + i W_j (C_s + w0_j G)] q = rhs_j`` by Gaussian elimination with
    partial pivoting (12x12, complex), then writes the housing-point amplitudes
    ``amp[s, j] = |gather q|`` and the grommet forces' squared magnitude
    ``ground[s, j] = sum |(1 + i W_j eta_f) rows_s q|^2``.
    """
    n = k.shape[1]
    a = np.empty((n, n), dtype=np.complex128)
    q = np.empty(n, dtype=np.complex128)
    for s in range(k.shape[0]):
        for j in range(big_w.shape[0]):
            w = big_w[j]
            for r in range(n):
                for col in range(n):
                    a[r, col] = complex(k[s, r, col] - w * w * mass[r, col], w * (c[s, r, col] + w0[j] * gyro[r, col]))
                q[r] = rhs[j, r]
            for p in range(n):  # forward elimination, partial pivoting
                piv, best = p, abs(a[p, p])
                for r in range(p + 1, n):
                    v = abs(a[r, p])
                    if v > best:
                        piv, best = r, v
                if piv != p:
                    for col in range(p, n):
                        a[p, col], a[piv, col] = a[piv, col], a[p, col]
                    q[p], q[piv] = q[piv], q[p]
                inv = 1.0 / a[p, p]
                for r in range(p + 1, n):
                    f = a[r, p] * inv
                    if f != 0:
                        for col in range(p + 1, n):
                            a[r, col] -= f * a[p, col]
                        q[r] -= f * q[p]
            for p in range(n - 1, -1, -1):  # back substitution
                acc = q[p]
                for col in range(p + 1, n):
                    acc -= a[p, col] * q[col]
                q[p] = acc / a[p, p]
            for r in range(gather.shape[0]):
                acc = 0j
                for col in range(n):
                    acc += gather[r, col] * q[col]
                amp[s, j, r] = abs(acc)
            tot = 0.0
            for r in range(foot_rows.shape[1]):
                acc = 0j
                for col in range(n):
                    acc += foot_rows[s, r, col] * q[col]
                acc *= complex(1.0, w * foot_loss[r])
                tot += acc.real * acc.real + acc.imag * acc.imag
            ground[s, j] = tot


class SuspensionProblem:
    """The optimisation problem for one compressor: picklable, cheap to evaluate.

    The kit loads per line frequency (they depend on mechanism, gas, motor and line only), the
    mass, tube and grommet matrices and the baseline springs' calibrated spring models are built
    once. Scoring a batch of designs (:meth:`scores`, ~60 us of CPU per design) assembles the
    springs' contributions vectorised over springs and designs, runs three static fixed-point
    passes (6x6 solves), the 12x12 and 6x6 symmetric eigenvalue problems and, in one compiled
    loop, the complex 12x12 solves of every order at every line frequency.
    """

    def __init__(self, comp: params.Compressor, settings: Settings = Settings(), loads: dict | None = None):
        """``loads`` (tests, studies) replaces the model's kit loads: ``{line Hz: (shaft speed
        [rad/s], complex kit loads (orders x 6))}`` for every line in ``settings.line_frequencies``."""
        problems = settings.problems()
        if problems:
            raise ValueError('; '.join(problems))
        self.comp, self.settings = comp, settings
        self.n = len(comp.springs)
        base = suspension.assemble(comp)
        fixed = suspension.assemble(comp, {'springs': (), 'feet': ()})
        self.mass, self.gyro = base.mass, base.gyro
        self.k_fixed, self.c_fixed = fixed.stiffness, fixed.damping
        self.hcm = np.asarray(comp.housing.cm, dtype=float)
        # feet split into their axial and lateral parts (the 'feet' variables scale each)
        self.feet_k, self.feet_c = np.zeros((2, 12, 12)), np.zeros((2, 12, 12))
        self.foot_rows, foot_loss = np.zeros((2, 3 * len(comp.feet), 12)), []
        for i, foot in enumerate(comp.feet):
            gf = suspension._link_gather(foot, self.hcm, grounded=True)
            a = foot.unit_axis
            ce = foot.loss_factor / (2 * math.pi * foot.reference_frequency)
            foot_loss += [ce] * 3
            for j, kg in enumerate((foot.axial_stiffness * np.outer(a, a),
                                    foot.lateral_stiffness * (np.eye(3) - np.outer(a, a)))):
                self.feet_k[j] += gf.T @ kg @ gf
                self.feet_c[j] += ce * gf.T @ kg @ gf
                self.foot_rows[j, 3 * i:3 * i + 3] = kg @ gf   # force of foot i on the ground
        self.foot_loss = np.array(foot_loss)
        self.minv_chol = np.linalg.inv(np.linalg.cholesky(self.mass))
        self.kit_chol = np.linalg.inv(np.linalg.cholesky(self.mass[KIT, KIT]))
        self.weight = np.array([0.0, 0.0, -comp.kit.mass * G0, 0.0, 0.0, 0.0])
        self.points = np.array([s.position for s in comp.sensors], dtype=float).reshape(-1, 3)
        if not len(self.points):
            raise ValueError('the configuration has no sensors: no housing points to evaluate')
        self.gather = np.vstack([base.housing_point(p) for p in self.points])  # (3P, 12)
        # loads: once per line frequency
        self.lines = tuple(float(f) for f in settings.line_frequencies)
        self.speed, per_line = {}, []
        for f in self.lines:
            if loads is None:
                orbit = harmonic.periodic_orbit(comp, f)
                self.speed[f] = orbit.mean_speed
                per_line.append(harmonic.load_harmonics(comp, orbit, settings.orders))
            else:
                self.speed[f] = float(loads[f][0])
                per_line.append(np.asarray(loads[f][1], dtype=complex).reshape(settings.orders, 6))
        k = np.arange(1, settings.orders + 1)
        self.big_w = np.concatenate([k * self.speed[f] for f in self.lines])           # (L N,)
        self.w0 = np.repeat([self.speed[f] for f in self.lines], settings.orders)
        self.rhs = np.zeros((len(self.lines) * settings.orders, 12), dtype=complex)
        self.rhs[:, KIT] = np.concatenate(per_line)
        self.weights = (self.big_w ** 2 if settings.quantity == 'acceleration' else np.ones_like(self.big_w)) ** 2
        self.bands = {f: np.arange(1, settings.harmonic_bands + 1) * self.speed[f] / (2 * math.pi)
                      for f in self.lines}
        # baseline springs -> spring models, seats, tilt planes
        sp = comp.springs
        self.loss = np.array([s.loss_factor / (2 * math.pi * s.reference_frequency) for s in sp])
        self.base_pos = np.array([s.position for s in sp], dtype=float)
        if any(abs(s.unit_axis[2]) < 1 - 1e-9 for s in sp):
            raise ValueError('the baseline springs must be vertical (the spring model is calibrated on them)')
        self._base_k = np.array([s.axial_stiffness for s in sp])
        self._base_lat = np.array([s.lateral_stiffness for s in sp])
        base_static = np.linalg.solve(base.stiffness[KIT, KIT], self.weight)
        base_delta = -np.array([(suspension.point_transform(r) @ base_static)[2] for r in self.base_pos])
        self.models, free = [], []
        for s, dlt in zip(sp, base_delta):
            m, l0 = SpringModel.calibrate(s.axial_stiffness, s.lateral_stiffness, float(dlt),
                                          settings.coil_diameter, settings.spring_index)
            self.models.append(m)
            free.append(l0)
        self.base_free = np.array(free)
        self.base_delta = base_delta
        self.base_loaded = self.base_free - base_delta
        self.seat = self.base_pos - np.outer(self.base_loaded / 2, [0.0, 0.0, 1.0])
        r_xy = np.linalg.norm(self.base_pos[:, :2], axis=1)
        if np.any(r_xy < 1e-6):
            raise ValueError('a spring on the kit\'s vertical CoM axis has no tilt plane (radial direction)')
        radial = self.base_pos[:, :2] / r_xy[:, None]
        self.radial = np.column_stack([radial, np.zeros(self.n)])
        self.tangent = np.cross([0.0, 0.0, 1.0], self.radial)
        self._wire = np.array([m.wire_diameter for m in self.models])
        self._coil = np.array([m.coil_diameter for m in self.models])
        self._pitch = np.array([m.pitch for m in self.models])
        self._g = np.array([m.shear_modulus for m in self.models])
        self._c1 = np.array([m.c1 for m in self.models])
        self._c2 = np.array([m.c2 for m in self.models])
        self.names, self.bounds = self._variables()
        self.x0 = self.baseline_vector()
        self.baseline = None
        self.baseline = self.evaluate(self.x0)

    # design vector <-> geometry
    def _variables(self):
        """Names, bounds and layout ``(kind, start, count)`` of the design vector.

        Lengths are ratios to each spring's baseline free length, angles in degrees, seat offsets
        in millimetres; a kind listed in ``settings.shared`` has one value for all springs.
        """
        s, names, bounds, layout = self.settings, [], [], []
        for kind in s.variables:
            start = len(names)
            who = ['*'] if kind in s.shared else [str(i) for i in range(self.n)]
            for w in who if kind != 'feet' else []:
                if kind == 'length':
                    names.append(f'springs[{w}].length_ratio')
                    bounds.append(tuple(float(v) for v in s.length_range))
                elif kind == 'tilt':
                    names.append(f'springs[{w}].tilt_deg')
                    bounds.append((-s.tilt_limit_deg, s.tilt_limit_deg))
                elif kind == 'azimuth':
                    names.append(f'springs[{w}].azimuth_deg')
                    bounds.append((-s.azimuth_limit_deg, s.azimuth_limit_deg))
                else:
                    names += [f'springs[{w}].dx_mm', f'springs[{w}].dy_mm']
                    bounds += [(-1e3 * s.position_limit, 1e3 * s.position_limit)] * 2
            if kind == 'feet':
                names += ['feet.axial_scale', 'feet.lateral_scale']
                bounds += [tuple(float(v) for v in s.feet_range)] * 2
            layout.append((kind, start, len(names) - start))
        self._layout = layout
        return names, bounds

    def baseline_vector(self) -> np.ndarray:
        """The baseline design: length ratios and grommet scales 1, angles and offsets 0."""
        return np.array([1.0 if n.endswith(('length_ratio', '_scale')) else 0.0 for n in self.names])

    def unpack(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(free length [m], tilt [rad], azimuth [rad] (each (..., n)), seat offset (..., n, 2) [m])."""
        x = np.asarray(x, dtype=float)
        lead = x.shape[:-1]
        out = {'length': np.ones(lead + (self.n,)), 'tilt': np.zeros(lead + (self.n,)),
               'azimuth': np.zeros(lead + (self.n,)), 'position': np.zeros(lead + (self.n, 2))}
        for kind, start, count in self._layout:
            seg = x[..., start:start + count]
            if kind == 'position':
                out[kind] = np.broadcast_to(1e-3 * seg.reshape(lead + (-1, 2)), lead + (self.n, 2))
            elif kind != 'feet':
                out[kind] = np.broadcast_to(seg, lead + (self.n,))
        return (self.base_free * out['length'], np.radians(out['tilt']), np.radians(out['azimuth']),
                out['position'])

    def feet_scale(self, x) -> np.ndarray:
        """(axial, lateral) scale of the grommet rates, (..., 2) (ones unless 'feet' is a variable)."""
        x = np.asarray(x, dtype=float)
        if 'feet' not in self.settings.variables:
            return np.ones(x.shape[:-1] + (2,))
        j = self.names.index('feet.axial_scale')
        return x[..., j:j + 2]

    @staticmethod
    def _transforms(r):
        """T(r) = [I, -[r]x] for each r (..., 3) -> (..., 3, 6): d = u + theta x r."""
        t = np.zeros(r.shape[:-1] + (3, 6))
        t[..., 0, 0] = t[..., 1, 1] = t[..., 2, 2] = 1.0
        t[..., 0, 4], t[..., 0, 5] = r[..., 2], -r[..., 1]
        t[..., 1, 3], t[..., 1, 5] = -r[..., 2], r[..., 0]
        t[..., 2, 3], t[..., 2, 4] = r[..., 1], -r[..., 0]
        return t

    def _core(self, x) -> dict:
        """Everything about a batch of designs x (S, n_var), vectorised over designs and springs."""
        s = self.settings
        x = np.atleast_2d(np.asarray(x, dtype=float))
        n_s = len(x)
        free, tilt, azim, off = self.unpack(x)
        d = np.cos(azim)[..., None] * self.radial + np.sin(azim)[..., None] * self.tangent
        axis = np.cos(tilt)[..., None] * np.array([0.0, 0.0, 1.0]) - np.sin(tilt)[..., None] * d
        seat = self.seat + np.concatenate([off, np.zeros(off.shape[:-1] + (1,))], axis=-1)
        n_act = (free - 2.0 * self._wire) / self._pitch
        k_ax = self._g * self._wire ** 4 / (8.0 * self._coil ** 3 * n_act)
        solid = (n_act + 2.0) * self._wire
        aa = axis[..., :, None] * axis[..., None, :]
        # fixed point on the loaded length: start from the baseline's compression scaled by the
        # rate (same load share), solve the statics, rebuild with that compression
        delta = self.base_delta * self._base_k / k_ax
        for _ in range(FIXED_POINT_PASSES):
            loaded = free - delta
            k_lat = k_ax / (self._c1 * (loaded / self._coil) ** 2 + self._c2)
            pos = seat + 0.5 * loaded[..., None] * axis
            t_kit = self._transforms(pos)                                      # (S, n, 3, 6)
            kg = k_lat[..., None, None] * np.eye(3) + (k_ax - k_lat)[..., None, None] * aa
            k_kk = self.k_fixed[KIT, KIT] + (np.swapaxes(t_kit, -1, -2) @ kg @ t_kit).sum(axis=1)
            static = np.linalg.solve(k_kk, np.broadcast_to(self.weight[:, None], (n_s, 6, 1)))[..., 0]
            delta = -np.einsum('sna,snai,si->sn', axis, t_kit, static)
        # statics at the CoM and the kit-side seats (spring tops)
        d_tops = (self._transforms(seat + loaded[..., None] * axis) @ static[:, None, :, None])[..., 0]
        # 12x12 matrices: kit minus housing across each spring
        g = np.concatenate([t_kit, -self._transforms(pos - self.hcm)], axis=-1)   # (S, n, 3, 12)
        gt_k = np.swapaxes(g, -1, -2) @ kg
        fs = self.feet_scale(x)
        k = self.k_fixed + (gt_k @ g).sum(axis=1) + np.einsum('sj,jab->sab', fs, self.feet_k)
        c = self.c_fixed + ((gt_k * self.loss[:, None, None]) @ g).sum(axis=1) + np.einsum('sj,jab->sab', fs,
                                                                                              self.feet_c)
        w2 = np.linalg.eigvalsh(self.minv_chol @ k @ self.minv_chol.T)
        w2k = np.linalg.eigvalsh(self.kit_chol @ k_kk @ self.kit_chol.T)
        # harmonic response: every order of every line of every design (compiled, no temporaries)
        n_l, n_j = len(self.lines), len(self.big_w)
        amp = np.empty((n_s, n_j, self.gather.shape[0]))
        g2 = np.empty((n_s, n_j))
        rows = np.ascontiguousarray(np.einsum('sj,jab->sab', fs, self.foot_rows))
        _harmonic_batch(np.ascontiguousarray(k), np.ascontiguousarray(c), self.mass, self.gyro, self.big_w, self.w0,
                        self.rhs, self.gather, rows, self.foot_loss, amp, g2)
        energy = (amp ** 2).sum(axis=-1) * self.weights / (2.0 * len(self.points))
        rms = np.sqrt(energy.reshape(n_s, n_l, s.orders).sum(axis=-1))                    # (S, L)
        ground = np.sqrt(g2.reshape(n_s, n_l, s.orders).sum(axis=-1) / 2)
        return {'x': x, 'free': free, 'tilt': tilt, 'azimuth': azim, 'offset': off, 'axis': axis, 'pos': pos,
                'k_ax': k_ax, 'k_lat': k_lat, 'loaded': loaded, 'travel': loaded - solid, 'static': static,
                'sag': -static[:, 2], 'lateral': np.hypot(d_tops[..., 0], d_tops[..., 1]).max(axis=1),
                'static_tilt': np.hypot(static[:, 3], static[:, 4]),
                'freqs': np.sqrt(np.clip(w2, 0.0, None)) / (2 * math.pi),
                'f_kit': np.sqrt(np.clip(w2k, 0.0, None)) / (2 * math.pi),
                'amp': amp, 'rms': rms, 'ground': ground,
                'objective': rms.mean(axis=1) if s.combine == 'mean' else rms.max(axis=1)}

    def _constraints(self, r: dict) -> tuple[dict, dict, dict]:
        """Normalised violations (S,) per constraint (0 = holds), band separations and requirements."""
        s, base = self.settings, self.baseline
        viol = {'sag': np.clip(r['sag'] / s.sag_limit - 1.0, 0.0, None),
                'lateral_clearance': np.clip(r['lateral'] / s.lateral_clearance - 1.0, 0.0, None),
                'static_tilt': np.clip(r['static_tilt'] / math.radians(s.static_tilt_limit_deg) - 1.0, 0.0, None),
                'solid_clearance': np.clip(1.0 - r['travel'] / s.solid_clearance, 0.0, None).max(axis=1),
                'positive_definite': np.clip(1.0 - np.minimum(r['freqs'].min(axis=1), r['f_kit'].min(axis=1))
                                             / s.min_frequency, 0.0, None),
                'ground_force': (np.zeros(len(r['x'])) if base is None else np.clip(
                    r['ground'] / (s.ground_force_limit * base.ground_force) - 1.0, 0.0, None).sum(axis=1))}
        sep, req = {}, {}
        worst = np.zeros(len(r['x']))
        for f in self.lines:
            sep[f] = np.abs(r['freqs'][:, :, None] / self.bands[f] - 1.0)              # (S, 12, bands)
            ref = sep[f] if base is None else base.separation[f][None]
            if s.inherited_modes == 'strict':
                req[f] = np.full_like(sep[f], s.frequency_margin)
            elif s.inherited_modes == 'no_worse':   # a mode the baseline has inside a band must not move closer
                req[f] = np.minimum(s.frequency_margin, ref)
            else:                                   # 'exempt': such modes are free, all others need the margin
                req[f] = np.where(ref < s.frequency_margin, 0.0, s.frequency_margin) + 0.0 * sep[f]
            if s.frequency_margin > 0:
                worst += np.clip(req[f] - sep[f], 0.0, None).sum(axis=(1, 2)) / s.frequency_margin
        viol['frequency_margin'] = worst
        return viol, sep, req

    def scores(self, x) -> np.ndarray:
        """DE scores of designs x (S, n_var): RMS / RMS_baseline if feasible, else PENALTY + violations."""
        r = self._core(x)
        viol = self._constraints(r)[0]
        total = sum(viol.values())
        obj = r['objective'] / self.baseline.objective
        bad = (total > 0.0) | ~np.isfinite(obj)
        return np.where(bad, PENALTY + np.where(np.isfinite(total), total, 1e6), obj)

    def __call__(self, x) -> float:
        """DE score of one design (see :meth:`scores`)."""
        return float(self.scores(np.asarray(x, dtype=float)[None])[0])

    def evaluate(self, x) -> Evaluation:
        """Full evaluation of design ``x`` (see :class:`Evaluation`)."""
        r = self._core(np.asarray(x, dtype=float)[None])
        viol, sep, req = self._constraints(r)
        r = {key: v[0] for key, v in r.items()}
        springs = tuple(dataclasses.replace(
            base, position=tuple(float(v) for v in p), axis=tuple(float(v) for v in a),
            axial_stiffness=float(ka), lateral_stiffness=float(kl))
            for base, p, a, ka, kl in zip(self.comp.springs, r['pos'], r['axis'], r['k_ax'], r['k_lat']))
        n_ord = self.settings.orders
        amplitudes = {f: r['amp'][i * n_ord:(i + 1) * n_ord].reshape(n_ord, len(self.points), 3)
                      for i, f in enumerate(self.lines)}
        return Evaluation(r['x'].copy(), float(r['objective']), {f: float(v) for f, v in zip(self.lines, r['rms'])},
                          amplitudes, r['freqs'], r['f_kit'], r['static'], float(r['sag']), float(r['lateral']),
                          float(r['static_tilt']), r['travel'], r['ground'], {f: v[0] for f, v in sep.items()},
                          {f: v[0] for f, v in req.items()}, {key: float(v[0]) for key, v in viol.items()},
                          springs, r['free'], r['loaded'], r['tilt'], r['azimuth'], r['offset'])

    def compressor(self, x) -> params.Compressor:
        """The compressor with design ``x``'s springs (and feet), revalidated through the schema."""
        fs = self.feet_scale(x)
        feet = tuple(dataclasses.replace(f, axial_stiffness=float(f.axial_stiffness * fs[0]),
                                         lateral_stiffness=float(f.lateral_stiffness * fs[1])) for f in self.comp.feet)
        comp = dataclasses.replace(self.comp, springs=self.evaluate(x).springs, feet=feet)
        return params.from_mapping(to_mapping(comp), '<optimised design>')


# --- optimisation ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Result:
    """An optimisation run: the baseline and optimum evaluations and how the search went."""

    problem: SuspensionProblem
    baseline: Evaluation
    optimum: Evaluation
    nfev: int
    nit: int
    wall_s: float
    message: str
    settings: Settings
    time_domain: dict | None = field(default=None)

    @property
    def reduction_percent(self) -> float:
        return 100.0 * (1.0 - self.optimum.objective / self.baseline.objective)

    @property
    def evaluations_per_s(self) -> float:
        return self.nfev / self.wall_s if self.wall_s > 0 else float('nan')

    def reduction_by_line(self) -> dict:
        return {f: 100.0 * (1.0 - self.optimum.rms[f] / self.baseline.rms[f]) for f in self.baseline.rms}


_WORKER_PROBLEM: 'SuspensionProblem | None' = None


def _init_worker(problem: 'SuspensionProblem') -> None:
    global _WORKER_PROBLEM
    _WORKER_PROBLEM = problem


def _score_chunk(x: np.ndarray) -> np.ndarray:
    return _WORKER_PROBLEM.scores(x)


class BatchMap:
    """The map-like ``workers`` given to differential_evolution: whole-population batches.

    DE evaluates a generation as ``workers(func, population)``. Instead of one call per candidate
    (~0.5 ms of numpy overhead each), the population is split into ``workers`` chunks and each
    chunk is scored by :meth:`SuspensionProblem.scores` in one vectorised pass (in-process for one
    worker, else in a persistent process pool that received the problem once). ``func`` is DE's
    wrapper of the same problem and is not called. Scores are identical for any chunking (the
    batched linear algebra is per-matrix), so the result does not depend on ``workers``.
    """

    def __init__(self, problem: 'SuspensionProblem', workers: int = 1):
        import multiprocessing as mp
        import os
        self.problem = problem
        self.workers = (os.cpu_count() or 1) if workers == -1 else int(workers)
        self.calls = 0
        self._pool = None
        if self.workers > 1:
            methods = mp.get_all_start_methods()
            ctx = mp.get_context('fork' if 'fork' in methods else 'spawn')
            self._pool = ctx.Pool(self.workers, initializer=_init_worker, initargs=(problem,))

    def __call__(self, func, iterable) -> list[float]:
        x = np.array(list(iterable), dtype=float)
        self.calls += len(x)
        if self._pool is None or len(x) < 2 * self.workers:
            return self.problem.scores(x).tolist()
        chunks = np.array_split(x, self.workers)
        return np.concatenate(self._pool.map(_score_chunk, chunks)).tolist()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool.join()
            self._pool = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def polish(problem: SuspensionProblem, x0: np.ndarray, maxiter: int = 200) -> tuple[np.ndarray, int]:
    """L-BFGS-B from DE's best point, gradients by forward differences in one batched call.

    Steps go inward from the bounds. A step across a constraint boundary meets the penalty jump,
    so the local search only ever accepts feasible, lower scores; returns (x, evaluations).
    """
    from scipy.optimize import minimize
    lo, hi = np.array(problem.bounds).T
    step = 1e-6 * (hi - lo)
    count = [0]

    def fun_grad(x):
        x = np.clip(x, lo, hi)
        h = np.where(x + step <= hi, step, -step)
        pts = np.vstack([x, x + np.diag(h)])
        sc = problem.scores(pts)
        count[0] += len(pts)
        return float(sc[0]), (sc[1:] - sc[0]) / h

    f0 = problem(x0)
    res = minimize(fun_grad, x0, jac=True, method='L-BFGS-B', bounds=list(zip(lo, hi)),
                   options={'maxiter': maxiter})
    x = np.clip(res.x, lo, hi)
    return (x if problem(x) < f0 else np.asarray(x0, dtype=float)), count[0] + 2


def optimize(comp: params.Compressor, settings: Settings = Settings(),
             problem: SuspensionProblem | None = None) -> Result:
    """Minimise the housing RMS over the suspension geometry (module doc) with DE.

    ``scipy.optimize.differential_evolution`` with a fixed ``seed``, the baseline in the initial
    population (``x0``), ``updating='deferred'`` and :class:`BatchMap` as its ``workers``;
    L-BFGS-B polishing when ``settings.polish``. The returned optimum is re-evaluated and checked:
    it satisfies every constraint the baseline satisfies and is never worse than the baseline.
    A prebuilt ``problem`` may be reused; ``settings`` may then differ from its own only in the
    search fields (``SEARCH_FIELDS``).
    """
    if problem is None:
        problem = SuspensionProblem(comp, settings)
    elif dataclasses.replace(problem.settings, **{k: getattr(settings, k) for k in SEARCH_FIELDS}) != settings:
        raise ValueError('optimize: settings differ from the problem\'s in more than the search fields '
                         f'{SEARCH_FIELDS}')
    s = settings
    t0 = time.perf_counter()
    with BatchMap(problem, s.workers) as pool:
        res = differential_evolution(problem, problem.bounds, seed=s.seed, workers=pool, updating='deferred',
                                     popsize=s.popsize, maxiter=s.maxiter, tol=s.tol, mutation=s.mutation,
                                     recombination=s.recombination, polish=False, x0=problem.x0,
                                     init='latinhypercube')
    x, nfev, message = res.x, int(res.nfev), str(res.message)
    if s.polish:
        x, n_pol = polish(problem, x)
        nfev += n_pol
        message += f'; polished ({n_pol} evaluations)'
    wall = time.perf_counter() - t0
    best = problem.evaluate(x)
    if not best.feasible or best.objective > problem.baseline.objective:
        best = problem.baseline  # only when nothing feasible beats the baseline (e.g. 'strict' margins)
    return Result(problem, problem.baseline, best, nfev, int(res.nit), wall, message, s)


# --- time-domain verification ------------------------------------------------------------------

def time_domain_check(comp: params.Compressor, scenario_path=None, window: tuple[float, float] | None = None,
                      orders: int = 10, window_s: float = 4.0) -> dict:
    """The paper scenario (start, run, stop at 10 s, 18 s) in the time domain, housing displacement.

    Drives :class:`~.integrator.Simulator` (the plant of ``compressor-vib simulate``) through the
    scenario's motor and line-frequency events with the sensor points' displacement as outputs.
    Returns the steady-state RMS over orders 1..``orders`` fitted by least squares in ``window``
    (mean speed from the crank angle there), the raw RMS of the window (mean removed, includes
    what is left of the start transient), and the peak displacement during the start (before
    the window) and after the stop. The default window is the last ``window_s`` seconds before
    the first motor-off event (the paper scenario: 6-10 s). ``spring_excursion_*`` are the largest
    dynamic kit-to-housing displacements across the springs (elastic centres) over the whole run,
    horizontal and vertical, to add to the static offsets when checking the kit's clearance.
    """
    from ..runtime import scenario as scen  # the one scenario loader (runtime; to be undone: model must not import it)
    from .integrator import N_STATE, Simulator
    path = Path(scenario_path) if scenario_path else params.default_config_path().parent / 'scenarios' / 'paper.yaml'
    sc = scen.load_scenario(path)
    st = suspension.assemble(comp)
    pts = [s.position for s in comp.sensors]
    n_pts, n_sp = len(pts), len(comp.springs)
    c = np.zeros((3 * (n_pts + n_sp), N_STATE))
    c[:3 * n_pts, :12] = np.vstack([st.housing_point(p) for p in pts])
    c[3 * n_pts:, :12] = np.vstack([st.kit_point(sp.position) - st.housing_point(sp.position) for sp in comp.springs])
    sim = Simulator(comp, fast_outputs=(c, None), structure=st, state_decimation=10 ** 9)
    h, end = sim.h, int(round(sc.duration / sim.h))
    events = sorted((int(math.ceil(e.at / h - 1e-9)), e) for e in sc.events)
    stop_t = next((e.at for e in sc.events if e.kind == 'motor' and not e.value), sc.duration)
    window = tuple(window) if window is not None else (max(0.0, stop_t - window_s), stop_t)
    fast, shaft, step = [], [], 0
    while step < end:
        while events and events[0][0] <= step:
            e = events.pop(0)[1]
            if e.kind == 'motor':
                sim.motor_on = bool(e.value)
            elif e.kind == 'line_frequency':
                sim.line_frequency = float(e.value)
            elif e.kind == 'line_frequency_ramp':
                sim.ramp_line(*e.value)
            else:
                raise ValueError(f'time-domain check: scenario event {e.kind!r} not supported')
        stop = min(end, events[0][0] if events else end)
        block = sim.step(stop - step)
        fast.append(block.fast)
        shaft.append(block.shaft[:, :2])
        step = stop
    y, sh = np.vstack(fast), np.vstack(shaft)
    rel = y[:, 3 * n_pts:].reshape(len(y), n_sp, 3)   # spring deflection about the static state
    y = y[:, :3 * n_pts]
    t = np.arange(1, len(y) + 1) * h
    sel = (t >= window[0]) & (t <= window[1])
    tw, yw = t[sel], y[sel]
    w0 = (sh[sel][-1, 0] - sh[sel][0, 0]) / (tw[-1] - tw[0])
    basis = [np.ones_like(tw)] + [f(k * w0 * (tw - tw[0])) for k in range(1, orders + 1) for f in (np.cos, np.sin)]
    coef = np.linalg.lstsq(np.array(basis).T, yw, rcond=None)[0]
    amp = np.hypot(coef[1::2], coef[2::2])                       # (orders, 3P)
    mag = np.linalg.norm(y.reshape(len(y), n_pts, 3), axis=2).max(axis=1)
    return {'scenario': sc.name, 'window_s': list(window), 'speed_hz': float(w0 / (2 * math.pi)),
            'steady_rms_m': float(math.sqrt((amp ** 2).sum() / (2 * n_pts))),
            'window_raw_rms_m': float(math.sqrt(((yw - yw.mean(axis=0)) ** 2).sum(axis=1).mean() / n_pts)),
            'start_peak_m': float(mag[t < window[0]].max()),
            'stop_peak_m': float(mag[t >= stop_t].max()) if stop_t < sc.duration else float('nan'),
            'spring_excursion_horizontal_m': float(np.hypot(rel[..., 0], rel[..., 1]).max()),
            'spring_excursion_vertical_m': float(np.abs(rel[..., 2]).max()),
            'order_amplitudes_m': amp.reshape(orders, n_pts, 3).tolist(),
            'spectrum': _window_spectrum(yw, h, n_pts)}


def _window_spectrum(yw: np.ndarray, h: float, n_pts: int) -> dict:
    """Amplitude spectrum (peak, Hann, 3 axes in quadrature, mean over points) of the window, <= 400 Hz."""
    win = np.hanning(len(yw))
    spec = np.abs(np.fft.rfft((yw - yw.mean(axis=0)) * win[:, None], axis=0)) * 2.0 / win.sum()
    freq = np.fft.rfftfreq(len(yw), h)
    keep = freq <= 400.0
    mag = np.sqrt((spec[keep] ** 2).reshape(keep.sum(), n_pts, 3).sum(axis=2).mean(axis=1))
    return {'frequency_hz': freq[keep].tolist(), 'amplitude_m': mag.tolist()}


# --- output ------------------------------------------------------------------------------------

def to_mapping(obj):
    """A validated dataclass tree as plain YAML-safe data (tuples -> lists, numpy -> Python)."""
    if dataclasses.is_dataclass(obj):
        return {f.name: to_mapping(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, (tuple, list)):
        return [to_mapping(v) for v in obj]
    if isinstance(obj, (np.floating, float)):
        return float(obj)
    if isinstance(obj, (np.integer,)):
        return int(obj)
    return obj


def dump_compressor(comp: params.Compressor, path, header: str = '') -> None:
    """Write a complete compressor YAML that :func:`params.load_compressor` accepts."""
    text = yaml.safe_dump(to_mapping(comp), sort_keys=False, default_flow_style=None, width=110)
    lines = ''.join(f'# {ln}\n' if ln else '#\n' for ln in header.splitlines())
    Path(path).write_text(lines + text, encoding='utf-8')
    params.load_compressor(path)  # what we write must load


def design_table(ev: Evaluation) -> list[dict]:
    """Per-spring design: free/loaded length, tilt, azimuth, offsets, rates, position."""
    return [{'spring': i, 'free_length_mm': 1e3 * float(ev.free_length[i]),
             'loaded_length_mm': 1e3 * float(ev.loaded_length[i]), 'tilt_deg': math.degrees(ev.tilt[i]),
             'azimuth_deg': math.degrees(ev.azimuth[i]), 'seat_offset_mm': (1e3 * ev.offset[i]).tolist(),
             'axial_stiffness_n_per_m': sp.axial_stiffness, 'lateral_stiffness_n_per_m': sp.lateral_stiffness,
             'position_m': list(sp.position), 'axis': list(sp.axis)} for i, sp in enumerate(ev.springs)]


def active_limits(problem: SuspensionProblem, ev: Evaluation, tol: float = 0.02) -> list[dict]:
    """What holds a design back: constraints within ``tol`` of their limit, variables at a bound
    (within ``tol`` of the range) and modes within 0.2 % of their required band distance."""
    s, out = problem.settings, []
    for name, value, limit in (('sag', ev.sag, s.sag_limit), ('lateral_clearance', ev.lateral, s.lateral_clearance),
                               ('static_tilt', ev.static_tilt, math.radians(s.static_tilt_limit_deg)),
                               ('solid_clearance', s.solid_clearance, float(ev.travel.min()))):
        if value >= (1 - tol) * limit:
            out.append({'constraint': name, 'value': value, 'limit': limit})
    if problem.baseline is not None and math.isfinite(s.ground_force_limit):
        for f, g, g0 in zip(problem.lines, ev.ground_force, problem.baseline.ground_force):
            if g >= (1 - tol) * s.ground_force_limit * g0:
                out.append({'constraint': 'ground_force', 'line_hz': f, 'value': float(g),
                            'limit': float(s.ground_force_limit * g0)})
    for name, v, (lo, hi) in zip(problem.names, ev.x, problem.bounds):
        if min(v - lo, hi - v) <= tol * (hi - lo):
            out.append({'variable': name, 'value': float(v), 'bound': float(lo if v - lo < hi - v else hi)})
    for f in problem.lines:
        slack = ev.separation[f] - ev.required[f]
        for m, b in zip(*np.nonzero((slack < 2e-3) & (ev.required[f] > 0))):
            out.append({'constraint': 'frequency_margin', 'line_hz': f, 'mode': int(m) + 1,
                        'mode_hz': float(ev.frequencies[m]), 'order': int(b) + 1,
                        'band_hz': float(problem.bands[f][b]), 'separation': float(ev.separation[f][m, b]),
                        'required': float(ev.required[f][m, b])})
    return out


def baseline_band_modes(problem: SuspensionProblem) -> list[dict]:
    """Modes the baseline already has closer than the margin to a band (they need 'inherited_modes')."""
    b, s, out = problem.baseline, problem.settings, []
    for f in problem.lines:
        for m, k in zip(*np.nonzero(b.separation[f] < s.frequency_margin)):
            out.append({'line_hz': f, 'mode': int(m) + 1, 'mode_hz': float(b.frequencies[m]), 'order': int(k) + 1,
                        'band_hz': float(problem.bands[f][k]), 'separation': float(b.separation[f][m, k])})
    return out


def summary(result: Result, unit_scale: float = 1e6) -> dict:
    """JSON-ready summary of a run (lengths in mm / um, angles in degrees)."""
    p, b, o = result.problem, result.baseline, result.optimum
    s = result.settings
    unit = 'um' if s.quantity == 'displacement' else 'um/s^2'

    def constraints(ev):
        return {'sag_mm': 1e3 * ev.sag, 'sag_limit_mm': 1e3 * s.sag_limit,
                'lateral_offset_mm': 1e3 * ev.lateral, 'lateral_clearance_mm': 1e3 * s.lateral_clearance,
                'static_tilt_deg': math.degrees(ev.static_tilt), 'static_tilt_limit_deg': s.static_tilt_limit_deg,
                'min_travel_to_solid_mm': 1e3 * float(ev.travel.min()),
                'solid_clearance_mm': 1e3 * s.solid_clearance,
                'lowest_mode_hz': float(min(ev.frequencies.min(), ev.rigid_base.min())),
                'frequency_margin_slack': {str(f): v for f, v in ev.frequency_margin.items()},
                'ground_force_rms_n': {str(f): float(g) for f, g in zip(p.lines, ev.ground_force)},
                'ground_force_limit_ratio': s.ground_force_limit,
                'violations': ev.violations, 'feasible': ev.feasible}

    def block(ev):
        return {'objective_rms': ev.objective * unit_scale,
                'rms_by_line': {str(f): v * unit_scale for f, v in ev.rms.items()},
                'order1_amplitude_by_line': {str(f): (ev.amplitudes[f][0] * unit_scale).tolist()
                                             for f in ev.amplitudes},
                'coupled_frequencies_hz': ev.frequencies.tolist(), 'rigid_base_frequencies_hz': ev.rigid_base.tolist(),
                'constraints': constraints(ev)}
    out = {'rms_reduction_percent': result.reduction_percent,
           'rms_reduction_by_line_percent': {str(f): v for f, v in result.reduction_by_line().items()},
           'baseline_rms': b.objective * unit_scale, 'optimized_rms': o.objective * unit_scale,
           'rms_unit': unit, 'objective': f'{s.combine} over lines {list(p.lines)} Hz of the housing {s.quantity} '
                                          f'RMS, orders 1..{s.orders}, {len(p.points)} sensor point(s)',
           'running_speed_hz': {str(f): w / (2 * math.pi) for f, w in p.speed.items()},
           'design_variables': dict(zip(p.names, o.x.tolist())),
           'design': design_table(o), 'baseline_design': design_table(b),
           'baseline': block(b), 'optimized': block(o),
           'active_limits': active_limits(p, o), 'baseline_modes_inside_margin': baseline_band_modes(p),
           'inherited_modes': s.inherited_modes, 'frequency_margin': s.frequency_margin,
           'search': {'method': 'scipy.optimize.differential_evolution', 'seed': s.seed, 'workers': s.workers,
                      'popsize': s.popsize, 'maxiter': s.maxiter, 'nfev': result.nfev, 'nit': result.nit,
                      'wall_s': result.wall_s, 'evaluations_per_s': result.evaluations_per_s,
                      'message': result.message, 'variables': list(s.variables)},
           'spring_model': [dataclasses.asdict(m) | {'baseline_free_length_m': float(l0)}
                            for m, l0 in zip(p.models, p.base_free)]}
    if result.time_domain:
        td = result.time_domain
        out['time_domain'] = {
            'scenario': td['baseline']['scenario'], 'window_s': td['baseline']['window_s'],
            'baseline_steady_rms_um': td['baseline']['steady_rms_m'] * 1e6,
            'optimized_steady_rms_um': td['optimized']['steady_rms_m'] * 1e6,
            'rms_reduction_percent': 100 * (1 - td['optimized']['steady_rms_m'] / td['baseline']['steady_rms_m']),
            'fd_reduction_percent_same_line': td['fd_reduction_percent'],
            'line_frequency_hz': td['line_frequency_hz'],
            'baseline_window_raw_rms_um': td['baseline']['window_raw_rms_m'] * 1e6,
            'optimized_window_raw_rms_um': td['optimized']['window_raw_rms_m'] * 1e6,
            'baseline_start_peak_um': td['baseline']['start_peak_m'] * 1e6,
            'optimized_start_peak_um': td['optimized']['start_peak_m'] * 1e6,
            'baseline_stop_peak_um': td['baseline']['stop_peak_m'] * 1e6,
            'optimized_stop_peak_um': td['optimized']['stop_peak_m'] * 1e6}
        for key in ('spring_excursion_horizontal_m', 'spring_excursion_vertical_m'):
            for tag in ('baseline', 'optimized'):
                out['time_domain'][f'{tag}_{key[:-2]}_mm'] = td[tag][key] * 1e3
        o_td = out['time_domain']
        o_td['clearance_with_transients_ok'] = bool(
            o.lateral + td['optimized']['spring_excursion_horizontal_m'] <= s.lateral_clearance)
    return out


def verify_time_domain(result: Result, optimized: params.Compressor) -> dict:
    """Run :func:`time_domain_check` for baseline and optimum; attach fd figures at the same line."""
    line = result.problem.comp.simulation.line_frequency
    td = {'baseline': time_domain_check(result.problem.comp, orders=result.settings.orders),
          'optimized': time_domain_check(optimized, orders=result.settings.orders), 'line_frequency_hz': line}
    if line in result.baseline.rms and result.settings.quantity == 'displacement':
        td['fd_reduction_percent'] = 100 * (1 - result.optimum.rms[line] / result.baseline.rms[line])
    else:
        td['fd_reduction_percent'] = float('nan')
    return td


def report_markdown(rep: dict) -> str:
    """Before/after tables (RMS, per-axis order-1 amplitudes, natural frequencies, statics, limits)."""
    b, o = rep['baseline'], rep['optimized']
    u = rep['rms_unit']
    lines = [f'# Suspension optimisation: {rep["rms_reduction_percent"]:.1f} % lower housing RMS', '',
             f'Objective: {rep["objective"]}. Variables: {", ".join(rep["search"]["variables"])}; '
             f'modes the baseline has inside the {100 * rep["frequency_margin"]:g} % margin: '
             f'`{rep["inherited_modes"]}`.', '',
             '| quantity | baseline | optimised | change |', '|---|---:|---:|---:|']

    def row(name, vb, vo, fmt='{:.3f}'):
        ch = f'{100 * (vo / vb - 1):+.1f} %' if vb else ''
        lines.append(f'| {name} | {fmt.format(vb)} | {fmt.format(vo)} | {ch} |')
    row(f'objective RMS [{u}]', b['objective_rms'], o['objective_rms'])
    for f in b['rms_by_line']:
        row(f'RMS at {f} Hz line [{u}]', b['rms_by_line'][f], o['rms_by_line'][f])
    for f in b['order1_amplitude_by_line']:
        for pi, (pb, po) in enumerate(zip(b['order1_amplitude_by_line'][f], o['order1_amplitude_by_line'][f])):
            for ax, vb, vo in zip('xyz', pb, po):
                row(f'1x amplitude {ax}, point {pi}, {f} Hz line [{u} peak]', vb, vo)
    cb, co = b['constraints'], o['constraints']
    row('static sag [mm] (limit {:g})'.format(cb['sag_limit_mm']), cb['sag_mm'], co['sag_mm'])
    row('lateral static offset at seats [mm] (limit {:g})'.format(cb['lateral_clearance_mm']),
        cb['lateral_offset_mm'], co['lateral_offset_mm'])
    row('static tilt [deg] (limit {:g})'.format(cb['static_tilt_limit_deg']), cb['static_tilt_deg'],
        co['static_tilt_deg'])
    row('min travel to solid [mm] (limit {:g})'.format(cb['solid_clearance_mm']), cb['min_travel_to_solid_mm'],
        co['min_travel_to_solid_mm'])
    for f in cb['ground_force_rms_n']:
        row(f'grommet force into the ground, {f} Hz line [N RMS] (limit x{cb["ground_force_limit_ratio"]:g})',
            cb['ground_force_rms_n'][f], co['ground_force_rms_n'][f])
    for f in cb['frequency_margin_slack']:
        row(f'frequency-margin slack at {f} Hz line [1] (>= 0 holds)', cb['frequency_margin_slack'][f],
            co['frequency_margin_slack'][f], '{:.4f}')
    if 'time_domain' in rep:
        td = rep['time_domain']
        row(f'time domain ({td["scenario"]}, {td["window_s"][0]:g}-{td["window_s"][1]:g} s) steady RMS [um]',
            td['baseline_steady_rms_um'], td['optimized_steady_rms_um'])
        row('time domain raw RMS of that window (incl. start transient) [um]', td['baseline_window_raw_rms_um'],
            td['optimized_window_raw_rms_um'])
        row('time domain start peak [um]', td['baseline_start_peak_um'], td['optimized_start_peak_um'])
        row('time domain stop peak [um]', td['baseline_stop_peak_um'], td['optimized_stop_peak_um'])
        row('largest dynamic horizontal excursion across a spring, whole run [mm]',
            td['baseline_spring_excursion_horizontal_mm'], td['optimized_spring_excursion_horizontal_mm'])
        row('largest dynamic vertical excursion across a spring, whole run [mm]',
            td['baseline_spring_excursion_vertical_mm'], td['optimized_spring_excursion_vertical_mm'])
    lines += ['', f'Feasible: baseline {cb["feasible"]}, optimised {co["feasible"]}.']
    if 'time_domain' in rep:
        ok = rep['time_domain']['clearance_with_transients_ok']
        lines += ['', f'Static lateral offset + largest start/stop excursion within the lateral clearance: '
                      f'{"yes" if ok else "NO (transients are not constrained by the search)"}.']
    if rep['baseline_modes_inside_margin']:
        lines += ['', 'Baseline modes already inside the frequency margin (no spring design can clear them):', '']
        lines += [f'- mode {m["mode"]} at {m["mode_hz"]:.2f} Hz is {100 * m["separation"]:.2f} % from '
                  f'{m["order"]}x = {m["band_hz"]:.2f} Hz at the {m["line_hz"]:g} Hz line'
                  for m in rep['baseline_modes_inside_margin']]
    if rep['active_limits']:
        lines += ['', 'Active limits at the optimum:', '']
        for lim in rep['active_limits']:
            if 'variable' in lim:
                lines.append(f'- variable {lim["variable"]} = {lim["value"]:.4g} at its bound {lim["bound"]:g}')
            elif lim['constraint'] == 'frequency_margin':
                lines.append(f'- mode {lim["mode"]} at {lim["mode_hz"]:.3f} Hz: {100 * lim["separation"]:.3f} % from '
                             f'{lim["order"]}x = {lim["band_hz"]:.2f} Hz at the {lim["line_hz"]:g} Hz line, '
                             f'required {100 * lim["required"]:.3f} %')
            else:
                lines.append(f'- {lim["constraint"]}: {lim["value"]:.4g} of limit {lim["limit"]:.4g}'
                             + (f' ({lim["line_hz"]:g} Hz line)' if 'line_hz' in lim else ''))
    lines += ['', '| mode | baseline coupled [Hz] | optimised coupled [Hz] | baseline rigid base [Hz] | '
              'optimised rigid base [Hz] |', '|---:|---:|---:|---:|---:|']
    rb, ro = b['rigid_base_frequencies_hz'], o['rigid_base_frequencies_hz']
    for i, (fb, fo) in enumerate(zip(b['coupled_frequencies_hz'], o['coupled_frequencies_hz'])):
        extra = f'{rb[i]:.2f} | {ro[i]:.2f}' if i < len(rb) else ' | '
        lines.append(f'| {i + 1} | {fb:.2f} | {fo:.2f} | {extra} |')
    lines += ['', '| spring | free length [mm] | loaded [mm] | tilt [deg] | azimuth [deg] | k_ax [N/m] | '
              'k_lat [N/m] | elastic centre [mm] |', '|---|---:|---:|---:|---:|---:|---:|---|']
    for tag, rows in (('baseline', rep['baseline_design']), ('optimised', rep['design'])):
        for r in rows:
            lines.append(f'| {r["spring"]} {tag} | {r["free_length_mm"]:.2f} | {r["loaded_length_mm"]:.2f} | '
                         f'{r["tilt_deg"]:.2f} | {r["azimuth_deg"]:.2f} | {r["axial_stiffness_n_per_m"]:.0f} | '
                         f'{r["lateral_stiffness_n_per_m"]:.0f} | '
                         + ', '.join(f'{1e3 * v:.1f}' for v in r['position_m']) + ' |')
    s = rep['search']
    lines += ['', f'Search: {s["method"]}, seed {s["seed"]}, workers {s["workers"]}, {s["nfev"]} evaluations, '
              f'{s["nit"]} generations, {s["wall_s"]:.1f} s ({s["evaluations_per_s"]:.0f} evaluations/s); '
              f'{s["message"]}.']
    return '\n'.join(lines) + '\n'


def spectrum_figure(result: Result, path) -> None:
    """Before/after figure: per-order housing amplitude at each line, and the time-domain spectrum."""
    import matplotlib
    matplotlib.use('Agg')
    import matplotlib.pyplot as plt
    p, b, o = result.problem, result.baseline, result.optimum
    td, st = result.time_domain, result.settings
    panels = len(p.lines) + (1 if td else 0)
    fig, axes = plt.subplots(panels, 1, figsize=(8, 2.8 * panels), squeeze=False)
    unit = 'um' if st.quantity == 'displacement' else 'um/s^2'
    k = np.arange(1, st.orders + 1)
    for ax, f in zip(axes[:, 0], p.lines):
        f0 = p.speed[f] / (2 * math.pi)
        for ev, label, c, dx in ((b, 'baseline', 'tab:gray', -0.2), (o, 'optimised', 'tab:blue', 0.2)):
            mag = np.sqrt((ev.amplitudes[f] ** 2).sum(axis=2).mean(axis=1)) * 1e6  # 3 axes, mean over points
            if st.quantity == 'acceleration':
                mag = mag * (k * p.speed[f]) ** 2
            ax.bar(k + dx, mag, width=0.4, color=c, label=f'{label}: RMS {ev.rms[f] * 1e6:.3f} {unit}')
        ax.set_yscale('log')
        ax.set_xticks(k, [f'{i}x\n{i * f0:.0f}' for i in k], fontsize=7)
        ax.set_title(f'housing {st.quantity} at the sensor point(s), {f:g} Hz line ({f0:.2f} Hz running speed)',
                     fontsize=9)
        ax.set_ylabel(f'peak [{unit}]')
        ax.legend(fontsize=8)
    axes[len(p.lines) - 1, 0].set_xlabel('order / frequency [Hz]', fontsize=8)
    if td:
        ax = axes[-1, 0]
        for key, label, c, lw in (('baseline', 'baseline', 'tab:gray', 1.6),
                                  ('optimized', 'optimised', 'tab:blue', 0.8)):
            sp = td[key]['spectrum']
            ax.semilogy(sp['frequency_hz'], np.asarray(sp['amplitude_m']) * 1e6, color=c, lw=lw,
                        label=f'{label}: steady orders RMS {td[key]["steady_rms_m"] * 1e6:.3f} um')
        ax.set_xlim(0, 400)
        ax.set_ylim(1e-5, None)
        w = td['baseline']['window_s']
        ax.set_title(f'time domain, {td["baseline"]["scenario"]} scenario at {td["line_frequency_hz"]:g} Hz, '
                     f'housing displacement {w[0]:g}-{w[1]:g} s (Hann)', fontsize=9)
        ax.set_ylabel('amplitude [um]')
        ax.set_xlabel('frequency [Hz]')
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
