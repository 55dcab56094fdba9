"""What ``compressor-vib optimize`` writes for people: the compressor YAML, the JSON summary, the
Markdown before/after report and the spectrum figure (paper section 6).
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import yaml

from ..model import params
from ..model.optimize import Evaluation, Result, active_limits, baseline_band_modes


def dump_compressor(comp: params.Compressor, path, header: str = '') -> None:
    """Write a complete compressor YAML that :func:`params.load_compressor` accepts."""
    text = yaml.safe_dump(
        params.to_mapping(comp), sort_keys=False, default_flow_style=None, width=110
    )
    lines = ''.join(f'# {ln}\n' if ln else '#\n' for ln in header.splitlines())
    Path(path).write_text(lines + text, encoding='utf-8')
    params.load_compressor(path)  # what we write must load


def design_table(ev: Evaluation) -> list[dict]:
    """Per-spring design: free/loaded length, tilt, azimuth, offsets, rates, position."""
    return [
        {
            'spring': i,
            'free_length_mm': 1e3 * float(ev.free_length[i]),
            'loaded_length_mm': 1e3 * float(ev.loaded_length[i]),
            'tilt_deg': math.degrees(ev.tilt[i]),
            'azimuth_deg': math.degrees(ev.azimuth[i]),
            'seat_offset_mm': (1e3 * ev.offset[i]).tolist(),
            'axial_stiffness_n_per_m': sp.axial_stiffness,
            'lateral_stiffness_n_per_m': sp.lateral_stiffness,
            'position_m': list(sp.position),
            'axis': list(sp.axis),
        }
        for i, sp in enumerate(ev.springs)
    ]


def _constraints(result: Result, ev: Evaluation) -> dict:
    """The constraint figures of one evaluation, in mm, um and degrees."""
    s, p, lim = (
        result.settings,
        result.problem,
        result.problem.limits,
    )  # limits as applied (inherited ones)
    out = {
        'sag_mm': 1e3 * ev.sag,
        'sag_limit_mm': 1e3 * lim['sag'],
        'lateral_offset_mm': 1e3 * ev.lateral,
        'lateral_clearance_mm': 1e3 * lim['lateral_clearance'],
        'static_tilt_deg': math.degrees(ev.static_tilt),
        'static_tilt_limit_deg': math.degrees(lim['static_tilt']),
        'min_travel_to_solid_mm': 1e3 * float(ev.travel.min()),
        'solid_clearance_mm': 1e3 * lim['solid_clearance'],
        'lowest_mode_hz': float(min(ev.frequencies.min(), ev.rigid_base.min())),
        'frequency_margin_slack': {str(f): v for f, v in ev.frequency_margin.items()},
        'ground_force_rms_n': {str(f): float(g) for f, g in zip(p.lines, ev.ground_force)},
        'ground_force_limit_ratio': s.ground_force_limit,
        'violations': ev.violations,
        'feasible': ev.feasible,
    }
    if ev.transient is not None:
        tr = ev.transient
        out['transient_model'] = {
            'start_peak_um': 1e6 * tr['start_peak'],
            'stop_peak_um': 1e6 * tr['stop_peak'],
            'largest_seat_excursion_mm': 1e3 * float(tr['excursion'].max()),
            'min_travel_left_mm': 1e3 * float((ev.travel - tr['compression']).min()),
            'largest_seat_offset_mm': 1e3 * float((ev.seat_lateral + tr['excursion']).max()),
            'seat_offset_limit_mm': 1e3 * lim['transient_clearance'],
            'transient_limit_ratio': s.transient_limit,
            'transient_tightening': s.transient_tightening,
        }
    return out


def _block(result: Result, ev: Evaluation, unit_scale: float) -> dict:
    return {
        'objective_rms': ev.objective * unit_scale,
        'rms_by_line': {str(f): v * unit_scale for f, v in ev.rms.items()},
        'order1_amplitude_by_line': {
            str(f): (ev.amplitudes[f][0] * unit_scale).tolist() for f in ev.amplitudes
        },
        'coupled_frequencies_hz': ev.frequencies.tolist(),
        'rigid_base_frequencies_hz': ev.rigid_base.tolist(),
        'constraints': _constraints(result, ev),
    }


def _time_domain(td: dict) -> dict:
    """The time-domain check of baseline and optimum
    (:func:`..optimize_check.verify_time_domain`), in um / mm.
    """
    b, o = td['baseline'], td['optimized']
    out = {
        'scenario': b['scenario'],
        'window_s': b['window_s'],
        'line_frequency_hz': td['line_frequency_hz'],
        'rms_reduction_percent': 100 * (1 - o['steady_rms_m'] / b['steady_rms_m']),
        'fd_reduction_percent_same_line': td['fd_reduction_percent'],
    }
    for tag, run in (('baseline', b), ('optimized', o)):
        for key in ('steady_rms', 'window_raw_rms', 'start_peak', 'stop_peak'):
            out[f'{tag}_{key}_um'] = run[f'{key}_m'] * 1e6
        for key in ('spring_excursion_horizontal', 'spring_excursion_vertical'):
            out[f'{tag}_{key}_mm'] = run[f'{key}_m'] * 1e3
    if 'transients' in td:
        out['transient_constraints'] = {
            k: {'value_mm': 1e3 * v['value_m'], 'limit_mm': 1e3 * v['limit_m'], 'ok': v['ok']}
            for k, v in td['transients'].items()
        }
    return out


def summary(result: Result, unit_scale: float = 1e6) -> dict:
    """JSON-ready summary of a run (lengths in mm / um, angles in degrees)."""
    p, b, o, s = result.problem, result.baseline, result.optimum, result.settings
    unit = 'um' if s.quantity == 'displacement' else 'um/s^2'
    out = {
        'rms_reduction_percent': result.reduction_percent,
        'rms_reduction_by_line_percent': {
            str(f): v for f, v in result.reduction_by_line().items()
        },
        'baseline_rms': b.objective * unit_scale,
        'optimized_rms': o.objective * unit_scale,
        'rms_unit': unit,
        'objective': f'{s.combine} over lines {list(p.lines)} Hz of the housing {s.quantity} '
        f'RMS, orders 1..{s.orders}, {len(p.points)} sensor point(s)',
        'running_speed_hz': {str(f): w / (2 * math.pi) for f, w in p.speed.items()},
        'design_variables': dict(zip(p.names, o.x.tolist())),
        'design': design_table(o),
        'baseline_design': design_table(b),
        'baseline': _block(result, b, unit_scale),
        'optimized': _block(result, o, unit_scale),
        'active_limits': active_limits(p, o),
        'baseline_modes_inside_margin': baseline_band_modes(p),
        'inherited_modes': s.inherited_modes,
        'frequency_margin': s.frequency_margin,
        'search': {
            'method': 'scipy.optimize.differential_evolution',
            'seed': s.seed,
            'workers': s.workers,
            'popsize': s.popsize,
            'maxiter': s.maxiter,
            'nfev': result.nfev,
            'nit': result.nit,
            'wall_s': result.wall_s,
            'evaluations_per_s': result.evaluations_per_s,
            'message': result.message,
            'variables': list(s.variables),
        },
        'spring_model': [
            dataclasses.asdict(m) | {'baseline_free_length_m': float(l0)}
            for m, l0 in zip(p.models, p.base_free)
        ],
    }
    if result.time_domain:
        out['time_domain'] = _time_domain(result.time_domain)
    return out


def _table_rows(rep: dict) -> list[str]:
    """The before/after table: RMS, 1x amplitudes, statics, limits, transients, time domain."""
    b, o, u = rep['baseline'], rep['optimized'], rep['rms_unit']
    lines = ['| quantity | baseline | optimised | change |', '|---|---:|---:|---:|']

    def row(name, vb, vo, fmt='{:.3f}'):
        ch = f'{100 * (vo / vb - 1):+.1f} %' if vb else ''
        lines.append(f'| {name} | {fmt.format(vb)} | {fmt.format(vo)} | {ch} |')

    row(f'objective RMS [{u}]', b['objective_rms'], o['objective_rms'])
    for f in b['rms_by_line']:
        row(f'RMS at {f} Hz line [{u}]', b['rms_by_line'][f], o['rms_by_line'][f])
    for f in b['order1_amplitude_by_line']:
        for pi, (pb, po) in enumerate(
            zip(b['order1_amplitude_by_line'][f], o['order1_amplitude_by_line'][f])
        ):
            for ax, vb, vo in zip('xyz', pb, po):
                row(f'1x amplitude {ax}, point {pi}, {f} Hz line [{u} peak]', vb, vo)
    cb, co = b['constraints'], o['constraints']
    row('static sag [mm] (limit {:g})'.format(cb['sag_limit_mm']), cb['sag_mm'], co['sag_mm'])
    row(
        'lateral static offset at seats [mm] (limit {:g})'.format(cb['lateral_clearance_mm']),
        cb['lateral_offset_mm'],
        co['lateral_offset_mm'],
    )
    row(
        'static tilt [deg] (limit {:.3g})'.format(cb['static_tilt_limit_deg']),
        cb['static_tilt_deg'],
        co['static_tilt_deg'],
    )
    row(
        'min travel to solid [mm] (limit {:g})'.format(cb['solid_clearance_mm']),
        cb['min_travel_to_solid_mm'],
        co['min_travel_to_solid_mm'],
    )
    for f in cb['ground_force_rms_n']:
        row(
            f'grommet force into the ground, {f} Hz line [N RMS] '
            f'(limit x{cb["ground_force_limit_ratio"]:g})',
            cb['ground_force_rms_n'][f],
            co['ground_force_rms_n'][f],
        )
    for f in cb['frequency_margin_slack']:
        row(
            f'frequency-margin slack at {f} Hz line [1] (>= 0 holds)',
            cb['frequency_margin_slack'][f],
            co['frequency_margin_slack'][f],
            '{:.4f}',
        )
    if 'transient_model' in cb:
        tb, to = cb['transient_model'], co['transient_model']
        row(
            'modal transient model: start peak [um] (limit: baseline)',
            tb['start_peak_um'],
            to['start_peak_um'],
        )
        row(
            'modal transient model: stop peak [um] (limit: baseline)',
            tb['stop_peak_um'],
            to['stop_peak_um'],
        )
        row(
            'modal transient model: largest horizontal excursion at a kit seat [mm]',
            tb['largest_seat_excursion_mm'],
            to['largest_seat_excursion_mm'],
        )
        row(
            (
                'modal transient model: static + transient offset at the worst kit seat [mm] '
                '(limit {:.3f})'
            ).format(tb['seat_offset_limit_mm']),
            tb['largest_seat_offset_mm'],
            to['largest_seat_offset_mm'],
        )
        row(
            'modal transient model: least travel to solid left [mm]',
            tb['min_travel_left_mm'],
            to['min_travel_left_mm'],
        )
    if 'time_domain' in rep:
        td = rep['time_domain']
        row(
            f'time domain ({td["scenario"]}, {td["window_s"][0]:g}-{td["window_s"][1]:g} s) '
            'steady RMS [um]',
            td['baseline_steady_rms_um'],
            td['optimized_steady_rms_um'],
        )
        row(
            'time domain raw RMS of that window (incl. start transient) [um]',
            td['baseline_window_raw_rms_um'],
            td['optimized_window_raw_rms_um'],
        )
        row(
            'time domain start peak [um]',
            td['baseline_start_peak_um'],
            td['optimized_start_peak_um'],
        )
        row(
            'time domain stop peak [um]', td['baseline_stop_peak_um'], td['optimized_stop_peak_um']
        )
        row(
            'time domain largest horizontal excursion at a kit seat, whole run [mm]',
            td['baseline_spring_excursion_horizontal_mm'],
            td['optimized_spring_excursion_horizontal_mm'],
        )
        row(
            'time domain largest vertical excursion at a kit seat, whole run [mm]',
            td['baseline_spring_excursion_vertical_mm'],
            td['optimized_spring_excursion_vertical_mm'],
        )
    return lines


def _transient_lines(rep: dict) -> list[str]:
    """The transient constraints as the time domain judges the optimum."""
    tc = rep.get('time_domain', {}).get('transient_constraints')
    if not tc:
        return []
    names = {
        'start_peak': 'start peak of the housing displacement [mm] <= baseline',
        'stop_peak': 'stop peak of the housing displacement [mm] <= baseline',
        'clearance': (
            'static + transient horizontal offset at the worst kit seat [mm] <= clearance'
        ),
        'travel_to_solid': 'least travel to solid left during the run [mm] >= 0',
    }
    out = [
        '',
        'Transient constraints of the optimum in the time domain:',
        '',
        '| constraint | value | limit | holds |',
        '|---|---:|---:|---|',
    ]
    for key, v in tc.items():
        out.append(
            f'| {names[key]} | {v["value_mm"]:.4f} | {v["limit_mm"]:.4f} | '
            f'{"yes" if v["ok"] else "NO"} |'
        )
    return out


def _limit_lines(rep: dict) -> list[str]:
    """Baseline modes inside the margin and what holds the optimum back."""
    out = []
    if rep['baseline_modes_inside_margin']:
        out += [
            '',
            (
                'Baseline modes already inside the frequency margin '
                '(no spring design can clear them):'
            ),
            '',
        ]
        out += [
            f'- mode {m["mode"]} at {m["mode_hz"]:.2f} Hz is {100 * m["separation"]:.2f} % from '
            f'{m["order"]}x = {m["band_hz"]:.2f} Hz at the {m["line_hz"]:g} Hz line'
            for m in rep['baseline_modes_inside_margin']
        ]
    if rep['active_limits']:
        out += ['', 'Active limits at the optimum:', '']
        for lim in rep['active_limits']:
            if 'variable' in lim:
                out.append(
                    f'- variable {lim["variable"]} = {lim["value"]:.4g} at its bound '
                    f'{lim["bound"]:g}'
                )
            elif lim['constraint'] == 'frequency_margin':
                out.append(
                    f'- mode {lim["mode"]} at {lim["mode_hz"]:.3f} Hz: '
                    f'{100 * lim["separation"]:.3f} % from '
                    f'{lim["order"]}x = {lim["band_hz"]:.2f} Hz at the {lim["line_hz"]:g} Hz '
                    'line, '
                    f'required {100 * lim["required"]:.3f} %'
                )
            else:
                out.append(
                    f'- {lim["constraint"]}: {lim["value"]:.4g} of limit {lim["limit"]:.4g}'
                    + (f' ({lim["line_hz"]:g} Hz line)' if 'line_hz' in lim else '')
                )
    return out


def _mode_and_spring_tables(rep: dict) -> list[str]:
    b, o = rep['baseline'], rep['optimized']
    out = [
        '',
        '| mode | baseline coupled [Hz] | optimised coupled [Hz] | baseline rigid base [Hz] | '
        'optimised rigid base [Hz] |',
        '|---:|---:|---:|---:|---:|',
    ]
    rb, ro = b['rigid_base_frequencies_hz'], o['rigid_base_frequencies_hz']
    for i, (fb, fo) in enumerate(zip(b['coupled_frequencies_hz'], o['coupled_frequencies_hz'])):
        extra = f'{rb[i]:.2f} | {ro[i]:.2f}' if i < len(rb) else ' | '
        out.append(f'| {i + 1} | {fb:.2f} | {fo:.2f} | {extra} |')
    out += [
        '',
        '| spring | free length [mm] | loaded [mm] | tilt [deg] | azimuth [deg] | k_ax [N/m] | '
        'k_lat [N/m] | elastic centre [mm] |',
        '|---|---:|---:|---:|---:|---:|---:|---|',
    ]
    for tag, rows in (('baseline', rep['baseline_design']), ('optimised', rep['design'])):
        for r in rows:
            out.append(
                f'| {r["spring"]} {tag} | {r["free_length_mm"]:.2f} | '
                f'{r["loaded_length_mm"]:.2f} | '
                f'{r["tilt_deg"]:.2f} | {r["azimuth_deg"]:.2f} | '
                f'{r["axial_stiffness_n_per_m"]:.0f} | '
                f'{r["lateral_stiffness_n_per_m"]:.0f} | '
                + ', '.join(f'{1e3 * v:.1f}' for v in r['position_m'])
                + ' |'
            )
    return out


def report_markdown(rep: dict) -> str:
    """Before/after tables (RMS, per-axis order-1 amplitudes, natural frequencies, statics, limits,
    transients and their time-domain check).
    """
    lines = [
        f'# Suspension optimisation: {rep["rms_reduction_percent"]:.1f} % lower housing RMS',
        '',
        f'Objective: {rep["objective"]}. Variables: {", ".join(rep["search"]["variables"])}; '
        f'modes the baseline has inside the {100 * rep["frequency_margin"]:g} % margin: '
        f'`{rep["inherited_modes"]}`.',
        '',
    ]
    lines += _table_rows(rep)
    cb, co = rep['baseline']['constraints'], rep['optimized']['constraints']
    lines += [
        '',
        f'Feasible: baseline {cb["feasible"]}, optimised {co["feasible"]} '
        f'(limits as applied: a limit '
        f'the baseline exceeds is its own value; the transient ones scaled by the tightening '
        f'{co.get("transient_model", {}).get("transient_tightening", 1.0):.4f}, '
        f'which can leave the '
        f'baseline outside them).',
    ]
    lines += _transient_lines(rep) + _limit_lines(rep) + _mode_and_spring_tables(rep)
    s = rep['search']
    lines += [
        '',
        f'Search: {s["method"]}, seed {s["seed"]}, workers {s["workers"]}, '
        f'{s["nfev"]} evaluations, '
        f'{s["nit"]} generations, {s["wall_s"]:.1f} s '
        f'({s["evaluations_per_s"]:.0f} evaluations/s); '
        f'{s["message"]}.',
    ]
    if 'confirmation' in rep:
        lines += [
            '',
            'Time-domain confirmation: '
            + '; '.join(
                f'round {i + 1}: tightening {r["transient_tightening"]:.4f}, '
                f'{r["rms_reduction_percent"]:.1f} %'
                for i, r in enumerate(rep['confirmation'])
            )
            + '.',
        ]
    return '\n'.join(lines) + '\n'


def spectrum_figure(result: Result, path) -> None:
    """Before/after figure: per-order housing amplitude at each line, and the time-domain
    spectrum.
    """
    import matplotlib

    matplotlib.use('Agg')
    import matplotlib.pyplot as plt

    p, b, o = result.problem, result.baseline, result.optimum
    td, st = result.time_domain, result.settings
    panels = len(p.lines) + (1 if td else 0)
    fig, axes = plt.subplots(panels, 1, figsize=(8, 2.8 * panels), squeeze=False)
    unit = 'um' if st.quantity == 'displacement' else 'um/s^2'
    k = np.arange(1, st.orders + 1)
    for ax, f in zip(axes[:, 0], p.lines):
        f0 = p.speed[f] / (2 * math.pi)
        for ev, label, c, dx in (
            (b, 'baseline', 'tab:gray', -0.2),
            (o, 'optimised', 'tab:blue', 0.2),
        ):
            mag = (
                np.sqrt((ev.amplitudes[f] ** 2).sum(axis=2).mean(axis=1)) * 1e6
            )  # 3 axes, mean over points
            if st.quantity == 'acceleration':
                mag = mag * (k * p.speed[f]) ** 2
            ax.bar(
                k + dx, mag, width=0.4, color=c, label=f'{label}: RMS {ev.rms[f] * 1e6:.3f} {unit}'
            )
        ax.set_yscale('log')
        ax.set_xticks(k, [f'{i}x\n{i * f0:.0f}' for i in k], fontsize=7)
        ax.set_title(
            f'housing {st.quantity} at the sensor point(s), {f:g} Hz line '
            f'({f0:.2f} Hz running speed)',
            fontsize=9,
        )
        ax.set_ylabel(f'peak [{unit}]')
        ax.legend(fontsize=8)
    axes[len(p.lines) - 1, 0].set_xlabel('order / frequency [Hz]', fontsize=8)
    if td:
        ax = axes[-1, 0]
        for key, label, c, lw in (
            ('baseline', 'baseline', 'tab:gray', 1.6),
            ('optimized', 'optimised', 'tab:blue', 0.8),
        ):
            sp = td[key]['spectrum']
            ax.semilogy(
                sp['frequency_hz'],
                np.asarray(sp['amplitude_m']) * 1e6,
                color=c,
                lw=lw,
                label=f'{label}: steady orders RMS {td[key]["steady_rms_m"] * 1e6:.3f} um',
            )
        ax.set_xlim(0, 400)
        ax.set_ylim(1e-5, None)
        w = td['baseline']['window_s']
        ax.set_title(
            f'time domain, {td["baseline"]["scenario"]} scenario at '
            f'{td["line_frequency_hz"]:g} Hz, '
            f'housing displacement {w[0]:g}-{w[1]:g} s (Hann)',
            fontsize=9,
        )
        ax.set_ylabel('amplitude [um]')
        ax.set_xlabel('frequency [Hz]')
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
