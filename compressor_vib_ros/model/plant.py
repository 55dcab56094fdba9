"""The virtual compressor as one system: integrator plus its accelerometers.

Data flows one way: parameters -> :class:`~.integrator.Simulator` (shaft + structure at the
internal rate) -> :class:`~.sensor.AccelerometerModel` per mounted sensor -> samples at each
sensor's output rate. Sensor sample ``k`` is taken at internal step ``k D`` (D = decimation), so
its stamp is exactly ``t0 + k / output_rate``; the anti-alias filter's group delay
(``AccelerometerModel.group_delay_s``) is part of the sensor, as in a real device.

Used alike by the offline scenario runner, the benchmarks and the ROS node.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .integrator import Block, Simulator, housing_point_rows
from .params import Compressor
from .sensor import AccelerometerModel
from .suspension import Structure, assemble


@dataclass(frozen=True)
class SensorSamples:
    """Samples ``first .. first + len(data) - 1`` of one sensor: specific force (m x 3) [m/s^2]."""

    name: str
    rate: float
    first: int
    data: np.ndarray

    @property
    def times(self) -> np.ndarray:
        """Sample instants relative to t0 [s]: k / rate."""
        return (self.first + np.arange(len(self.data))) / self.rate


@dataclass(frozen=True)
class PlantBlock:
    """One advance: the integrator's block and the sensor samples that fell inside it."""

    block: Block
    sensors: dict[str, SensorSamples]


def sensor_rows(comp: Compressor, structure: Structure) -> tuple[np.ndarray, np.ndarray]:
    """Stacked fast-output rows of all sensors: per sensor 3 acceleration + 3 tilt rows."""
    rows = [housing_point_rows(structure, s.position) for s in comp.sensors]
    if not rows:
        return np.zeros((0, 24)), np.zeros((0, 6))
    return np.vstack([r[0] for r in rows]), np.vstack([r[1] for r in rows])


class Plant:
    """Simulator + accelerometers of one compressor; ``seed`` drives the sensor noise.

    ``emit_initial=False``: sample 0 (the resting state at step 0) is not returned, for a plant
    that continues another one's time line whose last sample has that instant; sample numbers
    still start at 0, so the first returned sample is sample 1.
    """

    def __init__(self, comp: Compressor, seed: int = 0, state_decimation: int | None = None, *,
                 emit_initial: bool = True):
        rate = comp.simulation.internal_rate
        self.sensor_models = {s.name: AccelerometerModel(s, rate, seed + i) for i, s in enumerate(comp.sensors)}
        finest = min((m.decimation for m in self.sensor_models.values()), default=1)
        structure = assemble(comp)
        self.sim = Simulator(comp, fast_outputs=sensor_rows(comp, structure), structure=structure,
                             state_decimation=state_decimation or finest)
        # the resting state at step 0 is sample 0; it goes out with the first advance
        self._initial: dict[str, SensorSamples] | None = self._feed(np.zeros((1, 6 * len(comp.sensors))))
        if not emit_initial:
            self._initial = None

    def _feed(self, fast: np.ndarray) -> dict[str, SensorSamples]:
        out = {}
        for i, (name, model) in enumerate(self.sensor_models.items()):
            first = model.samples_emitted
            data = model.process(fast[:, 6 * i:6 * i + 3], fast[:, 6 * i + 3:6 * i + 6])
            out[name] = SensorSamples(name, model.spec.output_rate, first, data)
        return out

    @property
    def comp(self) -> Compressor:
        return self.sim.comp

    @property
    def time(self) -> float:
        """Simulated time of the current state [s]."""
        return self.sim.time

    def advance(self, n: int) -> PlantBlock:
        """Advance ``n`` internal steps; returns the integrator block and new sensor samples."""
        block = self.sim.step(n)
        samples = self._feed(block.fast)
        if self._initial is not None:
            samples = {k: SensorSamples(k, v.rate, 0, np.vstack([self._initial[k].data, v.data]))
                       for k, v in samples.items()}
            self._initial = None
        return PlantBlock(block, samples)

    def steps_until(self, t: float) -> int:
        """Whole internal steps from now to the last step at or before time ``t`` [s]."""
        return max(0, int(np.floor(t / self.sim.h + 1e-9)) - self.sim.state.step)

    def set_compressor(self, comp: Compressor) -> None:
        """Change parameters mid-run (sensors keep their state; mounts must not change)."""
        if [s.name for s in comp.sensors] != list(self.sensor_models):
            raise ValueError('sensor set cannot change during a run')
        structure = assemble(comp)
        self.sim.set_compressor(comp, structure, sensor_rows(comp, structure))
