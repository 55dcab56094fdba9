"""Speed and results of ``compressor-vib optimize`` (``model/optimize/``, ``tools/optimize_*``).

Measures, on the default compressor:

* the cost of one evaluation (single call and per candidate in a batched generation), wall and
  CPU time, and the problem set-up (shaft orbits and loads at 60 and 50 Hz);
* the full default optimisation (the paper's variables: spring lengths and tilts) with 1 and 2
  workers: wall time, evaluations, evaluations/s, and that both give the same design;
* the time-domain check of each optimum (paper scenario, in-process integrator) and, with ROS
  installed, a real ``simulate`` run of the default optimum read back with ``report``;
* variants of the variable set and of the frequency-margin rule, to show what limits the
  reduction.

    PYTHONPATH=. python benchmarks/bench_optimize.py --markdown benchmarks/RESULTS_optimize.md
"""
from __future__ import annotations

import argparse
import dataclasses
import math
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np
import numba
import scipy

from compressor_vib_ros.model import optimize, params
from compressor_vib_ros.tools import optimize_check, optimize_report

VARIANTS = [
    ('paper: length + tilt, no_worse (default)', {}),
    ('+ azimuth', {'variables': ('length', 'tilt', 'azimuth')}),
    ('+ seat position +-10 mm', {'variables': ('length', 'tilt', 'position')}),
    ('+ azimuth + seat position +-10 mm', {'variables': ('length', 'tilt', 'azimuth', 'position')}),
    ('+ seat position +-20 mm', {'variables': ('length', 'tilt', 'position'), 'position_limit': 0.020}),
    ('+ azimuth + seat position +-20 mm', {'variables': ('length', 'tilt', 'azimuth', 'position'),
                                          'position_limit': 0.020}),
    ('one spring part (shared length) + tilts', {'shared': ('length',)}),
    ('paper variables, inherited modes exempt', {'inherited_modes': 'exempt'}),
    ('paper variables, no frequency rule', {'frequency_margin': 0.0}),
    ('paper variables, strict margins', {'inherited_modes': 'strict'}),
    ('length + tilt + grommet rates, strict margins', {'variables': ('length', 'tilt', 'feet'),
                                                       'inherited_modes': 'strict'}),
]


def best_of(fn, repeat: int) -> tuple[float, float]:
    """(best wall, best CPU) seconds of ``fn()`` over ``repeat`` runs."""
    wall = cpu = math.inf
    for _ in range(repeat):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = min(wall, time.perf_counter() - t), min(cpu, time.process_time() - c)
    return wall, cpu


def limits_text(problem, ev) -> str:
    if ev is problem.baseline:
        return 'nothing feasible beats the baseline (returned unchanged)'
    parts = []
    for lim in optimize.active_limits(problem, ev):
        if 'variable' in lim:
            parts.append(f'{lim["variable"]} at bound')
        elif lim['constraint'] == 'frequency_margin':
            parts.append(f'mode {lim["mode"]} ({lim["mode_hz"]:.2f} Hz) vs {lim["order"]}x@{lim["line_hz"]:g}')
        else:
            parts.append(lim['constraint'])
    return '; '.join(dict.fromkeys(parts)) or '-'


