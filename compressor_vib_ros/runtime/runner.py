"""Run a scenario faster than real time and log it as rosbag2-compatible MCAP.

parameters -> plant (integrator + sensors) -> streams (CDR batches) -> bag writer. Events take
effect at the first internal step at or after their time; every command that drove the run is
logged on the topic the live node would have received it on (``motor/enable``,
``line/frequency``) and parameter changes as YAML text on ``scenario/events``.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Callable

import yaml
from rclpy.serialization import serialize_message
from std_msgs.msg import Bool, Float64, String

from ..model.plant import Plant
from ..ros.diagnostics import Monitor, MonitorSettings
from .scenario import Event, Scenario, apply_changes
from ..ros.streams import Batch, StreamSettings, Streams

CHUNK_S = 0.25  # simulated seconds per plant advance
COMMAND_TOPICS = [('motor/enable', 'std_msgs/msg/Bool'), ('line/frequency', 'std_msgs/msg/Float64'),
                  ('scenario/events', 'std_msgs/msg/String')]

Sink = Callable[[str, list[int], list[bytes]], None]  # (relative topic, log times [ns], CDR payloads)


@dataclass
class RunSummary:
    """What a run produced: simulated seconds, wall seconds, messages per topic."""

    simulated_s: float
    wall_s: float
    messages: dict[str, int]


class ScenarioRunner:
    """Drives a :class:`Plant` through a :class:`Scenario`, feeding every message to ``sink``."""

    def __init__(self, plant: Plant, scenario: Scenario, raw_config: dict | None,
                 settings: StreamSettings = StreamSettings(), monitor: MonitorSettings = MonitorSettings(),
                 t0_ns: int = 0):
        self.plant, self.scenario, self.raw_config = plant, scenario, raw_config
        self.streams = Streams(plant, settings, t0_ns)
        self.monitor = Monitor(plant, monitor, t0_ns)
        self.t0_ns = t0_ns
        self._ramp_start: dict[int, float] = {}

    def topics(self) -> list[tuple[str, str]]:
        """Every (relative topic, type) the run writes."""
        return self.streams.topics() + self.monitor.topics() + COMMAND_TOPICS

    def run(self, sink: Sink, progress: Callable[[float], None] | None = None) -> RunSummary:
        h = self.plant.sim.h
        end = int(round(self.scenario.duration / h))
        pending = [(int(math.ceil(e.at / h - 1e-9)), e) for e in self.scenario.events]
        counts: dict[str, int] = {}
        chunk, start = max(1, int(CHUNK_S / h)), time.perf_counter()
        step = self.plant.sim.state.step
        while step < end:
            while pending and pending[0][0] <= step:
                self._apply(pending.pop(0)[1], sink, counts)
            stop = min(end, step + chunk, pending[0][0] if pending else end)
            pb = self.plant.advance(stop - step)
            for batch in self.streams.batches(pb) + self.monitor.batches(pb):
                self._emit(batch, sink, counts)
            step = stop
            if progress:
                progress(step / end)
        return RunSummary(step * h, time.perf_counter() - start, counts)

    @staticmethod
    def _emit(batch: Batch, sink: Sink, counts: dict[str, int]) -> None:
        sink(batch.topic, batch.stamps_ns.tolist(), batch.payloads)
        counts[batch.topic] = counts.get(batch.topic, 0) + len(batch.payloads)

    def _apply(self, event: Event, sink: Sink, counts: dict[str, int]) -> None:
        sim = self.plant.sim
        stamp = self.t0_ns + int(round(sim.state.step * sim.h * 1e9))
        if event.kind == 'motor':
            self.plant.motor_on = event.value
            topic, msg = 'motor/enable', Bool(data=event.value)
        elif event.kind in ('line_frequency', 'line_frequency_ramp'):
            sim.line_frequency = self._line_value(event)
            topic, msg = 'line/frequency', Float64(data=sim.line_frequency)
        else:
            self.raw_config, comp = apply_changes(self.raw_config, event.value,
                                                  f'{self.scenario.source} line {event.line}')
            self.plant.set_compressor(comp)
            topic, msg = 'scenario/events', String(data=yaml.safe_dump({'set': event.value}, sort_keys=False))
        sink(topic, [stamp], [serialize_message(msg)])
        counts[topic] = counts.get(topic, 0) + 1

    def _line_value(self, event: Event) -> float:
        if event.kind == 'line_frequency':
            return event.value
        ramp, fraction, target = event.value
        start = self._ramp_start.setdefault(ramp, self.plant.sim.line_frequency)
        return start + fraction * (target - start)


def progress_bar(stream=sys.stderr, width: int = 30) -> Callable[[float], None]:
    """A carriage-return progress bar on ``stream`` (stderr), finished with a newline at 100 %."""
    t0 = time.perf_counter()

    def show(fraction: float) -> None:
        filled = int(round(fraction * width))
        elapsed = time.perf_counter() - t0
        stream.write(f'\r[{"#" * filled}{"." * (width - filled)}] {100 * fraction:5.1f} %  {elapsed:6.2f} s')
        if fraction >= 1.0:
            stream.write('\n')
        stream.flush()
    return show
