"""Gas cycle (eq. 11-15), trapped-gas valve model and motor curves (eq. 16) vs closed forms."""

import math

import numpy as np
import pytest
from conftest import replace

from compressor_vib_ros.model import crank_tables, gas_cycle, kinematics, motor, shaft


@pytest.fixture(scope='module')
def packed(comp):
    p, g = kinematics.pack(comp.mechanism), gas_cycle.pack(comp.gas)
    return p, g, crank_tables.build(p, g)


def volume(beta, p):
    return p[kinematics.VC] + p[kinematics.AREA] * kinematics.slider_crank(beta, p)[0]


def test_pressure_at_dead_centres_and_on_the_polytropes(comp, packed):
    p, g, _ = packed
    ps, pd, n = comp.gas.suction_pressure, comp.gas.discharge_pressure, comp.gas.polytropic_index
    assert gas_cycle.cylinder_pressure(0.0, p, g) == pytest.approx(pd)
    assert gas_cycle.cylinder_pressure(math.pi, p, g) == pytest.approx(ps)
    v_bdc = volume(math.pi, p)
    beta = 1.2 * math.pi  # early compression: still on C_S / V^n
    assert gas_cycle.cylinder_pressure(beta, p, g) == pytest.approx(
        ps * (v_bdc / volume(beta, p)) ** n
    )
    beta = 0.05 * math.pi  # early expansion: on C_D / V^n
    assert gas_cycle.cylinder_pressure(beta, p, g) == pytest.approx(
        pd * (volume(0, p) / volume(beta, p)) ** n
    )


def test_indicated_work_matches_the_polytropic_cycle_formula(comp, packed):
    """-int k1 F_p dbeta over a revolution == n/(n-1) P_S (V_A - V_D) ((P_D/P_S)^((n-1)/n) - 1)."""
    p, g, _ = packed
    ps, pd, n = comp.gas.suction_pressure, comp.gas.discharge_pressure, comp.gas.polytropic_index
    betas = np.linspace(0, 2 * math.pi, 200001)
    torque = np.array(
        [kinematics.slider_crank(b, p)[1] * gas_cycle.gas_force(b, p, g) for b in betas]
    )
    work = -np.trapezoid(torque, betas)
    v_a, v_d = volume(math.pi, p), volume(0.0, p) * (pd / ps) ** (1 / n)
    expected = n / (n - 1) * ps * (v_a - v_d) * ((pd / ps) ** ((n - 1) / n) - 1)
    assert work == pytest.approx(expected, rel=1e-5)


def test_trapped_gas_reproduces_the_ideal_cycle_in_forward_rotation(comp, packed):
    p, g, table = packed
    h = 2 * math.pi * 58.5 / 20000
    c = g[gas_cycle.PS] * volume(0.3, p) ** g[gas_cycle.N_POLY]  # start in expansion at P_S
    worst = 0.0
    for k in range(1, 3 * 342):
        b0, b1 = 0.3 + (k - 1) * h, 0.3 + k * h
        c = shaft.update_trapped_gas(c, b0, b1, 1.0 / 20000, table, g)
        if k > 342:  # after one revolution the valves have set the state
            i, dx = crank_tables.locate(b1, table)
            trapped = min(
                max(c * crank_tables.value(table, i, dx, crank_tables.V_NEG_N), g[0]), g[1]
            )
            worst = max(worst, abs(trapped - gas_cycle.cylinder_pressure(b1, p, g)) / g[1])
    assert worst < 1e-6


def test_tables_match_closed_forms(comp, packed):
    p, g, table = packed
    betas = np.random.default_rng(1).uniform(-20, 40, 200)
    exact = crank_tables.columns(betas % (2 * math.pi), p, g)
    for b, row in zip(betas, exact):
        i, dx = crank_tables.locate(b, table)
        got = np.array(
            [crank_tables.value(table, i, dx, c) for c in range(crank_tables.N_COLUMNS)]
        )
        scale = np.abs(exact).max(axis=0)
        assert np.all(np.abs(got - row) <= 1e-9 * scale)


def test_paper_line_through_rated_and_synchronous_points_and_capped(comp):
    mot = replace(comp.motor, model='paper_line', torque_cap_ratio=2.5)
    m = motor.pack(mot)
    w_s, w_e = 2 * math.pi * 60, 2 * math.pi * 58.5
    assert motor.motor_torque(w_e, 60.0, True, m) == pytest.approx(mot.rated_torque)
    assert motor.motor_torque(w_s, 60.0, True, m) == pytest.approx(0.0, abs=1e-12)
    assert motor.motor_torque(0.0, 60.0, True, m) == pytest.approx(2.5 * mot.rated_torque)
    assert motor.motor_torque(w_e, 60.0, False, m) == 0.0
    # synchronous speed follows the line frequency: zero torque at 2 pi 50 rad/s on a 50 Hz line
    assert motor.motor_torque(2 * math.pi * 50, 50.0, True, m) == pytest.approx(0.0, abs=1e-12)


def test_kloss_curve_meets_rated_breakdown_and_starting_torques(comp):
    mot = comp.motor
    m = motor.pack(mot)
    w_s = 2 * math.pi * 60
    speeds = np.linspace(0, w_s, 20001)
    torques = np.array([motor.motor_torque(w, 60.0, True, m) for w in speeds])
    assert motor.motor_torque(2 * math.pi * 58.5, 60.0, True, m) == pytest.approx(
        mot.rated_torque, rel=1e-9
    )
    assert torques.max() == pytest.approx(mot.breakdown_torque_ratio * mot.rated_torque, rel=1e-6)
    assert torques[0] == pytest.approx(mot.starting_torque_ratio * mot.rated_torque, rel=1e-9)
    assert torques[-1] == pytest.approx(0.0, abs=1e-12)


def test_kloss_without_a_physical_solution_is_refused():
    with pytest.raises(ValueError, match='no physical Kloss curve'):
        motor.kloss_fit(0.025, 2.0, 1.5)
