"""What ``compressor-vib optimize`` writes for people: the compressor YAML, the JSON summary, the
Markdown before/after report and the spectrum figure (paper section 6)."""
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
    text = yaml.safe_dump(params.to_mapping(comp), sort_keys=False, default_flow_style=None, width=110)
    lines = ''.join(f'# {ln}\n' if ln else '#\n' for ln in header.splitlines())
    Path(path).write_text(lines + text, encoding='utf-8')
    params.load_compressor(path)  # what we write must load


def design_table(ev: Evaluation) -> list[dict]:
    """Per-spring design: free/loaded length, tilt, azimuth, offsets, rates, position."""
    return [{'spring': i, 'free_length_mm': 1e3 * float(ev.free_length[i]),
             'loaded_length_mm': 1e3 * float(ev.loaded_length[i]), 'tilt_deg': math.degrees(ev.tilt[i]),
             'azimuth_deg': math.degrees(ev.azimuth[i]), 'seat_offset_mm': (1e3 * ev.offset[i]).tolist(),
             'axial_stiffness_n_per_m': sp.axial_stiffness, 'lateral_stiffness_n_per_m': sp.lateral_stiffness,
             'position_m': list(sp.position), 'axis': list(sp.axis)} for i, sp in enumerate(ev.springs)]


def summary(result: Result, unit_scale: float = 1e6) -> dict:
    """JSON-ready summary of a run (lengths in mm / um, angles in degrees)."""
    p, b, o = result.problem, result.baseline, result.optimum
    s = result.settings
    unit = 'um' if s.quantity == 'displacement' else 'um/s^2'

    def constraints(ev):
        return {'sag_mm': 1e3 * ev.sag, 'sag_limit_mm': 1e3 * s.sag_limit,
                'lateral_offset_mm': 1e3 * ev.lateral, 'lateral_clearance_mm': 1e3 * s.lateral_clearance,
                'static_tilt_deg': math.degrees(ev.static_tilt), 'static_tilt_limit_deg': s.static_tilt_limit_deg,
                'min_travel_to_solid_mm': 1e3 * float(ev.travel.min()),
                'solid_clearance_mm': 1e3 * s.solid_clearance,
                'lowest_mode_hz': float(min(ev.frequencies.min(), ev.rigid_base.min())),
                'frequency_margin_slack': {str(f): v for f, v in ev.frequency_margin.items()},
                'ground_force_rms_n': {str(f): float(g) for f, g in zip(p.lines, ev.ground_force)},
                'ground_force_limit_ratio': s.ground_force_limit,
                'violations': ev.violations, 'feasible': ev.feasible}

    def block(ev):
        return {'objective_rms': ev.objective * unit_scale,
                'rms_by_line': {str(f): v * unit_scale for f, v in ev.rms.items()},
                'order1_amplitude_by_line': {str(f): (ev.amplitudes[f][0] * unit_scale).tolist()
                                             for f in ev.amplitudes},
                'coupled_frequencies_hz': ev.frequencies.tolist(), 'rigid_base_frequencies_hz': ev.rigid_base.tolist(),
                'constraints': constraints(ev)}
    out = {'rms_reduction_percent': result.reduction_percent,
           'rms_reduction_by_line_percent': {str(f): v for f, v in result.reduction_by_line().items()},
           'baseline_rms': b.objective * unit_scale, 'optimized_rms': o.objective * unit_scale,
           'rms_unit': unit, 'objective': f'{s.combine} over lines {list(p.lines)} Hz of the housing {s.quantity} '
                                          f'RMS, orders 1..{s.orders}, {len(p.points)} sensor point(s)',
           'running_speed_hz': {str(f): w / (2 * math.pi) for f, w in p.speed.items()},
           'design_variables': dict(zip(p.names, o.x.tolist())),
           'design': design_table(o), 'baseline_design': design_table(b),
           'baseline': block(b), 'optimized': block(o),
           'active_limits': active_limits(p, o), 'baseline_modes_inside_margin': baseline_band_modes(p),
           'inherited_modes': s.inherited_modes, 'frequency_margin': s.frequency_margin,
           'search': {'method': 'scipy.optimize.differential_evolution', 'seed': s.seed, 'workers': s.workers,
                      'popsize': s.popsize, 'maxiter': s.maxiter, 'nfev': result.nfev, 'nit': result.nit,
                      'wall_s': result.wall_s, 'evaluations_per_s': result.evaluations_per_s,
                      'message': result.message, 'variables': list(s.variables)},
           'spring_model': [dataclasses.asdict(m) | {'baseline_free_length_m': float(l0)}
                            for m, l0 in zip(p.models, p.base_free)]}
    if result.time_domain:
        td = result.time_domain
        out['time_domain'] = {
            'scenario': td['baseline']['scenario'], 'window_s': td['baseline']['window_s'],
            'baseline_steady_rms_um': td['baseline']['steady_rms_m'] * 1e6,
            'optimized_steady_rms_um': td['optimized']['steady_rms_m'] * 1e6,
            'rms_reduction_percent': 100 * (1 - td['optimized']['steady_rms_m'] / td['baseline']['steady_rms_m']),
            'fd_reduction_percent_same_line': td['fd_reduction_percent'],
            'line_frequency_hz': td['line_frequency_hz'],
            'baseline_window_raw_rms_um': td['baseline']['window_raw_rms_m'] * 1e6,
            'optimized_window_raw_rms_um': td['optimized']['window_raw_rms_m'] * 1e6,
            'baseline_start_peak_um': td['baseline']['start_peak_m'] * 1e6,
            'optimized_start_peak_um': td['optimized']['start_peak_m'] * 1e6,
            'baseline_stop_peak_um': td['baseline']['stop_peak_m'] * 1e6,
            'optimized_stop_peak_um': td['optimized']['stop_peak_m'] * 1e6}
        for key in ('spring_excursion_horizontal_m', 'spring_excursion_vertical_m'):
            for tag in ('baseline', 'optimized'):
                out['time_domain'][f'{tag}_{key[:-2]}_mm'] = td[tag][key] * 1e3
        o_td = out['time_domain']
        o_td['clearance_with_transients_ok'] = bool(
            o.lateral + td['optimized']['spring_excursion_horizontal_m'] <= s.lateral_clearance)
    return out


