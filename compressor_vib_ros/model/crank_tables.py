"""Periodic crank-angle tables: the mechanism's beta-dependent coefficients as cubic splines.

The time-domain kernel evaluates the shaft equation four times per step and the kit load once;
the closed forms of :mod:`kinematics` and :mod:`gas_cycle` (sines, square roots, ``V^n``) cost
too much at 20 kHz. Every coefficient depends on beta alone and is 2 pi periodic, so it is
tabulated once on ``N_TABLE`` points and interpolated by a periodic cubic spline
(``scipy.interpolate.CubicSpline``); with 4096 intervals the interpolation error is below
1e-9 of each coefficient's range (checked by the tests against the closed forms).

Two tables, both ``(n, 4, n_columns)``: interval, power of the local offset (highest first),
column -- so that one interval's coefficients of all columns are adjacent in memory:

* the shaft table (what eq. 10 needs at every RK4 stage, 3 cache lines per interval):
  ``J``, ``dJ/dbeta / 2``, friction ``c_b + C_p k1^2``, gas lever ``k1 A``, ``V^-n`` (the
  trapped gas pressure is ``C V^-n``), ``V^n``;
* the load table: ``A(beta)`` (6) then ``B(beta)`` (6) of the kit load ``A w^2 + B alpha``.

The number of intervals must be a power of two, so that locating an angle needs no integer
division.
"""
from __future__ import annotations

import math

import numpy as np
from ._jit import inline_kernel, kernel
from scipy.interpolate import CubicSpline

from . import gas_cycle
from .kinematics import AREA, C_BEAR, C_PIST, VC, generalised_inertia, load_coefficient_table, slider_crank

N_TABLE = 4096
J, HDJ, FRICTION, GAS_LEVER, V_NEG_N, V_POS_N = range(6)
N_SHAFT = 6
LOAD_A, LOAD_B, N_LOAD = 0, 6, 12


@kernel
def _shaft_columns(betas, p):
    out = np.empty((betas.shape[0], 4))
    for i in range(betas.shape[0]):
        _, k1, _ = slider_crank(betas[i], p)
        j, hdj = generalised_inertia(betas[i], p)
        out[i, 0], out[i, 1] = j, hdj
        out[i, 2], out[i, 3] = p[C_BEAR] + p[C_PIST] * k1 * k1, k1 * p[AREA]
    return out


def shaft_columns(betas: np.ndarray, p: np.ndarray, g: np.ndarray) -> np.ndarray:
    """The shaft table's coefficients at crank angles ``betas`` (n x N_SHAFT), from closed forms."""
    n = g[gas_cycle.N_POLY]
    vol = p[VC] + p[AREA] * np.array([slider_crank(b, p)[0] for b in betas])
    return np.hstack([_shaft_columns(betas, p), (vol ** -n)[:, None], (vol ** n)[:, None]])


def load_columns(betas: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The load table's coefficients A, B at crank angles ``betas`` (n x N_LOAD)."""
    return np.hstack(load_coefficient_table(betas, p))


def _periodic_spline(values: np.ndarray) -> np.ndarray:
    """(n, 4, columns) periodic cubic-spline coefficients of samples at 2 pi i / n, i = 0..n."""
    knots = np.linspace(0.0, 2.0 * math.pi, values.shape[0])
    values = values.copy()
    values[-1] = values[0]
    spline = CubicSpline(knots, values, bc_type='periodic')
    return np.ascontiguousarray(np.transpose(spline.c, (1, 0, 2)))


def build(p: np.ndarray, g: np.ndarray, n: int = N_TABLE) -> tuple[np.ndarray, np.ndarray]:
    """(shaft table, load table) for mechanism ``p`` and gas ``g``, ``n`` intervals (power of 2)."""
    if n < 1 or n & (n - 1):
        raise ValueError(f'the number of table intervals must be a power of two, got {n}')
    knots = np.linspace(0.0, 2.0 * math.pi, n + 1)
    return _periodic_spline(shaft_columns(knots, p, g)), _periodic_spline(load_columns(knots, p))


@inline_kernel
def locate(beta, table):
    """(interval, local offset [rad]) of crank angle ``beta`` in the periodic table."""
    n = table.shape[0]
    q = beta * (n / (2.0 * math.pi))
    fq = np.floor(q)  # a float: math.floor would round-trip through an integer
    return int(fq) & (n - 1), (q - fq) * (2.0 * math.pi / n)


@inline_kernel
def value(table, i, dx, col):
    """Spline value of column ``col`` in interval ``i`` at offset ``dx``."""
    return ((table[i, 0, col] * dx + table[i, 1, col]) * dx + table[i, 2, col]) * dx + table[i, 3, col]
