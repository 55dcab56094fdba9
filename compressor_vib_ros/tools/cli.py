"""``compressor-vib``: the model from the command line (no ROS needed).

Subcommands: ``modes``, ``harmonics``, ``paper`` (model vs the paper's Tables 1 and 2),
``simulate``, ``report``, ``export`` (tables for pandas, MATLAB, Excel), ``repair`` (finish a
killed bag), ``replay`` (a live bag's run again from its commands and seed), ``faults-report``,
``optimize`` (suspension geometry, paper section 6), ``sweep`` (labelled fault datasets,
:mod:`.sweep`) and ``describe`` (the parameter tables; ``describe --write docs/parameters.md``
the whole page).
Each takes ``--config FILE`` and ``--json``. A bad configuration exits with code 2 and the list
of problems on stderr.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys

import numpy as np

from ..model import faults, harmonic, modal, params, suspension
from ..model.line import LINE_RANGE
from ..model.schema import ConfigError, describe

AXES = ('x', 'y', 'z')
# Paper Table 1 (Hz) and Table 2 (um at 58.5 Hz), in our axes (GUIDE.md section 1).
TABLE1 = (
    ('x', 'longitudinal translation', 5.1, 4.6),
    ('y', 'transverse translation', 5.7, 4.9),
    ('z', 'superior translation', 8.2, 8.5),
    ('rx', 'longitudinal rotation', 13.2, 13.4),
    ('ry', 'transverse rotation', 14.0, 16.6),
    ('rz', 'top rotation', 14.4, 17.3),
)
TABLE2 = (('x', 'x', 3.8, 4.2), ('y', 'z', 2.4, 3.0), ('z', 'y', 2.7, 3.4))


def _table(rows: list[list], header: list[str]) -> str:
    """Aligned plain-text table."""
    cells = [header] + [[str(c) for c in r] for r in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ['  '.join(c.rjust(w) for c, w in zip(r, widths)) for r in cells]
    lines.insert(1, '  '.join('-' * w for w in widths))
    return '\n'.join(lines)


def modes_report(comp: params.Compressor) -> dict:
    """Rigid-base and coupled natural modes as a JSON-ready dict."""
    st = suspension.assemble(comp)

    def rows(modes):
        return [
            {
                'frequency_hz': m.frequency_hz,
                'dominant_dof': m.dof,
                'body': m.body,
                'damping_ratio': m.damping_ratio,
                'energy_share': m.energy_share,
            }
            for m in modes
        ]

    return {
        'rigid_base': rows(modal.natural_modes(suspension.rigid_base(st))),
        'coupled': rows(modal.natural_modes(st)),
    }


def harmonics_report(
    comp: params.Compressor,
    orders: int,
    line_hz: float | None,
    constant_speed: bool,
    speed_hz: float | None,
    point,
) -> dict:
    """Steady-state amplitudes per order as a JSON-ready dict (peak amplitudes)."""
    st = suspension.assemble(comp)
    resp = harmonic.harmonic_response(comp, orders, line_hz, constant_speed, speed_hz, st)
    house = np.abs(resp.point(st.housing_point(point)))
    kit = np.abs(resp.q[:, :3])
    out = []
    for i, k in enumerate(resp.orders):
        w = 2 * math.pi * resp.frequency_hz[i]
        out.append(
            {
                'order': int(k),
                'frequency_hz': float(resp.frequency_hz[i]),
                'housing_point_displacement_um': dict(zip(AXES, (house[i] * 1e6).tolist())),
                'housing_point_acceleration_ms2': dict(zip(AXES, (house[i] * w * w).tolist())),
                'kit_cm_displacement_um': dict(zip(AXES, (kit[i] * 1e6).tolist())),
            }
        )
    return {
        'speed_hz': resp.speed_hz,
        'line_frequency_hz': line_hz or comp.simulation.line_frequency,
        'assumption': 'constant_speed' if constant_speed else 'full_model',
        'housing_point_m': list(point),
        'harmonics': out,
    }


def paper_report(comp: params.Compressor) -> dict:
    """Model vs the paper's Table 1 (rigid-base modes) and Table 2 (housing, order 1)."""
    rigid = {m['dominant_dof']: m['frequency_hz'] for m in modes_report(comp)['rigid_base']}
    h = harmonics_report(comp, 1, None, False, None, _default_point(comp, None))
    amp = h['harmonics'][0]['housing_point_displacement_um']
    t1 = [
        {
            'dof': d,
            'mode': name,
            'model_hz': rigid[d],
            'paper_analytic_hz': a,
            'paper_experimental_hz': e,
        }
        for d, name, a, e in TABLE1
    ]
    t2 = [
        {
            'axis': ax,
            'paper_axis': pax,
            'model_um': amp[ax],
            'paper_analytic_um': a,
            'paper_experimental_um': e,
        }
        for ax, pax, a, e in TABLE2
    ]
    return {'speed_hz': h['speed_hz'], 'table1': t1, 'table2': t2}


