"""Slider-crank kinematics and mechanism loads vs closed forms and finite differences."""

import math

import numpy as np
import pytest
from conftest import replace

from compressor_vib_ros.model import harmonic, kinematics

W = 2 * math.pi * 58.5


def pure_slider_crank(comp, counterweight_fraction=0.0):
    """Piston only (plus a counterweight balancing a fraction b of it), mechanism
    at the kit CoM.
    """
    m = comp.mechanism
    r, mp = m.crank_radius, m.piston_mass
    return (
        replace(
            m,
            rod_mass=0.0,
            rod_inertia=0.0,
            crank_pin_mass=0.0,
            crank_axis=(0.0, 0.0, 0.0),
            crank_plane_height=0.0,
            counterweight_height=0.0,
            counterweight_radius=r,
            counterweight_mass=counterweight_fraction * mp,
        ),
        mp,
        r,
        m.lam,
    )


def test_k1_k2_are_derivatives_of_piston_travel(comp):
    p = kinematics.pack(comp.mechanism)
    h = 1e-5
    for beta in np.linspace(0.1, 6.2, 17):
        s0, k1, k2 = kinematics.slider_crank(beta, p)
        sp, k1p, _ = kinematics.slider_crank(beta + h, p)
        sm, k1m, _ = kinematics.slider_crank(beta - h, p)
        assert k1 == pytest.approx((sp - sm) / (2 * h), rel=1e-7, abs=1e-12)
        assert k2 == pytest.approx((k1p - k1m) / (2 * h), rel=1e-7, abs=1e-12)


def test_piston_travel_spans_the_stroke(comp):
    p = kinematics.pack(comp.mechanism)
    assert kinematics.slider_crank(0.0, p)[0] == pytest.approx(0.0, abs=1e-15)
    assert kinematics.slider_crank(math.pi, p)[0] == pytest.approx(2 * comp.mechanism.crank_radius)


@pytest.mark.parametrize('b', [0.0, 0.4, 1.0])
def test_shaking_force_of_a_pure_slider_crank_matches_closed_forms(comp, b):
    mech, mp, r, lam = pure_slider_crank(comp, b)
    loads = harmonic.load_harmonics(
        replace(comp, mechanism=mech), harmonic.constant_speed_orbit(W), 4
    )
    f0 = mp * r * W**2
    assert abs(loads[0, 0]) == pytest.approx((1 - b) * f0, rel=1e-9, abs=1e-9 * f0)
    assert abs(loads[0, 1]) == pytest.approx(b * f0, rel=1e-9, abs=1e-9 * f0)
    # second order: lam (1 + lam^2/4 + 15 lam^4/128) M_p r w^2
    # (Fourier series of sqrt(1 - lam^2 sin^2))
    assert abs(loads[1, 0]) == pytest.approx(
        lam * (1 + lam**2 / 4 + 15 * lam**4 / 128) * f0, rel=1e-5
    )
    assert abs(loads[1, 1]) < 1e-9 * f0 and abs(loads[2, 0]) < 1e-9 * f0  # no 2x transverse, no 3x
    assert np.abs(loads[:, 2]).max() < 1e-12  # nothing vertical


def test_loads_are_minus_momentum_rate_by_finite_differences(comp):
    """A(beta) w^2 + B(beta) alpha == -d/dt of momentum and angular momentum (numerical)."""
    p = kinematics.pack(comp.mechanism)
    m = comp.mechanism
    w, alpha, beta, dt = 300.0, 2.0e3, 0.7, 1e-6

    def momenta(t):
        b = beta + w * t + 0.5 * alpha * t * t
        bd = w + alpha * t
        lin, ang = np.zeros(3), np.zeros(3)
        for mass, (pos, d1, _) in kinematics._bodies(b, p):
            v = np.array(d1) * bd
            lin += mass * v
            ang += mass * np.cross(pos, v)
        dphi, _ = kinematics.rod_angle_coefficients(b, p)
        ang[2] += (m.rod_inertia * dphi + m.rotor_inertia) * bd
        return np.concatenate([lin, ang])

    rate = (momenta(dt) - momenta(-dt)) / (2 * dt)
    a, bb = np.zeros(6), np.zeros(6)
    kinematics.load_coefficients(beta, p, a, bb)
    np.testing.assert_allclose(a * w * w + bb * alpha, -rate, rtol=1e-6, atol=1e-8)


def test_generalised_inertia_is_twice_kinetic_energy_per_speed_squared(comp):
    """J = 2 T / w^2 summed over bodies, and dJ/dbeta / 2 by central differences."""
    p = kinematics.pack(comp.mechanism)
    m = comp.mechanism
    beta, h = 1.3, 1e-6
    j, hdj = kinematics.generalised_inertia(beta, p)
    ke = sum(mass * np.dot(d1, d1) for mass, (_, d1, _) in kinematics._bodies(beta, p))
    dphi, _ = kinematics.rod_angle_coefficients(beta, p)
    assert j == pytest.approx(ke + m.rod_inertia * dphi**2 + m.rotor_inertia, rel=1e-12)
    jp, _ = kinematics.generalised_inertia(beta + h, p)
    jm, _ = kinematics.generalised_inertia(beta - h, p)
    assert hdj == pytest.approx((jp - jm) / (4 * h), rel=1e-6)


def test_paper_piston_only_shaft_inertia(comp):
    """With only the piston moving, J = I_R + M_p k1^2 and dJ/2 = M_p k1 k2 (paper eq. 10)."""
    mech, mp, _, _ = pure_slider_crank(comp, 0.0)
    p = kinematics.pack(mech)
    for beta in (0.3, 2.0, 4.4):
        _, k1, k2 = kinematics.slider_crank(beta, p)
        j, hdj = kinematics.generalised_inertia(beta, p)
        assert j == pytest.approx(mech.rotor_inertia + mp * k1**2, rel=1e-12)
        assert hdj == pytest.approx(mp * k1 * k2, rel=1e-12, abs=1e-15)
