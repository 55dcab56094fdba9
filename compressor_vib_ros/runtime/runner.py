"""Run a plant through a scenario faster than real time (no ROS).

Events take effect at the first internal step at or after their time. The runner hands every
plant block to ``on_block`` and every input it applied to ``on_command`` (the offline bag logs
them on the topics the live node would have received them on); what turns blocks into messages
is the caller's (:mod:`..ros.recording`), so the same loop serves a bag, a notebook or the
optimiser's time-domain check.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable

from ..model.plant import Plant, PlantBlock
from .scenario import Event, Scenario, apply_changes

CHUNK_S = 0.25  # simulated seconds per plant advance


@dataclass(frozen=True)
class Command:
    """An input applied at the plant's integrator ``step``: ``kind`` 'motor' (``value`` on/off),
    'line_frequency' (``value`` [Hz]), 'line_frequency_ramp' (``value`` (to [Hz], duration [s]))
    or 'set' (``value`` the mapping of parameter changes).
    """

    step: int
    kind: str
    value: Any


@dataclass
class RunSummary:
    """What a run did: simulated seconds and wall seconds."""

    simulated_s: float
    wall_s: float


class ScenarioRunner:
    """Drives a :class:`Plant` through a :class:`Scenario`."""

    def __init__(self, plant: Plant, scenario: Scenario, raw_config: dict | None):
        self.plant, self.scenario, self.raw_config = plant, scenario, raw_config

    def run(
        self,
        on_block: Callable[[PlantBlock], None],
        on_command: Callable[[Command], None] | None = None,
        progress: Callable[[float], None] | None = None,
    ) -> RunSummary:
        """Run to the scenario's end; ``progress`` gets the fraction done after every block."""
        h = 1.0 / self.plant.rate
        end = int(round(self.scenario.duration / h))
        pending = [(int(math.ceil(e.at / h - 1e-9)), e) for e in self.scenario.events]
        chunk, start = max(1, int(CHUNK_S / h)), time.perf_counter()
        step = self.plant.step
        while step < end:
            while pending and pending[0][0] <= step:
                command = self._apply(pending.pop(0)[1])
                if on_command is not None:
                    on_command(command)
            stop = min(end, step + chunk, pending[0][0] if pending else end)
            on_block(self.plant.advance(stop - step))
            step = stop
            if progress:
                progress(step / end)
        return RunSummary(step * h, time.perf_counter() - start)

    def _apply(self, event: Event) -> Command:
        plant = self.plant
        if event.kind == 'motor':
            plant.motor_on = event.value
            return Command(plant.step, 'motor', bool(event.value))
        if event.kind == 'line_frequency':
            plant.sim.line_frequency = event.value
            return Command(plant.step, 'line_frequency', plant.sim.line_frequency)
        if event.kind == 'line_frequency_ramp':
            plant.sim.ramp_line(*event.value)
            return Command(plant.step, 'line_frequency_ramp', event.value)
        self.raw_config, comp = apply_changes(
            self.raw_config, event.value, f'{self.scenario.source} line {event.line}'
        )
        plant.set_compressor(comp)
        return Command(plant.step, 'set', event.value)
