"""Shaft equation of motion (paper section 3.2, eq. 10) and its RK4 step.

    J(beta) alpha + (dJ/dbeta / 2) w^2 + (c_b + C_p k1^2) w = T_m(w) + k1 F_p

``J`` is the generalised inertia of rotor, shaft, crank pin, counterweight, rod and piston
(:func:`kinematics.generalised_inertia`); for the piston alone it reduces to the paper's
``I_R + M_p k1^2`` and ``M_p k1 k2``. Viscous piston friction enters as the torque
``C_p k1^2 w`` (the paper's ``C_p k1 w`` is dimensionally a force, GUIDE.md section 1);
``c_b`` is the bearings' viscous friction. Dry (boundary-lubrication) friction adds
``T_c tanh(w / w_c)`` to the load: negligible in the hydrodynamic regime's *shape* (a nearly
constant torque at speed), but what brings a rocking shaft to rest after a stop.

Two evaluations of the same equation live here:

* :func:`angular_acceleration` -- closed forms with the ideal cycle ``P(beta)`` of eq. 11-15;
  used for the periodic steady state (forward rotation only).
* :func:`table_acceleration` / :func:`rk4_step` -- the time-domain kernel's version: crank-angle
  tables (:mod:`crank_tables`) and a *trapped-gas* pressure ``P = clip(C V^-n, P_S, P_D)``
  whose polytropic constant C is reset whenever a valve would open
  (:func:`update_trapped_gas`). In forward rotation this is exactly the ideal cycle; unlike a
  function of beta alone it stays passive when the shaft rocks back after a stop.
"""
from __future__ import annotations

import math

from ._jit import kernel

from . import crank_tables as tab
from .gas_cycle import ENABLED, PD, PS, gas_force
from .kinematics import C_BEAR, C_PIST, T_DRY, W_DRY, generalised_inertia, slider_crank
from .motor import motor_torque


@kernel
def dry_friction(w, p):
    """Boundary-lubrication friction torque T_c tanh(w / w_c) [N m]."""
    return p[T_DRY] * math.tanh(w / p[W_DRY])


@kernel
def load_torque(beta, w, p, g):
    """Torque the shaft must overcome at (beta, w), motor excluded [N m]: inertia, friction, gas."""
    _, k1, _ = slider_crank(beta, p)
    _, hdj = generalised_inertia(beta, p)
    return (hdj * w * w + (p[C_BEAR] + p[C_PIST] * k1 * k1) * w + dry_friction(w, p)
            - k1 * gas_force(beta, p, g))


@kernel
def angular_acceleration(beta, w, line_hz, on, p, g, m):
    """alpha = d2beta/dt2 [rad/s^2] from eq. 10 with the ideal cycle (closed forms)."""
    j, _ = generalised_inertia(beta, p)
    return (motor_torque(w, line_hz, on, m) - load_torque(beta, w, p, g)) / j


@kernel
def table_acceleration(beta, w, gas_c, line_hz, on, table, p, g, m):
    """alpha [rad/s^2] from eq. 10 with tabulated coefficients and trapped-gas constant ``gas_c``."""
    i, dx = tab.locate(beta, table)
    torque = motor_torque(w, line_hz, on, m)
    torque -= tab.value(table, i, dx, tab.HDJ) * w * w + tab.value(table, i, dx, tab.FRICTION) * w
    torque -= dry_friction(w, p)
    if g[ENABLED] != 0.0:
        pressure = min(max(gas_c * tab.value(table, i, dx, tab.V_NEG_N), g[PS]), g[PD])
        torque += tab.value(table, i, dx, tab.GAS_LEVER) * (pressure - g[PS])
    return torque / tab.value(table, i, dx, tab.J)


@kernel
def _clip_gas(gas_c, beta, table, g):
    i, dx = tab.locate(beta, table)
    vn = tab.value(table, i, dx, tab.V_POS_N)
    return min(max(gas_c, g[PS] * vn), g[PD] * vn)


@kernel
def update_trapped_gas(gas_c, beta0, beta1, table, g):
    """Polytropic constant C = P V^n after a step from beta0 to beta1 (valves open at P_S, P_D).

    A dead centre crossed inside the step (V extreme) is applied first, so the expansion after
    top dead centre starts exactly from ``P_D V_c^n`` (eq. 14).
    """
    k0, k1 = math.floor(beta0 / math.pi), math.floor(beta1 / math.pi)
    if k0 != k1:
        gas_c = _clip_gas(gas_c, math.pi * max(k0, k1), table, g)
    return _clip_gas(gas_c, beta1, table, g)


@kernel
def rk4_step(beta, w, alpha0, gas_c, h, line_hz, on, table, p, g, m):
    """One classical RK4 step of (beta, w) over ``h`` [s]; ``alpha0`` is the slope at the start.

    The trapped-gas constant is held over the step. Returns (beta, w, alpha) at the end of the
    step, alpha being the next step's first slope.
    """
    k2b = w + 0.5 * h * alpha0
    k2w = table_acceleration(beta + 0.5 * h * w, k2b, gas_c, line_hz, on, table, p, g, m)
    k3b = w + 0.5 * h * k2w
    k3w = table_acceleration(beta + 0.5 * h * k2b, k3b, gas_c, line_hz, on, table, p, g, m)
    k4b = w + h * k3w
    k4w = table_acceleration(beta + h * k3b, k4b, gas_c, line_hz, on, table, p, g, m)
    beta1 = beta + h / 6.0 * (w + 2.0 * k2b + 2.0 * k3b + k4b)
    w1 = w + h / 6.0 * (alpha0 + 2.0 * k2w + 2.0 * k3w + k4w)
    return beta1, w1