def report_markdown(rep: dict) -> str:
    """Before/after tables (RMS, per-axis order-1 amplitudes, natural frequencies, statics, limits)."""
    b, o = rep['baseline'], rep['optimized']
    u = rep['rms_unit']
    lines = [f'# Suspension optimisation: {rep["rms_reduction_percent"]:.1f} % lower housing RMS', '',
             f'Objective: {rep["objective"]}. Variables: {", ".join(rep["search"]["variables"])}; '
             f'modes the baseline has inside the {100 * rep["frequency_margin"]:g} % margin: '
             f'`{rep["inherited_modes"]}`.', '',
             '| quantity | baseline | optimised | change |', '|---|---:|---:|---:|']

    def row(name, vb, vo, fmt='{:.3f}'):
        ch = f'{100 * (vo / vb - 1):+.1f} %' if vb else ''
        lines.append(f'| {name} | {fmt.format(vb)} | {fmt.format(vo)} | {ch} |')
    row(f'objective RMS [{u}]', b['objective_rms'], o['objective_rms'])
    for f in b['rms_by_line']:
        row(f'RMS at {f} Hz line [{u}]', b['rms_by_line'][f], o['rms_by_line'][f])
    for f in b['order1_amplitude_by_line']:
        for pi, (pb, po) in enumerate(zip(b['order1_amplitude_by_line'][f], o['order1_amplitude_by_line'][f])):
            for ax, vb, vo in zip('xyz', pb, po):
                row(f'1x amplitude {ax}, point {pi}, {f} Hz line [{u} peak]', vb, vo)
    cb, co = b['constraints'], o['constraints']
    row('static sag [mm] (limit {:g})'.format(cb['sag_limit_mm']), cb['sag_mm'], co['sag_mm'])
    row('lateral static offset at seats [mm] (limit {:g})'.format(cb['lateral_clearance_mm']),
        cb['lateral_offset_mm'], co['lateral_offset_mm'])
    row('static tilt [deg] (limit {:g})'.format(cb['static_tilt_limit_deg']), cb['static_tilt_deg'],
        co['static_tilt_deg'])
    row('min travel to solid [mm] (limit {:g})'.format(cb['solid_clearance_mm']), cb['min_travel_to_solid_mm'],
        co['min_travel_to_solid_mm'])
    for f in cb['ground_force_rms_n']:
        row(f'grommet force into the ground, {f} Hz line [N RMS] (limit x{cb["ground_force_limit_ratio"]:g})',
            cb['ground_force_rms_n'][f], co['ground_force_rms_n'][f])
    for f in cb['frequency_margin_slack']:
        row(f'frequency-margin slack at {f} Hz line [1] (>= 0 holds)', cb['frequency_margin_slack'][f],
            co['frequency_margin_slack'][f], '{:.4f}')
    if 'time_domain' in rep:
        td = rep['time_domain']
        row(f'time domain ({td["scenario"]}, {td["window_s"][0]:g}-{td["window_s"][1]:g} s) steady RMS [um]',
            td['baseline_steady_rms_um'], td['optimized_steady_rms_um'])
        row('time domain raw RMS of that window (incl. start transient) [um]', td['baseline_window_raw_rms_um'],
            td['optimized_window_raw_rms_um'])
        row('time domain start peak [um]', td['baseline_start_peak_um'], td['optimized_start_peak_um'])
        row('time domain stop peak [um]', td['baseline_stop_peak_um'], td['optimized_stop_peak_um'])
        row('largest dynamic horizontal excursion across a spring, whole run [mm]',
            td['baseline_spring_excursion_horizontal_mm'], td['optimized_spring_excursion_horizontal_mm'])
        row('largest dynamic vertical excursion across a spring, whole run [mm]',
            td['baseline_spring_excursion_vertical_mm'], td['optimized_spring_excursion_vertical_mm'])
    lines += ['', f'Feasible: baseline {cb["feasible"]}, optimised {co["feasible"]}.']
    if 'time_domain' in rep:
        ok = rep['time_domain']['clearance_with_transients_ok']
        lines += ['', f'Static lateral offset + largest start/stop excursion within the lateral clearance: '
                      f'{"yes" if ok else "NO (transients are not constrained by the search)"}.']
    if rep['baseline_modes_inside_margin']:
        lines += ['', 'Baseline modes already inside the frequency margin (no spring design can clear them):', '']
        lines += [f'- mode {m["mode"]} at {m["mode_hz"]:.2f} Hz is {100 * m["separation"]:.2f} % from '
                  f'{m["order"]}x = {m["band_hz"]:.2f} Hz at the {m["line_hz"]:g} Hz line'
                  for m in rep['baseline_modes_inside_margin']]
    if rep['active_limits']:
        lines += ['', 'Active limits at the optimum:', '']
        for lim in rep['active_limits']:
            if 'variable' in lim:
                lines.append(f'- variable {lim["variable"]} = {lim["value"]:.4g} at its bound {lim["bound"]:g}')
            elif lim['constraint'] == 'frequency_margin':
                lines.append(f'- mode {lim["mode"]} at {lim["mode_hz"]:.3f} Hz: {100 * lim["separation"]:.3f} % from '
                             f'{lim["order"]}x = {lim["band_hz"]:.2f} Hz at the {lim["line_hz"]:g} Hz line, '
                             f'required {100 * lim["required"]:.3f} %')
            else:
                lines.append(f'- {lim["constraint"]}: {lim["value"]:.4g} of limit {lim["limit"]:.4g}'
                             + (f' ({lim["line_hz"]:g} Hz line)' if 'line_hz' in lim else ''))
    lines += ['', '| mode | baseline coupled [Hz] | optimised coupled [Hz] | baseline rigid base [Hz] | '
              'optimised rigid base [Hz] |', '|---:|---:|---:|---:|---:|']
    rb, ro = b['rigid_base_frequencies_hz'], o['rigid_base_frequencies_hz']
    for i, (fb, fo) in enumerate(zip(b['coupled_frequencies_hz'], o['coupled_frequencies_hz'])):
        extra = f'{rb[i]:.2f} | {ro[i]:.2f}' if i < len(rb) else ' | '
        lines.append(f'| {i + 1} | {fb:.2f} | {fo:.2f} | {extra} |')
    lines += ['', '| spring | free length [mm] | loaded [mm] | tilt [deg] | azimuth [deg] | k_ax [N/m] | '
              'k_lat [N/m] | elastic centre [mm] |', '|---|---:|---:|---:|---:|---:|---:|---|']
    for tag, rows in (('baseline', rep['baseline_design']), ('optimised', rep['design'])):
        for r in rows:
            lines.append(f'| {r["spring"]} {tag} | {r["free_length_mm"]:.2f} | {r["loaded_length_mm"]:.2f} | '
                         f'{r["tilt_deg"]:.2f} | {r["azimuth_deg"]:.2f} | {r["axial_stiffness_n_per_m"]:.0f} | '
                         f'{r["lateral_stiffness_n_per_m"]:.0f} | '
                         + ', '.join(f'{1e3 * v:.1f}' for v in r['position_m']) + ' |')
    s = rep['search']
    lines += ['', f'Search: {s["method"]}, seed {s["seed"]}, workers {s["workers"]}, {s["nfev"]} evaluations, '
              f'{s["nit"]} generations, {s["wall_s"]:.1f} s ({s["evaluations_per_s"]:.0f} evaluations/s); '
              f'{s["message"]}.']
    return '\n'.join(lines) + '\n'


