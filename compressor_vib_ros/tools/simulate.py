"""``compressor-vib simulate``: a scenario, faster than real time, into a rosbag2-compatible MCAP."""
from __future__ import annotations

import argparse
import dataclasses
import sys
import tempfile
import time
from pathlib import Path
from typing import Callable

from ..bag.process import BagResult, BagWriterProcess
from ..bag.writer import TopicSpec
from ..model import params
from ..model.plant import Plant
from ..ros.interfaces import qos_name
from ..ros.recording import Recording
from ..runtime.release import Batch
from ..runtime.runner import RunSummary, ScenarioRunner
from ..runtime.scenario import load_scenario

SCENARIO_DIR = params.default_config_path().parent / 'scenarios'


def scenario_path(name: str) -> Path:
    """A scenario file: a path, or the name of one shipped in ``config/scenarios``."""
    path = Path(name)
    return path if path.suffix in ('.yaml', '.yml') or path.exists() else SCENARIO_DIR / f'{name}.yaml'


def absolute(topic: str, namespace: str = '') -> str:
    """Relative topic -> absolute name, as the node in ``namespace`` would resolve it."""
    return topic if topic.startswith('/') else f'{namespace.rstrip("/")}/{topic}'


def topic_specs(recording: Recording) -> list[TopicSpec]:
    """Bag topics with the QoS the live node offers (sensor data best effort, commands reliable)."""
    return [TopicSpec(absolute(t), ty, qos_name(t)) for t, ty in recording.topics()]


def record(runner: ScenarioRunner, recording: Recording, write: Callable[[Batch], None],
           progress=None) -> tuple[RunSummary, dict[str, int]]:
    """Run a scenario, handing every recorded batch to ``write``; the summary and the messages
    per topic."""
    counts: dict[str, int] = {}

    def emit(batches: list[Batch]) -> None:
        for b in batches:
            write(b)
            counts[b.topic] = counts.get(b.topic, 0) + len(b.payloads)
    summary = runner.run(lambda pb: emit(recording.block(pb)), lambda c: emit([recording.command(c)]), progress)
    return summary, counts


def run_to_bag(runner: ScenarioRunner, out, progress=None) -> tuple[RunSummary, dict[str, int], BagResult]:
    """Run a scenario into the bag ``out`` (a ``.mcap`` file or a bag directory), simulating in
    this process while a child process writes the MCAP (:mod:`..bag.process`): the run's
    summary, messages per topic and what the writer wrote."""
    recording = Recording(runner.plant)
    with BagWriterProcess(out, topic_specs(recording)) as bag:
        summary, counts = record(runner, recording,
                                 lambda b: bag.write_many(absolute(b.topic), b.stamps_ns.tolist(), b.payloads),
                                 progress)
    return summary, counts, bag.result


def simulate_command(args: argparse.Namespace) -> dict:
    """Run ``args.scenario`` with ``args.config`` into ``args.out``; returns a JSON-ready summary."""
    raw, source, _ = params.load_raw(args.config)
    comp = params.load_compressor(args.config)
    scenario = load_scenario(scenario_path(args.scenario), raw)
    if args.duration is not None:
        scenario = dataclasses.replace(scenario, duration=float(args.duration))
    runner = ScenarioRunner(Plant(comp, seed=args.seed), scenario, raw)
    start = time.perf_counter()
    summary, counts, bag = run_to_bag(runner, args.out, None if args.quiet else progress_bar())
    wall = time.perf_counter() - start   # until the bag is finished
    return {'out': str(args.out), 'scenario': scenario.name, 'simulated_s': summary.simulated_s,
            'wall_s': wall, 'real_time_factor': summary.simulated_s / max(wall, 1e-9),
            'messages': counts, 'bytes': bag.bytes_written, 'files': [str(f) for f in bag.files]}


def faults_report(args: argparse.Namespace) -> Path:
    """Simulate every shipped ``fault_*.yaml`` and write the healthy-vs-faulty page; its path."""
    from .report import fault_page
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    bags = {}
    with tempfile.TemporaryDirectory() as tmp:
        for path in sorted(SCENARIO_DIR.glob('fault_*.yaml')):
            name = path.stem.removeprefix('fault_')
            run_args = argparse.Namespace(config=args.config, scenario=str(path), out=str(Path(tmp) / f'{name}.mcap'),
                                          duration=None, seed=0, quiet=True)
            simulate_command(run_args)
            bags[name] = Path(run_args.out)
        (out / 'faults.md').write_text(fault_page(bags, out), encoding='utf-8')
    return out / 'faults.md'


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
