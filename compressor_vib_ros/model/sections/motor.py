"""The ``motor:`` and ``protector:`` sections: torque-speed curve, thermal overload protector."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..kloss import kloss_fit
from ..line import LINE_RANGE, synchronous_speed
from ..schema import BOOL, CHOICE, INTEGER, known, param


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
