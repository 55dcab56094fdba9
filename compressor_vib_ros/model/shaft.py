"""Shaft equation of motion (paper section 3.2, eq. 10) and its RK4 step.

    J(beta) alpha + (dJ/dbeta / 2) w^2 + (c_b + C_p k1^2) w = T_m(w) + k1 F_p(beta)

``J`` is the generalised inertia of rotor, shaft, crank pin, counterweight, rod and piston
(:func:`kinematics.generalised_inertia`); for the piston alone it reduces to the paper's
``I_R + M_p k1^2`` and ``M_p k1 k2``. Viscous piston friction enters as the torque
``C_p k1^2 w`` (the paper's ``C_p k1 w`` is dimensionally a force, GUIDE.md section 1);
``c_b`` is the bearings' viscous friction.
"""
from __future__ import annotations

from numba import njit

from .gas_cycle import gas_force
from .kinematics import C_BEAR, C_PIST, generalised_inertia, slider_crank
from .motor import motor_torque


@njit(cache=True)
def load_torque(beta, w, p, g):
    """Torque the shaft must overcome at (beta, w), motor excluded [N m]: inertia, friction, gas."""
    _, k1, _ = slider_crank(beta, p)
    _, hdj = generalised_inertia(beta, p)
    return hdj * w * w + (p[C_BEAR] + p[C_PIST] * k1 * k1) * w - k1 * gas_force(beta, p, g)


@njit(cache=True)
def angular_acceleration(beta, w, line_hz, on, p, g, m):
    """alpha = d2beta/dt2 [rad/s^2] from eq. 10."""
    j, _ = generalised_inertia(beta, p)
    return (motor_torque(w, line_hz, on, m) - load_torque(beta, w, p, g)) / j


@njit(cache=True)
def rk4_step(beta, w, alpha0, h, line_hz, on, p, g, m):
    """One classical RK4 step of (beta, w) over ``h`` [s]; ``alpha0`` is the slope at the start.

    Returns (beta, w, alpha) at the end of the step, alpha being the next step's first slope.
    """
    k1b, k1w = w, alpha0
    k2b = w + 0.5 * h * k1w
    k2w = angular_acceleration(beta + 0.5 * h * k1b, k2b, line_hz, on, p, g, m)
    k3b = w + 0.5 * h * k2w
    k3w = angular_acceleration(beta + 0.5 * h * k2b, k3b, line_hz, on, p, g, m)
    k4b = w + h * k3w
    k4w = angular_acceleration(beta + h * k3b, k4b, line_hz, on, p, g, m)
    beta1 = beta + h / 6.0 * (k1b + 2.0 * k2b + 2.0 * k3b + k4b)
    w1 = w + h / 6.0 * (k1w + 2.0 * k2w + 2.0 * k3w + k4w)
    return beta1, w1, angular_acceleration(beta1, w1, line_hz, on, p, g, m)
