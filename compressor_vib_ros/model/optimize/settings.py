"""What the suspension optimisation varies, minimises and requires, and how it searches (paper
section 6).

Design variables (``variables``; default the paper's ``('length', 'tilt')``): ``length`` = free
length / baseline free length per spring, in ``length_range``; ``tilt`` = the spring axis' tilt
per spring [deg], ``|phi| <= tilt_limit_deg`` (the paper's 45 deg); ``azimuth`` turns the tilt
plane about z [deg]; ``position`` offsets each housing seat by dx, dy [mm]; ``feet`` scales the
grommets' axial and lateral rates (not a suspension variable). A kind in ``shared`` has one value
for all springs (one spring part number). The geometry is in :mod:`.design`, the constraints in
:mod:`.constraints`, the transients in :mod:`.transient`, the search in :mod:`.search`.
"""

from __future__ import annotations

from dataclasses import dataclass

VARIABLE_KINDS = ('length', 'tilt', 'azimuth', 'position', 'feet')
SEARCH_FIELDS = (
    'seed',
    'workers',
    'popsize',
    'maxiter',
    'tol',
    'mutation',
    'recombination',
    'polish',
)


@dataclass(frozen=True)
class Settings:
    """What is varied, what is minimised, what must hold, and how DE searches (module doc)."""

    variables: tuple[str, ...] = ('length', 'tilt')  # any of VARIABLE_KINDS
    shared: tuple[str, ...] = ()  # kinds with one value for all springs
    length_range: tuple[float, float] = (0.7, 1.5)  # free length / baseline free length
    tilt_limit_deg: float = 45.0  # |phi| (paper: 45)
    azimuth_limit_deg: float = 90.0  # |psi|
    position_limit: float = 0.010  # |dx|, |dy| of each housing seat [m]
    feet_range: tuple[float, float] = (0.5, 2.0)  # grommet vertical / horizontal rate scale
    orders: int = 10  # running-speed orders 1..N
    line_frequencies: tuple[float, ...] = (60.0, 50.0)  # Hz
    combine: str = 'mean'  # 'mean' | 'max' over line frequencies
    quantity: str = 'displacement'  # 'displacement' | 'acceleration'
    sag_limit: float = 0.005  # m
    lateral_clearance: float = 0.005  # m
    static_tilt_limit_deg: float = 1.0  # deg
    solid_clearance: float = 0.003  # m of travel left to solid under static load
    frequency_margin: float = 0.10  # relative distance to k f_run
    harmonic_bands: int = 3  # k = 1..harmonic_bands
    inherited_modes: str = 'no_worse'  # 'no_worse' | 'strict' | 'exempt'
    inherited_limits: str = 'no_worse'  # 'no_worse' | 'strict': limits the baseline exceeds
    min_frequency: float = 1.0  # Hz, positive-definiteness margin
    ground_force_limit: float = 1.0  # grommet force RMS / baseline's, each line
    transient_limit: float = 1.0  # start / stop peak of the housing displacement
    # / the baseline's (inf: not constrained)
    transient_clearance: bool = True  # static + transient excursion within the
    # lateral clearance and the travel to solid
    transient_tightening: float = 1.0  # (0, 1]: scales the transient limits down
    # (set by the time-domain confirmation)
    transient_rate: float = 200.0  # Hz, grid of the modal transient model
    start_window_s: float = 6.0  # the start peak is the largest before this
    stop_at_s: float = 10.0  # motor off (the paper's cycle)
    transient_duration_s: float = 18.0  # end of the start-stop run
    coil_diameter: float = 0.020  # spring model calibration [m]
    spring_index: float = 9.0  # D / d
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
        """Every invalid field, as readable messages (empty: the settings are usable)."""
        out = []
        bad = [v for v in self.variables if v not in VARIABLE_KINDS]
        if bad or not self.variables or len(set(self.variables)) != len(self.variables):
            out.append(
                f'variables: got {list(self.variables)}, '
                f'expected distinct names from {list(VARIABLE_KINDS)}'
            )
        if not set(self.shared) <= set(self.variables) - {'feet'}:
            out.append(
                f'shared: got {list(self.shared)}, '
                f'expected spring variables among {list(self.variables)}'
            )
        if 'azimuth' in self.variables and 'tilt' not in self.variables:
            out.append("variables: 'azimuth' needs 'tilt'")
        lo, hi = self.length_range
        if not 0.2 <= lo <= 1.0 <= hi <= 3.0:
            out.append(
                f'length_range: got {self.length_range}, expected 0.2 <= lo <= 1 <= hi <= 3'
            )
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
            out.append(
                f'ground_force_limit: got {self.ground_force_limit}, expected > 0 (inf: none)'
            )
        if not self.transient_limit > 0:
            out.append(f'transient_limit: got {self.transient_limit}, expected > 0 (inf: none)')
        if not 0.0 < self.transient_tightening <= 1.0:
            out.append(f'transient_tightening: got {self.transient_tightening}, expected (0, 1]')
        if not 20.0 <= self.transient_rate <= 2000.0:
            out.append(f'transient_rate: got {self.transient_rate}, expected 20..2000 Hz')
        if not 0.0 < self.start_window_s <= self.stop_at_s < self.transient_duration_s <= 120.0:
            out.append(
                f'start_window_s, stop_at_s, transient_duration_s: got {self.start_window_s}, '
                f'{self.stop_at_s}, {self.transient_duration_s}, '
                'expected 0 < start <= stop < end <= 120 s'
            )
        if not 1 <= self.harmonic_bands <= 20:
            out.append(f'harmonic_bands: got {self.harmonic_bands}, expected 1..20')
        if not 1 <= self.orders <= 200:
            out.append(f'orders: got {self.orders}, expected 1..200')
        if not self.line_frequencies or not all(1.0 <= f <= 400.0 for f in self.line_frequencies):
            out.append(
                f'line_frequencies: got {list(self.line_frequencies)}, expected 1..400 Hz each'
            )
        if self.combine not in ('mean', 'max'):
            out.append(f"combine: got {self.combine!r}, expected 'mean' or 'max'")
        if self.quantity not in ('displacement', 'acceleration'):
            out.append(
                f"quantity: got {self.quantity!r}, expected 'displacement' or 'acceleration'"
            )
        if self.inherited_limits not in ('no_worse', 'strict'):
            out.append(
                f"inherited_limits: got {self.inherited_limits!r}, expected 'no_worse' or 'strict'"
            )
        if self.inherited_modes not in ('no_worse', 'strict', 'exempt'):
            out.append(
                f'inherited_modes: got {self.inherited_modes!r}, '
                "expected 'no_worse', 'strict' or 'exempt'"
            )
        for name in ('sag_limit', 'lateral_clearance', 'static_tilt_limit_deg', 'solid_clearance'):
            if not getattr(self, name) > 0:
                out.append(f'{name}: must be > 0')
        if not 0.0 <= self.frequency_margin < 1.0:
            out.append(f'frequency_margin: got {self.frequency_margin}, expected [0, 1)')
        if self.popsize < 2 or self.maxiter < 1 or self.workers == 0 or self.workers < -1:
            out.append('popsize >= 2, maxiter >= 1, workers >= 1 or -1 (all cores)')
        return out
