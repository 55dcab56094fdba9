"""Benchmark of ``compressor-vib sweep`` (issue 13): cost of a run, throughput, scaling.

Part 1, one process, variants interleaved (one of each per repetition, best of N), the paper
scenario (18 s simulated, features over 6-10 s), each from the compressor mapping to its result:

* model alone: ``apply_changes`` + ``Plant`` + ``ScenarioRunner`` with no sink;
* sweep run without bags: the same plus the window's features (``sweep_run.execute``);
* sweep run with bags: plus the recording (streams, spectra, diagnostics, CDR) and the MCAP
  through ``bag.fast_writer.ChunkWriter``, zstd (as simulate) and lz4;
* the previous path for comparison: the same recording into ``bag.writer.BagWriter`` in this
  process (what ``simulate``'s child process does, on one core).

Part 2, ``run_sweep`` with a local pool of 1 and 2 workers, with and without bags: wall time
including the pool's start, and the steady rate between the first and the last finished run;
runs per minute per core = rate / workers.

    python benchmarks/bench_sweep.py [--repeat 5] [--runs 12] [--out benchmarks/RESULTS_sweep.md]
"""
from __future__ import annotations

import argparse
import dataclasses
import io
import os
import tempfile
import time
from pathlib import Path

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from bench_offline import machine  # noqa: E402

from compressor_vib_ros.bag.writer import BagWriter  # noqa: E402
from compressor_vib_ros.model.plant import Plant  # noqa: E402
from compressor_vib_ros.ros.recording import Recording  # noqa: E402
from compressor_vib_ros.runtime.runner import ScenarioRunner  # noqa: E402
from compressor_vib_ros.runtime.scenario import apply_changes  # noqa: E402
from compressor_vib_ros.runtime.sweep_spec import load_sweep  # noqa: E402
from compressor_vib_ros.tools import sweep  # noqa: E402
from compressor_vib_ros.tools.simulate import absolute, record, topic_specs  # noqa: E402
from compressor_vib_ros.tools.sweep_run import execute  # noqa: E402

SPEC = """\
name: bench
scenario: paper
features_window: [6.0, 10.0]
seeds: {seeds}
grid:
  faults: [[], [{{kind: unbalance, counterweight_error: -0.3}}]]
bags: true
"""


def model_alone(spec, run) -> float:
    t0 = time.perf_counter()
    raw, comp = apply_changes(spec.raw, run.changes, 'bench')
    ScenarioRunner(Plant(comp, seed=run.seed), spec.scenario, raw).run(lambda pb: None)
    return time.perf_counter() - t0


def sweep_run(spec, run, out: Path) -> float:
    t0 = time.perf_counter()
    row = execute(spec, run, str(out))
    assert row['status'] == 'ok', row['error']
    return time.perf_counter() - t0


def bag_writer_run(spec, run, path: Path) -> float:
    t0 = time.perf_counter()
    raw, comp = apply_changes(spec.raw, run.changes, 'bench')
    runner = ScenarioRunner(Plant(comp, seed=run.seed), spec.scenario, raw)
    recording = Recording(runner.plant)
    with BagWriter(path, topic_specs(recording)) as bag:
        record(runner, recording, lambda b: bag.write_many(absolute(b.topic), b.stamps_ns.tolist(), b.payloads))
    return time.perf_counter() - t0


def per_run(spec, tmp: Path, repeat: int) -> dict[str, float]:
    """Best wall time [s] of each variant over ``repeat`` interleaved repetitions."""
    run = spec.runs()[0]
    variants = {'model alone': lambda k: model_alone(spec, run),
                'sweep run, no bags': lambda k: sweep_run(dataclasses.replace(spec, bags=False), run, tmp / f'n{k}'),
                'sweep run, bags (ChunkWriter, zstd)': lambda k: sweep_run(spec, run, tmp / f'z{k}'),
                'sweep run, bags (ChunkWriter, lz4)':
                    lambda k: sweep_run(dataclasses.replace(spec, bag_compression='lz4'), run, tmp / f'l{k}'),
                'previous path: recording into BagWriter, same process':
                    lambda k: bag_writer_run(spec, run, tmp / f'b{k}.mcap')}
    for fn in variants.values():          # warm-up: JIT caches, imports, cached topic resolution
        fn(-1)
    best = {name: float('inf') for name in variants}
    for k in range(repeat):
        for name, fn in variants.items():
            best[name] = min(best[name], fn(k))
    return best


def throughput(spec, tmp: Path, workers: int, bags: bool) -> tuple[float, float, int]:
    """(wall [s] incl. pool start, steady runs per minute, runs) of a local sweep."""
    spec = dataclasses.replace(spec, bags=bags)
    runs = spec.runs()
    out = tmp / f'tp_{workers}_{bags}'
    out.mkdir()
    t0 = time.perf_counter()
    done = [time.perf_counter() for _ in sweep.local_outcomes(spec, runs, out, workers)]
    wall = time.perf_counter() - t0
    rate = 60.0 * (len(done) - 1) / (done[-1] - done[0])
    return wall, rate, len(runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeat', type=int, default=5)
    ap.add_argument('--runs', type=int, default=12, help='runs per throughput measurement (even)')
    ap.add_argument('--out', type=Path)
    args = ap.parse_args()
    load0 = os.getloadavg()[0]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / 'spec.yaml').write_text(SPEC.format(seeds=list(range(1, args.runs // 2 + 1))))
        spec = load_sweep(tmp / 'spec.yaml')
        best = per_run(spec, tmp, args.repeat)
        zstd_mb, lz4_mb = (next((tmp / d / 'bags').glob('*.mcap')).stat().st_size / 1e6 for d in ('z0', 'l0'))
        scaling = {(w, b): throughput(spec, tmp, w, b) for b in (False, True) for w in (1, 2)}
    text = report(best, scaling, zstd_mb, lz4_mb, load0, args)
    print(text)
    if args.out:
        args.out.write_text(text, encoding='utf-8')


def report(best, scaling, zstd_mb, lz4_mb, load0, args) -> str:
    model = best['model alone']
    lines = [f'# Sweep benchmark ({time.strftime("%Y-%m-%d")}, {machine()})', '',
             f'`python benchmarks/bench_sweep.py --repeat {args.repeat} --runs {args.runs}`; 1-minute load average '
             f'{load0:.2f} at start, {os.getloadavg()[0]:.2f} at the end (the machine is shared: compare rows, '
             f'not runs).', '',
             '## One run, one process (paper scenario, 18 s simulated; best of '
             f'{args.repeat}, variants interleaved)', '',
             '| what | wall [ms] | / model alone |', '|---|---|---|']
    lines += [f'| {name} | {t * 1e3:.1f} | {t / model:.2f} |' for name, t in best.items()]
    lines += ['', f'Bag sizes: {zstd_mb:.2f} MB (zstd), {lz4_mb:.2f} MB (lz4).', '',
              f'## Local pool, {args.runs} runs (paper scenario, healthy and unbalance)', '',
              '| bags | workers | wall incl. pool start [s] | steady runs/min | runs/min per core | '
              'speed-up 1 -> 2 |', '|---|---|---|---|---|---|']
    for (w, b), (wall, rate, _) in scaling.items():
        up = f'{rate / scaling[1, b][1]:.2f}' if w == 2 else ''
        lines.append(f'| {"yes" if b else "no"} | {w} | {wall:.2f} | {rate:.0f} | {rate / w:.0f} | {up} |')
    return '\n'.join(lines) + '\n'


if __name__ == '__main__':
    main()
