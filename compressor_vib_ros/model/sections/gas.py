"""The ``gas:`` and ``circuit:`` sections: the polytropic cycle and the pressures in time."""

from __future__ import annotations

from dataclasses import dataclass

from ..schema import BOOL, CHOICE, known, param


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
