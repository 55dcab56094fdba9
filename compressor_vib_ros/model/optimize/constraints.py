"""The designer's constraints on a suspension design (paper section 6), as normalised violations.

Each constraint gives a violation >= 0 per design (0 = holds), scaled by its limit so that they
add up into the search's penalty (:mod:`.search`):

Limits the baseline already exceeds are, by default (``inherited_limits='no_worse'``), its own
values (:func:`limits`): the baseline is the shipped design and must stay feasible.

* static sag: vertical displacement of the kit CoM under the kit's weight, housing held (the
  kit's stiffness block; exact for the kit-to-housing motion), ``<= sag_limit``;
* kit clearance: horizontal static displacement of every kit-side seat ``<= lateral_clearance``,
  static tilt of the kit ``<= static_tilt_limit_deg``, and every spring's loaded length
  ``>= solid length + solid_clearance``;
* the force the grommets pass to the ground (the cabinet), RMS over feet, axes and orders, at
  most ``ground_force_limit`` times the baseline's at every line frequency;
* every undamped coupled natural frequency at least ``frequency_margin`` away from ``k f_run``,
  k = 1..``harmonic_bands``, at every line frequency (the rule compressor makers design mounts
  by). ``inherited_modes`` says what to do with a mode the baseline already has inside a band:
  ``'no_worse'`` -- it must not move closer than it was; ``'exempt'`` -- it is free (every other
  mode still needs the margin); ``'strict'`` -- the margin applies regardless;
* positive-definite stiffness: the lowest coupled and kit-on-rigid-base frequencies
  ``>= min_frequency``;
* transients (the paper's start and stop, :mod:`.transient`): the start and the stop peak of the
  housing displacement at most ``transient_limit`` times the baseline's; with
  ``transient_clearance``, at every kit-side seat the static horizontal offset plus the largest
  transient horizontal excursion ``<= lateral_clearance``, and every spring's largest transient
  compression ``<=`` its static travel to solid. ``transient_tightening`` scales these limits
  down when the time-domain confirmation finds the modal transients optimistic.
"""

from __future__ import annotations

import math

import numpy as np

from .settings import Settings


def _excess(value, limit):
    """Relative excess of ``value`` over ``limit`` (0 where it holds)."""
    return np.clip(value / limit - 1.0, 0.0, None)


def limits(s: Settings, base) -> dict:
    """The limits designs are held to [m, rad, 1]: the settings', except that with
    ``inherited_limits='no_worse'`` a limit the baseline evaluation ``base`` already exceeds
    becomes the baseline's own value (it must not get worse), as ``inherited_modes`` does for the
    modes.
    """
    lim = {
        'sag': s.sag_limit,
        'lateral_clearance': s.lateral_clearance,
        'static_tilt': math.radians(s.static_tilt_limit_deg),
        'solid_clearance': s.solid_clearance,
        'transient_clearance': s.lateral_clearance,
        'transient_solid': 1.0,
    }
    if base is None or s.inherited_limits != 'no_worse':
        return lim
    lim.update(
        sag=max(lim['sag'], base.sag),
        lateral_clearance=max(lim['lateral_clearance'], base.lateral),
        static_tilt=max(lim['static_tilt'], base.static_tilt),
        solid_clearance=min(lim['solid_clearance'], float(base.travel.min())),
    )
    if base.transient is not None:
        tr = base.transient
        lim['transient_clearance'] = max(
            lim['transient_clearance'], float((base.seat_lateral + tr['excursion']).max())
        )
        lim['transient_solid'] = max(1.0, float((tr['compression'] / base.travel).max()))
    return lim


def static_violations(r: dict, lim: dict, s: Settings, base_ground: np.ndarray | None) -> dict:
    """Statics, travel, stiffness and ground-force violations (S,) of evaluated designs ``r``
    (:meth:`~.problem.SuspensionProblem.core`) against ``lim`` (:func:`limits`); ``base_ground``
    (lines,) [N] the baseline's ground force.
    """
    lowest = np.minimum(r['freqs'].min(axis=1), r['f_kit'].min(axis=1))
    return {
        'sag': _excess(r['sag'], lim['sag']),
        'lateral_clearance': _excess(r['lateral'], lim['lateral_clearance']),
        'static_tilt': _excess(r['static_tilt'], lim['static_tilt']),
        'solid_clearance': np.clip(1.0 - r['travel'] / lim['solid_clearance'], 0.0, None).max(
            axis=1
        ),
        'positive_definite': np.clip(1.0 - lowest / s.min_frequency, 0.0, None),
        'ground_force': (
            np.zeros(len(r['x']))
            if base_ground is None
            else _excess(r['ground'], s.ground_force_limit * base_ground).sum(axis=1)
        ),
    }


def transient_violations(r: dict, lim: dict, s: Settings, base_peaks: np.ndarray | None) -> dict:
    """Violations (S,) of the transient constraints for designs with transient extremes
    ``r['transient']`` (S, 2 + 2 n) (:func:`.transient.peaks`) against ``lim`` (:func:`limits`);
    ``base_peaks`` the baseline's start and stop peak (or None).
    """
    tr, n, f = r['transient'], r['travel'].shape[1], s.transient_tightening
    zero = np.zeros(len(tr))
    out = {'start_peak': zero, 'stop_peak': zero}
    if base_peaks is not None and math.isfinite(s.transient_limit):
        out = {
            'start_peak': _excess(tr[:, 0], f * s.transient_limit * base_peaks[0]),
            'stop_peak': _excess(tr[:, 1], f * s.transient_limit * base_peaks[1]),
        }
    if s.transient_clearance:
        out['transient_clearance'] = _excess(
            r['lateral_seats'] + tr[:, 2 : 2 + n], f * lim['transient_clearance']
        ).max(axis=1)
        out['transient_solid'] = _excess(
            tr[:, 2 + n :], f * lim['transient_solid'] * r['travel']
        ).max(axis=1)
    return out