def _print_modes(rep: dict) -> None:
    for key, title in (
        ('rigid_base', 'Kit on a rigid base'),
        ('coupled', 'Coupled kit + housing'),
    ):
        rows = [
            [
                f'{m["frequency_hz"]:.2f}',
                f'{m["damping_ratio"]:.4f}',
                f'{m["body"]}.{m["dominant_dof"]}',
                f'{m["energy_share"]:.2f}',
            ]
            for m in rep[key]
        ]
        print(
            f'{title}\n'
            + _table(rows, ['f [Hz]', 'zeta [1]', 'dominant DOF', 'energy share'])
            + '\n'
        )


def _print_harmonics(rep: dict) -> None:
    print(
        f'{rep["assumption"]}: shaft speed {rep["speed_hz"]:.3f} Hz at '
        f'{rep["line_frequency_hz"]:g} Hz line, '
        f'housing point {rep["housing_point_m"]} m (peak amplitudes)'
    )
    rows = []
    for h in rep['harmonics']:
        d, a, k = (
            h[key]
            for key in (
                'housing_point_displacement_um',
                'housing_point_acceleration_ms2',
                'kit_cm_displacement_um',
            )
        )
        rows.append(
            [h['order'], f'{h["frequency_hz"]:.2f}']
            + [f'{d[x]:.4f}' for x in AXES]
            + [f'{a[x]:.4f}' for x in AXES]
            + [f'{k[x]:.3f}' for x in AXES]
        )
    print(
        _table(
            rows,
            [
                'order',
                'f [Hz]',
                'hx [um]',
                'hy [um]',
                'hz [um]',
                'ax [m/s2]',
                'ay [m/s2]',
                'az [m/s2]',
                'kit x [um]',
                'kit y [um]',
                'kit z [um]',
            ],
        )
    )


def paper_markdown(rep: dict) -> str:
    """The model-vs-paper tables of docs/model.md (Markdown)."""
    lines = [
        '| mode (our DOF) | model [Hz] | paper analytic [Hz] | paper experimental [Hz] |',
        '|---|---|---|---|',
    ]
    lines += [
        f'| {r["mode"]} ({r["dof"]}) | {r["model_hz"]:.2f} | {r["paper_analytic_hz"]} | '
        f'{r["paper_experimental_hz"]} |'
        for r in rep['table1']
    ]
    lines += [
        '',
        f'Housing top centre, order 1 at {rep["speed_hz"]:.2f} Hz (full model):',
        '',
        '| our axis (paper axis) | model [um] | paper analytic [um] | paper experimental [um] |',
        '|---|---|---|---|',
    ]
    lines += [
        f'| {r["axis"]} ({r["paper_axis"]}) | {r["model_um"]:.2f} | {r["paper_analytic_um"]} | '
        f'{r["paper_experimental_um"]} |'
        for r in rep['table2']
    ]
    return '\n'.join(lines)


def _bound(value: float, kind: str) -> str:
    """A range bound as written in the tables: integers in full (2147483647, not 2.14748e+09)."""
    if kind == 'int' and math.isfinite(value):
        return str(int(value))
    return f'{value:g}'


def _yaml_value(value) -> str:
    """A default as it is written in a params file: true/false, '' quoted text, 0.002."""
    if isinstance(value, bool):
        return 'true' if value else 'false'
    return repr(value)