def bag_check(comp_path: Path, tmp: Path) -> dict | None:
    """`simulate` (paper scenario) of a compressor file, read back with `report`: 1x housing amplitudes."""
    try:
        from compressor_vib_ros.tools import cli
        from compressor_vib_ros.tools.report import load_run, regions, summarise
    except ImportError:
        return None
    bag = tmp / f'{comp_path.stem}.mcap'
    code = cli.main(['simulate', '--config', str(comp_path), '--scenario', 'paper', '--out', str(bag), '--quiet'])
    if code != 0:
        return None
    run = load_run(bag)
    return summarise(run, regions(run))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--markdown', help='write the results here')
    ap.add_argument('--maxiter', type=int, default=1000, help='generations for the variants (default 1000)')
    args = ap.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    out: list[str] = []

    def say(line: str = '') -> None:
        print(line, flush=True)
        out.append(line)

    comp = params.load_compressor()
    load0 = os.getloadavg()
    optimize.SuspensionProblem(comp, optimize.Settings(orders=1))  # compile / load the numba kernels
    t = time.perf_counter()
    problem = optimize.SuspensionProblem(comp)
    setup = time.perf_counter() - t
    rng = np.random.default_rng(0)
    lo, hi = np.array(problem.bounds).T
    pop = lo + (hi - lo) * rng.random((12 * len(lo), len(lo)))
    single = best_of(lambda: [problem(x) for x in pop[:50]], 5)
    batch = best_of(lambda: problem.scores(pop), 20)
    cpu_name = next((ln.split(':', 1)[1].strip() for ln in open('/proc/cpuinfo') if ln.startswith('model name')),
                    platform.processor())
    say('# Benchmark: `compressor-vib optimize` (suspension geometry, paper section 6)')
    say()
    say(f'`benchmarks/bench_optimize.py`, default `config/compressor.yaml`. Machine: {os.cpu_count()} cores, '
        f'{cpu_name}, Python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, '
        f'numba {numba.__version__}. Load average at start {load0[0]:.1f} (other jobs share these cores: wall '
        f'times are upper bounds, CPU times are given where they differ).')
    say()
    say('## Cost of one evaluation')
    say()
    say('| what | wall | CPU |')
    say('|---|---:|---:|')
    say(f'| problem set-up (shaft orbits + loads at 60 and 50 Hz, baseline) | {setup * 1e3:.0f} ms | |')
    say(f'| one design, single call | {single[0] / 50 * 1e6:.0f} us | {single[1] / 50 * 1e6:.0f} us |')
    say(f'| one design in a batched generation of {len(pop)} | {batch[0] / len(pop) * 1e6:.0f} us | '
        f'{batch[1] / len(pop) * 1e6:.0f} us |')
    say(f'| evaluations/s, one process, batched | {len(pop) / batch[0]:.0f} | {len(pop) / batch[1]:.0f} |')
    say()
    say('An evaluation: springs -> 4x(3x12) gathers and rates (vectorised over springs and designs), three '
        'static fixed-point passes (6x6 solves), 12x12 and 6x6 eigenvalues, and 20 complex 12x12 solves '
        '(10 orders x 2 lines) in one compiled loop without temporaries. DE gets the whole generation at once '
        '(`BatchMap` as `workers`).')
    say()

    say('## Full default optimisation (paper variables, seed 0, popsize 12, maxiter 300, tol 1e-3)')
    say()
    say('| workers | wall [s] | CPU of the main process [s] | evaluations | generations | evaluations/s | '
        'reduction [%] |')
    say('|---:|---:|---:|---:|---:|---:|---:|')
    runs = {}
    for workers in (1, 2):
        c = time.process_time()
        res = optimize.optimize(comp, optimize.Settings(workers=workers), problem)
        runs[workers] = res
        say(f'| {workers} | {res.wall_s:.2f} | {time.process_time() - c:.2f} | {res.nfev} | {res.nit} | '
            f'{res.evaluations_per_s:.0f} | {res.reduction_percent:.2f} |')
    same = np.array_equal(runs[1].optimum.x, runs[2].optimum.x)
    say()
    say(f'Same design with 1 and 2 workers: {same}.')
    say()

    say(f'## Variants (workers 2, seed 0, popsize 12, maxiter {args.maxiter}) and what limits them')
    say()
    say('fd = frequency domain (the objective: mean of the 60 and 50 Hz lines); td = the paper scenario '
        'integrated in the time domain, orders 1..10 fitted over 6-10 s at the 60 Hz line, against the fd '
        'reduction at that line. "Stop peak" = largest housing displacement after the motor stops (not in '
        'the objective).')
    say()
    say('| variant | fd reduction [%] | 60 Hz / 50 Hz [%] | td reduction at 60 Hz [%] (fd) | stop peak '
        'change [%] | static + transient horizontal offset at the springs [mm] (clearance 5) | feasible | '
        'wall [s] | evaluations | active limits at the optimum |')
    say('|---|---:|---:|---:|---:|---:|---|---:|---:|---|')
    td_base = optimize_check.time_domain_check(comp)
    kept = {}
    for label, kw in VARIANTS:
        settings = optimize.Settings(workers=2, maxiter=args.maxiter, **kw)
        res = optimize.optimize(comp, settings)
        ev = res.optimum
        by_line = res.reduction_by_line()
        if res.reduction_percent > 0:
            td_opt = optimize_check.time_domain_check(res.problem.compressor(ev.x))
            td = 100 * (1 - td_opt['steady_rms_m'] / td_base['steady_rms_m'])
            stop = 100 * (td_opt['stop_peak_m'] / td_base['stop_peak_m'] - 1)
            td_text, stop_text = f'{td:.1f} ({by_line[60.0]:.1f})', f'{stop:+.0f}'
            offset = f'{1e3 * (ev.lateral + td_opt["spring_excursion_horizontal_m"]):.2f}'
        else:
            td_text = stop_text = '-'
            offset = f'{1e3 * (ev.lateral + td_base["spring_excursion_horizontal_m"]):.2f}'
        feasible = 'yes' if ev.feasible else 'no: ' + ', '.join(k for k, v in ev.violations.items() if v > 0)
        say(f'| {label} | {res.reduction_percent:.1f} | {by_line[60.0]:.1f} / {by_line[50.0]:.1f} | {td_text} | '
            f'{stop_text} | {offset} | {feasible} | {res.wall_s:.1f} | {res.nfev} | {limits_text(res.problem, ev)} |')
        kept[label] = res
    say()
    say(f'Baseline: static + transient horizontal offset at the springs '
        f'{1e3 * (problem.baseline.lateral + td_base["spring_excursion_horizontal_m"]):.2f} mm; stop peak of the '
        f'housing displacement {1e6 * td_base["stop_peak_m"]:.0f} um.')
    say()
    base_modes = optimize.baseline_band_modes(problem)
    say('Baseline modes inside the 10 % margin: ' + '; '.join(
        f'mode {m["mode"]} {m["mode_hz"]:.2f} Hz, {100 * m["separation"]:.2f} % from {m["order"]}x = '
        f'{m["band_hz"]:.2f} Hz ({m["line_hz"]:g} Hz line)' for m in base_modes) + '.')
    say()

    say('## Default optimum in detail')
    say()
    res = runs[2]
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        opt_path = tmp / 'optimized.yaml'
        optimised = res.problem.compressor(res.optimum.x)
        optimize_report.dump_compressor(optimised, opt_path, 'benchmark')
        res = dataclasses.replace(res, time_domain=optimize_check.verify_time_domain(res, optimised))
        rep = optimize_report.summary(res)
        md = optimize_report.report_markdown(rep)
        say(md.split('\n', 2)[2].rstrip())
        say()
        t = time.perf_counter()
        base_bag = bag_check(params.default_config_path(), tmp)
        opt_bag = bag_check(opt_path, tmp)
        if base_bag and opt_bag:
            say(f'`compressor-vib simulate --scenario paper` of both files, read back with the `report` module '
                f'(1x housing top-centre displacement over its steady window, peak um; {time.perf_counter() - t:.0f} s '
                f'for both runs):')
            say()
            say('| axis | baseline | optimised | change |')
            say('|---|---:|---:|---:|')
            for ax in 'xyz':
                b, o = base_bag['housing_steady_um'][ax], opt_bag['housing_steady_um'][ax]
                say(f'| {ax} | {b:.3f} | {o:.3f} | {100 * (o / b - 1):+.1f} % |')
            nb = math.sqrt(sum(v ** 2 for v in base_bag['housing_steady_um'].values()) / 2)
            no = math.sqrt(sum(v ** 2 for v in opt_bag['housing_steady_um'].values()) / 2)
            say(f'| 1x RMS (3 axes) | {nb:.3f} | {no:.3f} | {100 * (no / nb - 1):+.1f} % |')
            say()
        else:
            say('(ROS not installed: no `simulate` bag run.)')
            say()
    load1 = os.getloadavg()
    say(f'Load average at the end: {load1[0]:.1f}.')
    if args.markdown:
        Path(args.markdown).write_text('\n'.join(out) + '\n', encoding='utf-8')


if __name__ == '__main__':
    main()