def frequency_rule(freqs: np.ndarray, bands: dict, s: Settings, base_sep: dict | None):
    """(violation (S,), separation, required) of the frequency margin for coupled frequencies
    ``freqs`` (S, 12) [Hz] against ``bands`` {line Hz: (k f_run) [Hz]}; separations and required
    distances are {line Hz: (S, 12, bands)}; ``base_sep`` the baseline's separations (None: this
    is the baseline).
    """
    sep, req, worst = {}, {}, np.zeros(len(freqs))
    for f, band in bands.items():
        sep[f] = np.abs(freqs[:, :, None] / band - 1.0)
        ref = sep[f] if base_sep is None else base_sep[f][None]
        if s.inherited_modes == 'strict':
            req[f] = np.full_like(sep[f], s.frequency_margin)
        elif (
            s.inherited_modes == 'no_worse'
        ):  # a mode the baseline has inside a band must not move closer
            req[f] = np.minimum(s.frequency_margin, ref)
        else:  # 'exempt': such modes are free, all others need the margin
            req[f] = np.where(ref < s.frequency_margin, 0.0, s.frequency_margin) + 0.0 * sep[f]
        if s.frequency_margin > 0:
            worst += np.clip(req[f] - sep[f], 0.0, None).sum(axis=(1, 2)) / s.frequency_margin
    return worst, sep, req


def _bounded(problem, ev) -> list[tuple[str, float, float]]:
    """(name, value, upper limit) of the constraints of evaluation ``ev`` that have one limit."""
    s, lim = problem.settings, problem.limits
    out = [
        ('sag', ev.sag, lim['sag']),
        ('lateral_clearance', ev.lateral, lim['lateral_clearance']),
        ('static_tilt', ev.static_tilt, lim['static_tilt']),
        ('solid_clearance', lim['solid_clearance'], float(ev.travel.min())),
    ]
    tr, base = ev.transient, problem.baseline
    if tr is None or base is None:
        return out
    f = s.transient_tightening
    if math.isfinite(s.transient_limit):
        out += [
            (key, tr[key], f * s.transient_limit * base.transient[key])
            for key in ('start_peak', 'stop_peak')
        ]
    if s.transient_clearance:
        out += [
            (
                'transient_clearance',
                float((ev.seat_lateral + tr['excursion']).max()),
                f * lim['transient_clearance'],
            ),
            (
                'transient_solid',
                float((tr['compression'] / ev.travel).max()),
                f * lim['transient_solid'],
            ),
        ]
    return out


def active_limits(problem, ev, tol: float = 0.02) -> list[dict]:
    """What holds a design back: constraints within ``tol`` of their limit, variables at a bound
    (within ``tol`` of the range) and modes within 0.2 % of their required band distance.
    """
    s, out = problem.settings, []
    for name, value, limit in _bounded(problem, ev):
        if value >= (1 - tol) * limit:
            out.append({'constraint': name, 'value': value, 'limit': limit})
    if problem.baseline is not None and math.isfinite(s.ground_force_limit):
        for f, g, g0 in zip(problem.lines, ev.ground_force, problem.baseline.ground_force):
            if g >= (1 - tol) * s.ground_force_limit * g0:
                out.append(
                    {
                        'constraint': 'ground_force',
                        'line_hz': f,
                        'value': float(g),
                        'limit': float(s.ground_force_limit * g0),
                    }
                )
    for name, v, (lo, hi) in zip(problem.names, ev.x, problem.bounds):
        if min(v - lo, hi - v) <= tol * (hi - lo):
            out.append(
                {
                    'variable': name,
                    'value': float(v),
                    'bound': float(lo if v - lo < hi - v else hi),
                }
            )
    for f in problem.lines:
        slack = ev.separation[f] - ev.required[f]
        for m, b in zip(*np.nonzero((slack < 2e-3) & (ev.required[f] > 0))):
            out.append(
                {
                    'constraint': 'frequency_margin',
                    'line_hz': f,
                    'mode': int(m) + 1,
                    'mode_hz': float(ev.frequencies[m]),
                    'order': int(b) + 1,
                    'band_hz': float(problem.bands[f][b]),
                    'separation': float(ev.separation[f][m, b]),
                    'required': float(ev.required[f][m, b]),
                }
            )
    return out


def baseline_band_modes(problem) -> list[dict]:
    """Modes the baseline already has closer than the margin to a band (they need
    'inherited_modes').
    """
    b, s, out = problem.baseline, problem.settings, []
    for f in problem.lines:
        for m, k in zip(*np.nonzero(b.separation[f] < s.frequency_margin)):
            out.append(
                {
                    'line_hz': f,
                    'mode': int(m) + 1,
                    'mode_hz': float(b.frequencies[m]),
                    'order': int(k) + 1,
                    'band_hz': float(problem.bands[f][k]),
                    'separation': float(b.separation[f][m, k]),
                }
            )
    return out
