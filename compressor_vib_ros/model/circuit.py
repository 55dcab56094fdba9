"""Slow start-up and stop physics: refrigerant-circuit pressures and the overload protector.

Both evolve on a coarse grid (``circuit.update_period``, 10 ms by default) next to the 20 kHz
integrator (:class:`~.plant.Plant` steps them between integrator segments aligned to that grid,
so results do not depend on how a caller splits its advances).

* **Pressures** (``params.Circuit``): first-order lags. Running, suction and discharge pressure
  tend to the gas cycle's nominal ``P_S``, ``P_D`` with ``pull_down_time``; stopped, both tend to
  ``equalised_pressure`` with ``equalisation_time``. Exact discretisation:
  ``p += (target - p) (1 - exp(-dt / tau))``. The cylinder's trapped gas follows through the
  valve model (its pressure is clipped to ``[P_S, P_D]``). A start against an unequalised
  pressure difference must compress to the full ``P_D`` from standstill: with a low-starting-
  torque motor the shaft stalls.
* **Protector** (``params.Protector``): a heat budget in seconds of locked-rotor time. Energised
  and below ``stall_speed_fraction`` of synchronous speed: ``heat += dt``; otherwise
  ``heat -= cooling_ratio dt`` (not below 0). At ``trip_time`` the protector opens and keeps the
  motor de-energised for ``reset_time``, then closes with ``heat = 0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .params import Circuit, GasCycle, Protector


@dataclass
class CircuitState:
    """Suction and discharge pressures [Pa]."""

    suction: float
    discharge: float

    @classmethod
    def initial(cls, circuit: Circuit, gas: GasCycle) -> 'CircuitState':
        if circuit.initial == 'equalised':
            return cls(circuit.equalised_pressure, circuit.equalised_pressure)
        return cls(gas.suction_pressure, gas.discharge_pressure)

    def advance(self, circuit: Circuit, gas: GasCycle, running: bool, dt: float) -> None:
        """Relax the pressures over ``dt`` [s] towards the running or the equalised values."""
        if running:
            tau, targets = circuit.pull_down_time, (gas.suction_pressure, gas.discharge_pressure)
        else:
            tau, targets = circuit.equalisation_time, (circuit.equalised_pressure,) * 2
        a = 1.0 - math.exp(-dt / tau)
        self.suction += (targets[0] - self.suction) * a
        self.discharge += (targets[1] - self.discharge) * a


@dataclass
class ProtectorState:
    """Heat budget [s of locked rotor] and the instant [s] until which the protector is open."""

    heat: float = 0.0
    open_until: float = -math.inf

    def is_open(self, t: float) -> bool:
        return t < self.open_until

    def advance(self, prot: Protector, stalled: bool, t: float, dt: float) -> None:
        """Heat while ``stalled`` (energised, too slow), cool otherwise; trip at ``trip_time``."""
        if self.is_open(t):
            return
        if stalled:
            self.heat += dt
        else:
            self.heat = max(0.0, self.heat - prot.cooling_ratio * dt)
        if self.heat >= prot.trip_time:
            self.open_until, self.heat = t + dt + prot.reset_time, 0.0