def describe_markdown(what: str) -> str:
    """Markdown table of every parameter: name, unit, range or choices, description.

    The node's table also gives each parameter's ROS type, default and whether it may change
    while the node runs, all taken from the declarations the node itself is built from.
    """
    if what == 'node':
        from ..ros.parameters import declarations

        ros = {
            name: (ros_type, default, runtime)
            for name, _, ros_type, default, runtime in declarations()
        }
        rows = [(name, spec) for name, spec, *_ in declarations()]
        lines = [
            '| parameter | type | default | unit | range | runtime | description |',
            '|---|---|---|---|---|---|---|',
        ]
    else:
        rows = describe(params.Compressor)
        lines = ['| parameter | unit | range | description |', '|---|---|---|---|']
    for key, spec in rows:
        if spec.choices:
            rng = ', '.join(spec.choices)
        elif spec.kind in ('scalar', 'int', 'vector3', 'matrix3'):
            rng = f'[{_bound(spec.lo, spec.kind)}, {_bound(spec.hi, spec.kind)}]'
        else:
            rng = spec.expected()
        if what == 'node':
            ros_type, value, runtime = ros[key]
            lines.append(
                f'| `{key}` | {ros_type} | `{_yaml_value(value)}` | '
                f'{spec.unit or "-"} | {rng} | {"yes" if runtime else ""} | '
                f'{spec.description} |'
            )
        else:
            lines.append(f'| `{key}` | {spec.unit or "-"} | {rng} | {spec.description} |')
    return '\n'.join(lines)


