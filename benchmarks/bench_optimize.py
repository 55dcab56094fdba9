"""Speed and results of ``compressor-vib optimize`` (``model/optimize/``, ``tools/optimize_*``).

Measures, on the default compressor (``config/compressor.yaml``):

* the cost of one evaluation (single call and per candidate in a batched generation, with and
  without the transient model), wall and CPU time, and the problem set-up;
* the full default search (the paper's variables: spring lengths and tilts) with 1 and 2
  workers: wall time, evaluations, evaluations/s, and that both give the same design;
* what ``compressor-vib optimize`` reports: the search confirmed in the time domain (the paper
  scenario through the runtime's scenario runner), round by round;
* variants of the variable set and of the rules, each optimum checked in the time domain;
* with ROS installed, a real ``simulate`` run of baseline and optimum read back with ``report``.

    PYTHONPATH=. python benchmarks/bench_optimize.py --markdown benchmarks/RESULTS_optimize.md
"""

from __future__ import annotations

import argparse
import math
import os
import platform
import tempfile
import time
from pathlib import Path

import numba
import numpy as np
import scipy

from compressor_vib_ros.model import optimize, params
from compressor_vib_ros.tools import optimize_check, optimize_report

VARIANTS = [
    ('paper: length + tilt, every constraint (default)', {}),
    ('+ azimuth', {'variables': ('length', 'tilt', 'azimuth')}),
    ('+ seat position +-10 mm', {'variables': ('length', 'tilt', 'position')}),
    ('one spring part (shared length) + tilts', {'shared': ('length',)}),
    (
        'paper variables, no transient constraints',
        {'transient_limit': math.inf, 'transient_clearance': False},
    ),
    ('paper variables, inherited limits strict', {'inherited_limits': 'strict'}),
    ('paper variables, no frequency rule', {'frequency_margin': 0.0}),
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
            parts.append(
                f'mode {lim["mode"]} ({lim["mode_hz"]:.2f} Hz) vs '
                f'{lim["order"]}x@{lim["line_hz"]:g}'
            )
        else:
            parts.append(lim['constraint'])
    return '; '.join(dict.fromkeys(parts)) or '-'


def bag_check(comp_path: Path, tmp: Path) -> dict | None:
    """`simulate` (paper scenario) of a compressor file, read back with `report`: 1x
    housing amplitudes.
    """
    try:
        from compressor_vib_ros.tools import cli
        from compressor_vib_ros.tools.report import load_run, regions, summarise
    except ImportError:
        return None
    bag = tmp / f'{comp_path.stem}.mcap'
    code = cli.main(
        [
            'simulate',
            '--config',
            str(comp_path),
            '--scenario',
            'paper',
            '--out',
            str(bag),
            '--quiet',
        ]
    )
    if code != 0:
        return None
    run = load_run(bag)
    return summarise(run, regions(run))


def cost_section(say, comp) -> optimize.SuspensionProblem:
    """Set-up and per-evaluation cost, with and without the transient model."""
    optimize.SuspensionProblem(
        comp, optimize.Settings(orders=1)
    )  # compile / load the numba kernels
    t = time.perf_counter()
    problem = optimize.SuspensionProblem(comp)
    setup = time.perf_counter() - t
    plain = optimize.SuspensionProblem(
        comp, optimize.Settings(transient_limit=math.inf, transient_clearance=False)
    )
    rng = np.random.default_rng(0)
    lo, hi = np.array(problem.bounds).T
    pop = lo + (hi - lo) * rng.random((12 * len(lo), len(lo)))
    core = problem.core(pop)
    feasible = int((problem.scores(pop) < optimize.PENALTY).sum())
    say('## Cost of one evaluation')
    say()
    say('| what | wall | CPU |')
    say('|---|---:|---:|')
    say(
        f'| problem set-up (shaft orbits + loads at 60 and 50 Hz, start-stop load history, '
        f'baseline) | {setup * 1e3:.0f} ms | |'
    )
    for label, p in (('without transients', plain), ('with the transient constraints', problem)):
        single = best_of(lambda: [p(x) for x in pop[:30]], 3)
        batch = best_of(lambda: p.scores(pop), 5)
        say(
            f'| one design, single call, {label} | {single[0] / 30 * 1e6:.0f} us | '
            f'{single[1] / 30 * 1e6:.0f} us |'
        )
        say(
            f'| one design in a batched generation of {len(pop)} ({feasible} reach the transient '
            f'model), {label} | {batch[0] / len(pop) * 1e6:.0f} us | '
            f'{batch[1] / len(pop) * 1e6:.0f} us |'
        )
    tr = best_of(lambda: problem._transient(core, np.arange(len(pop))), 3)
    say(
        f'| transient model alone, per design (3600 steps of 12 modes, 200 Hz) | '
        f'{tr[0] / len(pop) * 1e6:.0f} us | {tr[1] / len(pop) * 1e6:.0f} us |'
    )
    say()
    return problem


def workers_section(say, comp, problem) -> None:
    say(
        '## Full default search (paper variables, every constraint, seed 0, popsize 12, maxiter '
        '300, tol 1e-3)'
    )
    say()
    say(
        '| workers | wall [s] | CPU of the main process [s] | evaluations | generations | '
        'evaluations/s | reduction [%] |'
    )
    say('|---:|---:|---:|---:|---:|---:|---:|')
    runs = {}
    for workers in (1, 2):
        c = time.process_time()
        res = optimize.optimize(comp, optimize.Settings(workers=workers), problem)
        runs[workers] = res
        say(
            f'| {workers} | {res.wall_s:.2f} | {time.process_time() - c:.2f} | {res.nfev} | '
            f'{res.nit} | {res.evaluations_per_s:.0f} | {res.reduction_percent:.2f} |'
        )
    say()
    say(
        f'Same design with 1 and 2 workers: '
        f'{np.array_equal(runs[1].optimum.x, runs[2].optimum.x)}.'
    )
    say()


def td_figures(res, td_base: dict) -> tuple[str, str, str, str]:
    """(td reduction at 60 Hz (fd), start and stop peak change, static + transient
    offset) of a result.
    """
    if res.optimum is res.baseline:
        return '-', '-', '-', '-'
    ev = res.optimum
    td = optimize_check.time_domain_check(res.problem.compressor(ev.x), seats=ev.kit_seats)
    red = 100 * (1 - td['steady_rms_m'] / td_base['steady_rms_m'])
    offset = float((ev.seat_lateral + td['seat_excursion_m']).max())
    return (
        f'{red:.1f} ({res.reduction_by_line()[60.0]:.1f})',
        f'{100 * (td["start_peak_m"] / td_base["start_peak_m"] - 1):+.1f}',
        f'{100 * (td["stop_peak_m"] / td_base["stop_peak_m"] - 1):+.1f}',
        f'{1e3 * offset:.2f}',
    )


def variants_section(say, comp, maxiter: int) -> None:
    say(
        f'## Variants (workers 1, seed 0, popsize 12, maxiter {maxiter}), each optimum in the '
        f'time domain'
    )
    say()
    say(
        'fd = frequency domain (the objective: mean of the 60 and 50 Hz lines); td = the paper '
        'scenario in the time domain, orders 1..10 fitted over 6-10 s at the 60 Hz line, against '
        'the fd reduction at that line; peaks and the offset at the kit seats (static + largest '
        'transient excursion) from the same run. These are single searches, not confirmed: a td '
        'peak above 0 shows where the modal transient model was optimistic (the command line then '
        'searches again, see above).'
    )
    say()
    say(
        '| variant | fd reduction [%] | 60 Hz / 50 Hz [%] | td reduction at 60 Hz [%] (fd) | '
        'td start peak change [%] | td stop peak change [%] | static + transient offset at the '
        'kit seats [mm] | feasible | wall [s] | evaluations | active limits at the optimum |'
    )
    say('|---|---:|---:|---:|---:|---:|---:|---|---:|---:|---|')
    base = optimize.SuspensionProblem(comp).baseline
    td_base = optimize_check.time_domain_check(comp, seats=base.kit_seats)
    for label, kw in VARIANTS:
        res = optimize.optimize(comp, optimize.Settings(workers=1, maxiter=maxiter, **kw))
        by_line = res.reduction_by_line()
        red, start, stop, offset = td_figures(res, td_base)
        ev = res.optimum
        feasible = (
            'yes'
            if ev.feasible
            else 'no: ' + ', '.join(k for k, v in ev.violations.items() if v > 0)
        )
        say(
            f'| {label} | {res.reduction_percent:.1f} | {by_line[60.0]:.1f} / {by_line[50.0]:.1f} '
            f'| {red} | {start} | {stop} | {offset} | {feasible} | {res.wall_s:.1f} | {res.nfev} '
            f'| {limits_text(res.problem, ev)} |'
        )
    say()
    say(
        f'Baseline in the time domain: start peak {1e6 * td_base["start_peak_m"]:.0f} um, stop '
        f'peak {1e6 * td_base["stop_peak_m"]:.0f} um, static + transient offset at the kit seats '
        f'{1e3 * float((base.seat_lateral + td_base["seat_excursion_m"]).max()):.2f} mm; static '
        f'tilt {math.degrees(base.static_tilt):.2f} deg.'
    )
    say()


def confirmed_section(say, comp, tmp: Path):
    """`compressor-vib optimize` as the command line runs it: search, time-domain
    confirmation, rounds.
    """
    say('## `compressor-vib optimize` (default settings): search confirmed in the time domain')
    say()
    t = time.perf_counter()
    res, rounds = optimize_check.optimize_confirmed(comp, optimize.Settings())
    wall = time.perf_counter() - t
    say(
        '| round | transient tightening | fd reduction [%] | start peak td / limit [um] | '
        'stop peak td / limit [um] | offset at the kit seats td / limit [mm] | all hold in td |'
    )
    say('|---:|---:|---:|---:|---:|---:|---|')
    for i, r in enumerate(rounds):
        m = r['time_domain']
        say(
            f'| {i + 1} | {r["transient_tightening"]:.4f} | {r["rms_reduction_percent"]:.2f} | '
            f'{1e6 * m["start_peak"]["value_m"]:.1f} / {1e6 * m["start_peak"]["limit_m"]:.1f} | '
            f'{1e6 * m["stop_peak"]["value_m"]:.1f} / {1e6 * m["stop_peak"]["limit_m"]:.1f} | '
            f'{1e3 * m["clearance"]["value_m"]:.3f} / {1e3 * m["clearance"]["limit_m"]:.3f} | '
            f'{"yes" if all(v["ok"] for v in m.values()) else "no"} |'
        )
    say()
    say(f'Wall time of the whole command (searches, time-domain checks): {wall:.1f} s.')
    say()
    opt_path = tmp / 'optimized.yaml'
    optimize_report.dump_compressor(res.problem.compressor(res.optimum.x), opt_path, 'benchmark')
    rep = optimize_report.summary(res) | {'confirmation': rounds}
    say('### The confirmed optimum in detail')
    say()
    say(optimize_report.report_markdown(rep).split('\n', 2)[2].rstrip())
    say()
    return opt_path


def bag_section(say, opt_path: Path, tmp: Path) -> None:
    t = time.perf_counter()
    base_bag = bag_check(params.default_config_path(), tmp)
    opt_bag = bag_check(opt_path, tmp)
    if not (base_bag and opt_bag):
        say('(ROS not installed: no `simulate` bag run.)')
        say()
        return
    say(
        f'`compressor-vib simulate --scenario paper` of both files, read back with the `report` '
        f'module (1x housing top-centre displacement over its steady window, peak um; '
        f'{time.perf_counter() - t:.0f} s for both runs):'
    )
    say()
    say('| axis | baseline | optimised | change |')
    say('|---|---:|---:|---:|')
    for ax in 'xyz':
        b, o = base_bag['housing_steady_um'][ax], opt_bag['housing_steady_um'][ax]
        say(f'| {ax} | {b:.3f} | {o:.3f} | {100 * (o / b - 1):+.1f} % |')
    nb = math.sqrt(sum(v**2 for v in base_bag['housing_steady_um'].values()) / 2)
    no = math.sqrt(sum(v**2 for v in opt_bag['housing_steady_um'].values()) / 2)
    say(f'| 1x RMS (3 axes) | {nb:.3f} | {no:.3f} | {100 * (no / nb - 1):+.1f} % |')
    say()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--markdown', help='write the results here')
    ap.add_argument(
        '--maxiter', type=int, default=300, help='generations for the variants (default 300)'
    )
    args = ap.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    out: list[str] = []

    def say(line: str = '') -> None:
        print(line, flush=True)
        out.append(line)

    comp = params.load_compressor()
    load0 = os.getloadavg()
    cpu_name = next(
        (
            ln.split(':', 1)[1].strip()
            for ln in open('/proc/cpuinfo')
            if ln.startswith('model name')
        ),
        platform.processor(),
    )
    say('# Benchmark: `compressor-vib optimize` (suspension geometry, paper section 6)')
    say()
    say(
        f'`benchmarks/bench_optimize.py`, default `config/compressor.yaml`. Machine: '
        f'{os.cpu_count()} cores, {cpu_name}, Python {platform.python_version()}, numpy '
        f'{np.__version__}, scipy {scipy.__version__}, numba {numba.__version__}. Load average at '
        f'start {load0[0]:.1f} (other jobs share these cores: wall times are upper bounds, CPU '
        f'times are given where they differ).'
    )
    say()
    problem = cost_section(say, comp)
    workers_section(say, comp, problem)
    with tempfile.TemporaryDirectory() as tmp:
        opt_path = confirmed_section(say, comp, Path(tmp))
        variants_section(say, comp, args.maxiter)
        bag_section(say, opt_path, Path(tmp))
    say(f'Load average at the end: {os.getloadavg()[0]:.1f}.')
    if args.markdown:
        Path(args.markdown).write_text('\n'.join(out) + '\n', encoding='utf-8')


if __name__ == '__main__':
    main()
