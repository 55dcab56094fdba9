"""Time-domain check of a suspension design (paper sections 5.2 and 6): the paper scenario, integrated.

The optimiser works in the frequency domain; this runs a scenario (default ``paper``: start,
steady state, motor stop at 10 s, 18 s) through the time-domain integrator for a compressor file
and measures what the search claims: the steady-state housing RMS over the orders, the start and
stop peaks of the housing displacement and the excursions across the springs.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..model import params, suspension
from ..model.integrator import N_STATE, Simulator
from ..model.optimize import Result
from ..scenario import load_scenario


def time_domain_check(comp: params.Compressor, scenario_path=None, window: tuple[float, float] | None = None,
                      orders: int = 10, window_s: float = 4.0) -> dict:
    """The paper scenario (start, run, stop at 10 s, 18 s) in the time domain, housing displacement.

    Drives :class:`~compressor_vib_ros.model.integrator.Simulator` (the plant of ``compressor-vib simulate``) through the
    scenario's motor and line-frequency events with the sensor points' displacement as outputs.
    Returns the steady-state RMS over orders 1..``orders`` fitted by least squares in ``window``
    (mean speed from the crank angle there), the raw RMS of the window (mean removed, includes
    what is left of the start transient), and the peak displacement during the start (before
    the window) and after the stop. The default window is the last ``window_s`` seconds before
    the first motor-off event (the paper scenario: 6-10 s). ``spring_excursion_*`` are the largest
    dynamic kit-to-housing displacements across the springs (elastic centres) over the whole run,
    horizontal and vertical, to add to the static offsets when checking the kit's clearance.
    """
    path = Path(scenario_path) if scenario_path else params.default_config_path().parent / 'scenarios' / 'paper.yaml'
    sc = load_scenario(path)
    st = suspension.assemble(comp)
    pts = [s.position for s in comp.sensors]
    n_pts, n_sp = len(pts), len(comp.springs)
    c = np.zeros((3 * (n_pts + n_sp), N_STATE))
    c[:3 * n_pts, :12] = np.vstack([st.housing_point(p) for p in pts])
    c[3 * n_pts:, :12] = np.vstack([st.kit_point(sp.position) - st.housing_point(sp.position) for sp in comp.springs])
    sim = Simulator(comp, fast_outputs=(c, None), structure=st, state_decimation=10 ** 9)
    h, end = sim.h, int(round(sc.duration / sim.h))
    events = sorted((int(math.ceil(e.at / h - 1e-9)), e) for e in sc.events)
    stop_t = next((e.at for e in sc.events if e.kind == 'motor' and not e.value), sc.duration)
    window = tuple(window) if window is not None else (max(0.0, stop_t - window_s), stop_t)
    fast, shaft, step, ramp0 = [], [], 0, {}
    while step < end:
        while events and events[0][0] <= step:
            e = events.pop(0)[1]
            if e.kind == 'motor':
                sim.motor_on = bool(e.value)
            elif e.kind == 'line_frequency':
                sim.line_frequency = float(e.value)
            elif e.kind == 'line_frequency_ramp':
                r, frac, target = e.value
                start = ramp0.setdefault(r, sim.line_frequency)
                sim.line_frequency = start + frac * (target - start)
            else:
                raise ValueError(f'time-domain check: scenario event {e.kind!r} not supported')
        stop = min(end, events[0][0] if events else end)
        block = sim.step(stop - step)
        fast.append(block.fast)
        shaft.append(block.shaft[:, :2])
        step = stop
    y, sh = np.vstack(fast), np.vstack(shaft)
    rel = y[:, 3 * n_pts:].reshape(len(y), n_sp, 3)   # spring deflection about the static state
    y = y[:, :3 * n_pts]
    t = np.arange(1, len(y) + 1) * h
    sel = (t >= window[0]) & (t <= window[1])
    tw, yw = t[sel], y[sel]
    w0 = (sh[sel][-1, 0] - sh[sel][0, 0]) / (tw[-1] - tw[0])
    basis = [np.ones_like(tw)] + [f(k * w0 * (tw - tw[0])) for k in range(1, orders + 1) for f in (np.cos, np.sin)]
    coef = np.linalg.lstsq(np.array(basis).T, yw, rcond=None)[0]
    amp = np.hypot(coef[1::2], coef[2::2])                       # (orders, 3P)
    mag = np.linalg.norm(y.reshape(len(y), n_pts, 3), axis=2).max(axis=1)
    return {'scenario': sc.name, 'window_s': list(window), 'speed_hz': float(w0 / (2 * math.pi)),
            'steady_rms_m': float(math.sqrt((amp ** 2).sum() / (2 * n_pts))),
            'window_raw_rms_m': float(math.sqrt(((yw - yw.mean(axis=0)) ** 2).sum(axis=1).mean() / n_pts)),
            'start_peak_m': float(mag[t < window[0]].max()),
            'stop_peak_m': float(mag[t >= stop_t].max()) if stop_t < sc.duration else float('nan'),
            'spring_excursion_horizontal_m': float(np.hypot(rel[..., 0], rel[..., 1]).max()),
            'spring_excursion_vertical_m': float(np.abs(rel[..., 2]).max()),
            'order_amplitudes_m': amp.reshape(orders, n_pts, 3).tolist(),
            'spectrum': _window_spectrum(yw, h, n_pts)}


def _window_spectrum(yw: np.ndarray, h: float, n_pts: int) -> dict:
    """Amplitude spectrum (peak, Hann, 3 axes in quadrature, mean over points) of the window, <= 400 Hz."""
    win = np.hanning(len(yw))
    spec = np.abs(np.fft.rfft((yw - yw.mean(axis=0)) * win[:, None], axis=0)) * 2.0 / win.sum()
    freq = np.fft.rfftfreq(len(yw), h)
    keep = freq <= 400.0
    mag = np.sqrt((spec[keep] ** 2).reshape(keep.sum(), n_pts, 3).sum(axis=2).mean(axis=1))
    return {'frequency_hz': freq[keep].tolist(), 'amplitude_m': mag.tolist()}


def verify_time_domain(result: Result, optimized: params.Compressor) -> dict:
    """Run :func:`time_domain_check` for baseline and optimum; attach fd figures at the same line."""
    line = result.problem.comp.simulation.line_frequency
    td = {'baseline': time_domain_check(result.problem.comp, orders=result.settings.orders),
          'optimized': time_domain_check(optimized, orders=result.settings.orders), 'line_frequency_hz': line}
    if line in result.baseline.rms and result.settings.quantity == 'displacement':
        td['fd_reduction_percent'] = 100 * (1 - result.optimum.rms[line] / result.baseline.rms[line])
    else:
        td['fd_reduction_percent'] = float('nan')
    return td
