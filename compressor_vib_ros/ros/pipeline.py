"""The node's plant with its message builders, as the pacer's :class:`~..runtime.pacer.Pipeline`.

One advance gives the plant block's messages (:class:`~.streams.Streams`, the monitor's spectrum
and diagnostics); a snapshot holds everything that evolves (plant: simulator, sensors, circuit,
protector; monitor: period samples, deadlines, spectrum samples), so that the pacer can
recompute from an earlier step after a command (the streams themselves keep no state).
"""

from __future__ import annotations

import math
from typing import Callable

from ..model.plant import Plant
from ..runtime.monitoring import Monitor
from ..runtime.release import Batch
from ..runtime.timebase import stamp_ns
from .diagnostics import DiagnosticsStreams
from .streams import Streams


class ModelPipeline:
    """Plant -> streams and diagnostics batches; stamps ``t0_ns + step / rate`` [ns]."""

    def __init__(
        self,
        plant: Plant,
        streams: Streams,
        monitor: Monitor,
        diagnostics: DiagnosticsStreams,
        t0_ns: int,
        status: Callable[[], tuple[dict[str, str], str]],
    ):
        self.plant, self.streams, self.monitor, self.diagnostics = (
            plant,
            streams,
            monitor,
            diagnostics,
        )
        self.t0_ns, self.status = t0_ns, status

    @property
    def step(self) -> int:
        """Integrator steps computed."""
        return self.plant.step

    def stamp_ns(self, step: int) -> int:
        """The stamp [ns] of ``step``."""
        return stamp_ns(self.t0_ns, step, self.plant.rate)

    def step_at(self, stamp: int) -> int:
        """The first step stamped at or after ``stamp`` [ns] (0 for a stamp before t0)."""
        step = max(0, math.ceil((stamp - self.t0_ns) * 1e-9 * self.plant.rate))
        while step > 0 and self.stamp_ns(step - 1) >= stamp:
            step -= 1
        while self.stamp_ns(step) < stamp:
            step += 1
        return step

    def advance(self, n: int) -> list[Batch]:
        """``n`` more steps; every message they make."""
        pb = self.plant.advance(n)
        return self.streams.batches(pb) + self.diagnostics.batches(pb, self.status)

    def snapshot(self) -> tuple[dict, dict]:
        """Plant and monitor state now."""
        return self.plant.snapshot(), self.monitor.snapshot()

    def restore(self, saved: tuple[dict, dict]) -> None:
        """Back to a :meth:`snapshot`."""
        self.plant.restore(saved[0])
        self.monitor.restore(saved[1])