def _flat(mapping: dict, prefix: str = '') -> dict:
    out = {}
    for key, value in mapping.items():
        if isinstance(value, dict):
            out.update(_flat(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


def parameters_page() -> str:
    """The whole of ``docs/parameters.md``: ``compressor-vib describe --write docs/parameters.md``.

    Both tables of ``describe``, and the values in which ``config/node.yaml`` (what
    ``./dev.sh run`` starts the node with) differs from the node's defaults.
    """
    import inspect
    from pathlib import Path

    import yaml

    from ..ros import parameters as node_parameters

    node_yaml = params.default_config_path().parent / 'node.yaml'
    root = node_yaml.parent.parent

    def link(module) -> str:
        path = Path(inspect.getsourcefile(module)).resolve()
        try:
            rel = path.relative_to(root.resolve()).as_posix()
        except ValueError:  # an installed package: no source tree to link into
            return f'`{module.__name__}`'
        return f'[`{rel}`](../{rel})'

    lines = [
        '# Parameters',
        '',
        'Generated by `compressor-vib describe --write docs/parameters.md` from the '
        f'declarations in {link(node_parameters)} and {link(params)}; do not edit it by hand '
        '(`test/tools/test_docs.py` fails when it is stale). The tables alone: '
        '`compressor-vib describe node`, `compressor-vib describe compressor`.',
        '',
        '## Node (`--ros-args --params-file config/node.yaml`)',
        '',
        '*runtime*: may change while the node runs (`set_parameters`); every other parameter '
        'is read-only (restart the node).',
        '',
        describe_markdown('node'),
        '',
    ]
    if node_yaml.exists():
        given = _flat(yaml.safe_load(node_yaml.read_text())['/**']['ros__parameters'])
        defaults = node_parameters.default_values()
        changed = [
            f'`{key}: {_yaml_value(value)}`'
            for key, value in given.items()
            if value != defaults[key]
        ]
        lines += [
            '[`config/node.yaml`](../config/node.yaml), which `./dev.sh run` starts the '
            'node with, differs from these defaults in: ' + ', '.join(changed) + '.',
            '',
        ]
    lines += ['## Compressor (`config/compressor.yaml`)', '', describe_markdown('compressor'), '']
    return '\n'.join(lines)


def _point(text: str) -> tuple[float, float, float]:
    try:
        vals = tuple(float(v) for v in text.split(','))
    except ValueError:
        vals = ()
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f'expected x,y,z in metres, got {text!r}')
    return vals


def _default_point(comp: params.Compressor, point):
    """The housing point: ``--point`` or the first sensor's mount (the paper's top centre)."""
    if point is not None:
        return point
    if not comp.sensors:
        raise ConfigError(
            ['--point: the configuration has no sensors, give the housing point x,y,z'],
            'command line',
        )
    return comp.sensors[0].position


def _check_harmonics_args(args: argparse.Namespace) -> None:
    """Command-line values outside the model's ranges: one ConfigError listing them all."""
    problems = []
    if not 1 <= args.orders <= 200:
        problems.append(f'--orders: got {args.orders}, expected 1..200')
    lo, hi = LINE_RANGE
    if args.line_frequency is not None and not lo <= args.line_frequency <= hi:
        problems.append(
            f'--line-frequency: got {args.line_frequency:g}, expected {lo:g}..{hi:g} Hz'
        )
    if args.speed is not None:
        if not args.constant_speed:
            problems.append('--speed: only used with --constant-speed')
        if not 0.1 <= args.speed <= 400.0:
            problems.append(f'--speed: got {args.speed:g}, expected 0.1..400 Hz')
    if problems:
        raise ConfigError(problems, 'command line')


def _positive(text: str) -> int:
    value = int(text)
    if value < 1:
        raise argparse.ArgumentTypeError(f'expected a positive integer, got {text}')
    return value


def _names(text: str) -> tuple[str, ...]:
    return tuple(v.strip() for v in text.split(',') if v.strip())


def optimize_settings(args: argparse.Namespace):
    """Optimiser settings from the command line; ConfigError listing every bad value."""
    from ..model import optimize

    problems = []
    try:
        lines = tuple(float(v) for v in _names(args.line_frequencies))
    except ValueError:
        lines = ()
        problems.append(
            f'--line-frequencies: cannot read {args.line_frequencies!r} (expected e.g. 60,50)'
        )
    settings = optimize.Settings(
        variables=_names(args.variables),
        shared=_names(args.shared),
        orders=args.orders,
        line_frequencies=lines,
        combine=args.combine,
        quantity=args.quantity,
        sag_limit=args.sag_limit_mm * 1e-3,
        lateral_clearance=args.lateral_clearance_mm * 1e-3,
        static_tilt_limit_deg=args.static_tilt_limit_deg,
        frequency_margin=args.frequency_margin,
        inherited_modes=args.inherited_modes,
        seed=args.seed,
        workers=args.workers,
        maxiter=args.maxiter,
        popsize=args.popsize,
        transient_limit=float('inf') if args.no_transients else args.transient_limit,
        transient_clearance=not args.no_transients,
    )
    problems += [
        p for p in settings.problems() if not (lines == () and p.startswith('line_frequencies'))
    ]
    if problems:
        raise ConfigError(problems, 'command line')
    return settings


def optimize_command(comp: params.Compressor, args: argparse.Namespace) -> dict:
    """Run the optimisation, write YAML + report + figure, optionally verify in the time domain."""
    from pathlib import Path

    from ..model import optimize
    from . import optimize_check, optimize_report

    settings = optimize_settings(args)
    if args.no_verify:
        result, rounds = optimize.optimize(comp, settings), None
    else:  # confirmed in the time domain, the transient limits tightened if it disagrees
        result, rounds = optimize_check.optimize_confirmed(comp, settings)
    out = Path(args.out)
    stem = out.with_suffix('') if out.suffix in ('.yaml', '.yml') else out
    optimised = result.problem.compressor(result.optimum.x)
    unit = 'um' if settings.quantity == 'displacement' else 'um/s^2'
    header = (
        'Generated by `compressor-vib optimize` from '
        f'{args.config or params.default_config_path()}\n'
        f'(seed {settings.seed}, variables {",".join(settings.variables)}, inherited modes '
        f'{settings.inherited_modes}): housing RMS {result.baseline.objective * 1e6:.4f} -> '
        f'{result.optimum.objective * 1e6:.4f} {unit} ({result.reduction_percent:.1f} % lower, '
        f'frequency domain).\n'
        f'Only the springs (and with the feet variable the grommet rates) differ from the source '
        f'file;\n'
        f'its comments are not carried over. Spring model and conventions: '
        f'compressor_vib_ros/model/optimize/.'
    )
    optimize_report.dump_compressor(optimised, out, header)
    rep = optimize_report.summary(result)
    if rounds is not None:
        rep['confirmation'] = rounds
    figure, report = Path(f'{stem}_spectrum.png'), Path(f'{stem}_report.md')
    optimize_report.spectrum_figure(result, figure)
    rep['files'] = {'compressor': str(out), 'report': str(report), 'figure': str(figure)}
    md = optimize_report.report_markdown(rep)
    report.write_text(md, encoding='utf-8')
    rep['markdown'] = md
    return rep


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(
        prog='compressor-vib', description='Virtual hermetic compressor model.'
    )
    sub = ap.add_subparsers(dest='command', required=True)
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument('--config', help='compressor YAML (default: config/compressor.yaml)')
    common.add_argument('--json', action='store_true', help='machine-readable output')
    sub.add_parser('modes', parents=[common], help='rigid-base and coupled natural frequencies')
    h = sub.add_parser('harmonics', parents=[common], help='steady-state amplitudes per order')
    h.add_argument(
        '--orders', type=int, default=10, help='number of running-speed orders (default 10)'
    )
    h.add_argument(
        '--line-frequency', type=float, help='line frequency [Hz] (default: from config)'
    )
    h.add_argument(
        '--constant-speed', action='store_true', help="paper's eq. 17 assumption (no gas torque)"
    )
    h.add_argument('--speed', type=float, help='constant speed [Hz] for --constant-speed')
    h.add_argument('--point', type=_point, help='housing point x,y,z [m] (default: first sensor)')
    p = sub.add_parser('paper', parents=[common], help="model vs the paper's Tables 1 and 2")
    p.add_argument('--markdown', action='store_true', help='Markdown tables (for docs/model.md)')
    s = sub.add_parser(
        'simulate', parents=[common], help='run a scenario faster than real time to MCAP'
    )
    s.add_argument(
        '--scenario', required=True, help="scenario YAML, or a name in config/scenarios ('paper')"
    )
    s.add_argument('--out', required=True, help='output: FILE.mcap (one file) or a bag directory')
    s.add_argument('--duration', type=float, help='override the scenario duration [s]')
    s.add_argument(
        '--seed',
        type=int,
        default=0,
        help="seed of the sensor noise and of a worn bearing's knocking (default 0)",
    )
    s.add_argument(
        '--quiet',
        action='store_true',
        help='no progress bar (there is none when stderr is not a terminal)',
    )
    s.add_argument(
        '--start-time',
        default='now',
        metavar='now|0|ISO-8601',
        help="the run's time 0: the wall clock (default now), the epoch (0), or e.g. "
        '2026-12-16T17:00:00Z; stamps, log times and metadata.yaml count from it',
    )
    s.add_argument(
        '--overwrite', action='store_true', help='replace an existing output file or bag directory'
    )
    d = sub.add_parser(
        'describe', help='every parameter with unit, range and description (Markdown)'
    )
    d.add_argument(
        'what',
        nargs='?',
        choices=('compressor', 'node'),
        help='the compressor YAML or the node parameters',
    )
    d.add_argument(
        '--write',
        metavar='FILE',
        help='(re)write the whole parameters page, both tables, e.g. docs/parameters.md',
    )
    fr = sub.add_parser(
        'faults-report', parents=[common], help='healthy vs faulty spectra of every fault scenario'
    )
    fr.add_argument('--out', required=True, help='output directory (faults.md + figures)')
    o = sub.add_parser(
        'optimize',
        parents=[common],
        help='search a suspension geometry with less housing vibration (paper section 6)',
    )
    o.add_argument(
        '--out',
        default='optimized_compressor.yaml',
        help='optimised compressor YAML (default optimized_compressor.yaml); the before/after '
        'table FILE_report.md and figure FILE_spectrum.png are written beside it',
    )
    o.add_argument('--seed', type=int, default=0, help='differential-evolution seed (default 0)')
    o.add_argument(
        '--workers',
        type=int,
        default=1,
        help=(
            'processes evaluating the population (-1: all cores; the result does not depend on it)'
        ),
    )
    o.add_argument(
        '--variables',
        default='length,tilt',
        help=(
            'comma list of {length, tilt, azimuth, position, feet} '
            "(default: the paper's length,tilt)"
        ),
    )
    o.add_argument(
        '--shared', default='', help='variables with one value for all springs, e.g. length'
    )
    o.add_argument(
        '--orders', type=int, default=10, help='running-speed orders in the RMS (default 10)'
    )
    o.add_argument(
        '--line-frequencies', default='60,50', help='line frequencies [Hz] (default 60,50)'
    )
    o.add_argument(
        '--combine',
        choices=('mean', 'max'),
        default='mean',
        help='RMS over the lines: mean or max',
    )
    o.add_argument('--quantity', choices=('displacement', 'acceleration'), default='displacement')
    o.add_argument(
        '--sag-limit-mm',
        type=float,
        default=5.0,
        help='static sag limit of the kit CoM (default 5)',
    )
    o.add_argument(
        '--lateral-clearance-mm',
        type=float,
        default=5.0,
        help='static horizontal offset limit at the kit-side spring seats (default 5)',
    )
    o.add_argument(
        '--static-tilt-limit-deg',
        type=float,
        default=1.0,
        help='static kit tilt limit (default 1)',
    )
    o.add_argument(
        '--frequency-margin',
        type=float,
        default=0.10,
        help='coupled modes at least this far from k x running speed, k = 1..3 (default 0.10)',
    )
    o.add_argument(
        '--inherited-modes',
        choices=('no_worse', 'strict', 'exempt'),
        default='no_worse',
        help='modes the baseline already has inside a band: must not move closer (default), '
        'must meet the margin anyway, or are exempt',
    )
    o.add_argument('--maxiter', type=int, default=300, help='DE generations (default 300)')
    o.add_argument(
        '--popsize', type=int, default=12, help='DE population per variable (default 12)'
    )
    o.add_argument(
        '--transient-limit',
        type=float,
        default=1.0,
        help="start and stop peak of the housing displacement at most this times the baseline's "
        '(default 1)',
    )
    o.add_argument(
        '--no-transients',
        action='store_true',
        help='no transient constraints (start/stop peaks, transient clearance at the springs)',
    )
    o.add_argument(
        '--no-verify',
        action='store_true',
        help=(
            'skip the time-domain check of the paper scenario '
            '(and its confirmation of the transients)'
        ),
    )
    ex = sub.add_parser(
        'export', help='one table per topic (Parquet or CSV) for pandas, MATLAB, Excel'
    )
    ex.add_argument('bag', help='an .mcap file or a bag directory')
    ex.add_argument(
        '--format',
        choices=('parquet', 'csv'),
        default='parquet',
        help='table format (default parquet)',
    )
    ex.add_argument(
        '--out', required=True, help='output directory, one <topic>.<format> per topic'
    )
    ex.add_argument('--overwrite', action='store_true', help='replace existing tables')
    ex.add_argument('--json', action='store_true', help='machine-readable output')
    rp = sub.add_parser(
        'repair', help='finish a bag cut short by a kill (as `mcap recover`), update metadata.yaml'
    )
    rp.add_argument('path', help='an .mcap file, or a bag directory (every file in it)')
    rp.add_argument('--json', action='store_true', help='machine-readable output')
    rb = sub.add_parser(
        'replay', help="re-run a live bag's model offline from its commands and seed"
    )
    rb.add_argument('bag', help="the node's live bag (an .mcap file or a bag directory)")
    rb.add_argument('--out', required=True, help='the re-run, an .mcap file')
    rb.add_argument('--overwrite', action='store_true', help='replace an existing output')
    rb.add_argument('--json', action='store_true', help='machine-readable output')
    w = sub.add_parser(
        'sweep', help='labelled fault sweeps (index.parquet + MCAPs), local pool or Dask'
    )
    w.add_argument('spec', help='sweep specification YAML (docs/sweep.md)')
    w.add_argument('--out', required=True, help='output directory (index.parquet, bags/)')
    w.add_argument('--workers', type=_positive, help='local worker processes (default: all cores)')
    w.add_argument(
        '--scheduler', help='address of an existing Dask scheduler, e.g. tcp://127.0.0.1:8786'
    )
    w.add_argument('--retry-errors', action='store_true', help='recompute runs recorded as error')
    r = sub.add_parser('report', help='figures and summary.md of a logged run')
    r.add_argument('bag', help='an .mcap file or a bag directory')
    r.add_argument('--out', required=True, help='output directory')
    r.add_argument('--json', action='store_true', help='print the summary as JSON')
    return ap


def run(args: argparse.Namespace) -> int:
    if args.command == 'harmonics':
        _check_harmonics_args(args)
    if args.command == 'describe':
        if args.write:
            with open(args.write, 'w', encoding='utf-8') as f:
                f.write(parameters_page())
            print(f'parameters page written to {args.write}')
        elif args.what:
            print(describe_markdown(args.what))
        else:
            print(
                'compressor-vib describe: give node, compressor or --write FILE', file=sys.stderr
            )
            return 2
        return 0
    if args.command == 'faults-report':
        from .simulate import faults_report

        print(f'fault page written to {faults_report(args)}')
        return 0
    if args.command == 'export':
        from .export import describe as describe_export
        from .export import export_command

        rep = export_command(args)
        print(json.dumps(rep, indent=2) if args.json else describe_export(rep))
        return 0
    if args.command == 'repair':
        from .repair import describe as describe_repair
        from .repair import repair_command

        rep = repair_command(args)
        print(json.dumps(rep, indent=2) if args.json else describe_repair(rep))
        return 0
    if args.command == 'replay':
        from .replay import replay_command

        rep = replay_command(args)
        print(
            json.dumps(rep, indent=2)
            if args.json
            else (
                f'{rep["out"]}: {rep["simulated_s"]:g} s re-run from {rep["commands"]} commands '
                f'of {rep["bag"]}'
            )
        )
        return 0
    if args.command == 'sweep':
        from .sweep import sweep_command  # dask, pyarrow, tqdm only needed here

        return sweep_command(args)
    if args.command == 'report':
        from .report import make_report

        rep = make_report(args.bag, args.out)
        print(json.dumps(rep, indent=2) if args.json else f'report written to {args.out}')
        return 0
    comp = params.load_compressor(args.config)
    if args.command != 'simulate':
        comp = faults.effective(comp)  # the frequency domain sees the machine as it runs
    if args.command == 'modes':
        rep = modes_report(comp)
        print(json.dumps(rep, indent=2)) if args.json else _print_modes(rep)
    elif args.command == 'harmonics':
        point = _default_point(comp, args.point)
        rep = harmonics_report(
            comp, args.orders, args.line_frequency, args.constant_speed, args.speed, point
        )
        print(json.dumps(rep, indent=2)) if args.json else _print_harmonics(rep)
    elif args.command == 'paper':
        rep = paper_report(comp)
        print(json.dumps(rep, indent=2) if args.json else paper_markdown(rep))
    elif args.command == 'optimize':
        rep = optimize_command(comp, args)
        markdown = rep.pop('markdown')
        print(json.dumps(rep, indent=2) if args.json else markdown)
    elif args.command == 'simulate':
        from .simulate import (  # ROS message packages only needed here
            simulate_command,
            start_time_ns,
        )

        try:
            args.start_time = start_time_ns(args.start_time)
        except argparse.ArgumentTypeError as exc:
            raise ConfigError([f'--start-time: {exc}'], 'command line') from None
        rep = simulate_command(args)
        print(
            json.dumps(rep, indent=2)
            if args.json
            else f'{rep["out"]}: {rep["simulated_s"]:g} s simulated in {rep["wall_s"]:.2f} s '
            f'({rep["real_time_factor"]:.0f}x real time), '
            f'{sum(rep["messages"].values())} messages, '
            f'{rep["bytes"] / 1e6:.2f} MB'
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return run(args)
    except ConfigError as exc:
        print(f'error: {exc}', file=sys.stderr)
        return 2
    except (RuntimeError, ValueError, OSError) as exc:  # OSError: BagWriteError (disk full, ...)
        print(f'error: {exc}', file=sys.stderr)
        return 1
    except KeyboardInterrupt:  # Ctrl-C: a bag being written is finished on the way out
        print('interrupted', file=sys.stderr)
        return 130


def console() -> None:
    """Console-script entry point."""
    try:
        code = main()
        sys.stdout.flush()
    except BrokenPipeError:  # e.g. `compressor-vib harmonics | head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        code = 1
    sys.exit(code)