def spectrum_figure(result: Result, path) -> None:
    """Before/after figure: per-order housing amplitude at each line, and the time-domain spectrum."""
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
        for ev, label, c, dx in ((b, 'baseline', 'tab:gray', -0.2), (o, 'optimised', 'tab:blue', 0.2)):
            mag = np.sqrt((ev.amplitudes[f] ** 2).sum(axis=2).mean(axis=1)) * 1e6  # 3 axes, mean over points
            if st.quantity == 'acceleration':
                mag = mag * (k * p.speed[f]) ** 2
            ax.bar(k + dx, mag, width=0.4, color=c, label=f'{label}: RMS {ev.rms[f] * 1e6:.3f} {unit}')
        ax.set_yscale('log')
        ax.set_xticks(k, [f'{i}x\n{i * f0:.0f}' for i in k], fontsize=7)
        ax.set_title(f'housing {st.quantity} at the sensor point(s), {f:g} Hz line ({f0:.2f} Hz running speed)',
                     fontsize=9)
        ax.set_ylabel(f'peak [{unit}]')
        ax.legend(fontsize=8)
    axes[len(p.lines) - 1, 0].set_xlabel('order / frequency [Hz]', fontsize=8)
    if td:
        ax = axes[-1, 0]
        for key, label, c, lw in (('baseline', 'baseline', 'tab:gray', 1.6),
                                  ('optimized', 'optimised', 'tab:blue', 0.8)):
            sp = td[key]['spectrum']
            ax.semilogy(sp['frequency_hz'], np.asarray(sp['amplitude_m']) * 1e6, color=c, lw=lw,
                        label=f'{label}: steady orders RMS {td[key]["steady_rms_m"] * 1e6:.3f} um')
        ax.set_xlim(0, 400)
        ax.set_ylim(1e-5, None)
        w = td['baseline']['window_s']
        ax.set_title(f'time domain, {td["baseline"]["scenario"]} scenario at {td["line_frequency_hz"]:g} Hz, '
                     f'housing displacement {w[0]:g}-{w[1]:g} s (Hann)', fontsize=9)
        ax.set_ylabel('amplitude [um]')
        ax.set_xlabel('frequency [Hz]')
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
