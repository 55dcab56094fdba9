"""Each fault's physical model shows its expected vibration signature."""
import math

import numpy as np
import pytest
from conftest import replace

from compressor_vib_ros.model import faults, harmonic, modal, params, suspension
from compressor_vib_ros.model.schema import ConfigError


def with_fault(comp, **kw):
    return replace(comp, faults=(params.Fault(**kw),))


def rigid_modes(comp):
    st = suspension.assemble(faults.effective(comp))
    return np.array([m.frequency_hz for m in modal.natural_modes(suspension.rigid_base(st))])


def housing_1x(comp, constant_speed=False):
    c = faults.effective(comp)
    st = suspension.assemble(c)
    r = harmonic.harmonic_response(c, orders=2, structure=st, constant_speed=constant_speed, speed_hz=58.5)
    return np.abs(r.point(st.housing_point(c.sensors[0].position))), r


def test_weakened_spring_lowers_the_kit_modes(comp):
    healthy = rigid_modes(comp)
    weak = rigid_modes(with_fault(comp, kind='spring', index=1, factor=0.5))
    broken = rigid_modes(with_fault(comp, kind='spring', index=1, factor=0.0))
    assert np.all(weak < healthy) and np.all(broken < weak)
    # the vertical mode with 3 of 4 equal springs: sqrt(3/4) of healthy (other links are lateral-stiff)
    z = [m.dof for m in modal.natural_modes(suspension.rigid_base(suspension.assemble(comp)))].index('z')
    assert broken[z] / healthy[z] == pytest.approx(math.sqrt(0.75), rel=0.05)


def test_unbalance_adds_a_rotating_1x_force_and_leaves_2x(comp):
    """A counterweight 30 % light (constant speed): 1x force phasors change by dm r_cw w^2 in x and y."""
    faulty = with_fault(comp, kind='unbalance', counterweight_error=-0.3)
    (h0, r0), (h1, r1) = housing_1x(comp, True), housing_1x(faulty, True)
    m = comp.mechanism
    w = 2 * math.pi * r0.speed_hz
    extra = 0.3 * m.counterweight_mass * m.counterweight_radius * w * w
    np.testing.assert_allclose(np.abs(r1.loads[0, :2] - r0.loads[0, :2]), [extra, extra], rtol=1e-9)
    np.testing.assert_allclose(r1.loads[1], r0.loads[1], atol=1e-9)  # 2x untouched
    assert np.linalg.norm(h1[0]) > 1.2 * np.linalg.norm(h0[0])
    assert np.linalg.norm(housing_1x(faulty)[0][0]) > 1.2 * np.linalg.norm(housing_1x(comp)[0][0])  # full model too


def test_loose_foot_moves_the_housing_modes(comp):
    def housing_modes(c):
        return np.array([m.frequency_hz for m in modal.natural_modes(suspension.assemble(faults.effective(c)))
                         if m.body == 'housing'])
    assert np.all(housing_modes(with_fault(comp, kind='foot', index=0, factor=0.3)) <= housing_modes(comp) + 1e-9)


def test_worn_bearing_slows_the_shaft(comp):
    healthy = harmonic.periodic_orbit(comp, 60.0).mean_speed
    worn = harmonic.periodic_orbit(faults.effective(with_fault(comp, kind='bearing', factor=3.0)), 60.0).mean_speed
    assert worn < healthy - 2 * math.pi * 0.2


def test_tube_contact_raises_the_housing_response(comp):
    h0, _ = housing_1x(comp)
    h1, _ = housing_1x(with_fault(comp, kind='tube_contact', stiffness=2e5))
    assert np.linalg.norm(h1[0]) > 2 * np.linalg.norm(h0[0])


def test_fault_on_a_missing_spring_is_a_config_error(comp):
    raw, _, _ = params.load_raw()
    raw['faults'] = [{'kind': 'spring', 'index': 7}]
    with pytest.raises(ConfigError, match=r'faults\[0\].index: spring 7 does not exist'):
        params.from_mapping(raw)


def test_shipped_fault_scenarios_validate():
    from compressor_vib_ros.scenario import load_scenario
    from compressor_vib_ros.simulate import SCENARIO_DIR
    raw, _, _ = params.load_raw()
    paths = sorted(SCENARIO_DIR.glob('fault_*.yaml'))
    assert len(paths) == 6
    for path in paths:
        sc = load_scenario(path, raw)
        (fault_event,) = [e for e in sc.events if e.kind == 'set']
        assert fault_event.at == 8.0 and '__line__' not in str(fault_event.value)


def test_discharge_valve_leak_changes_the_gas_torque_pulsation(comp):
    """A leaking discharge valve (appearing while running) lets gas back during expansion: the load
    rises, the shaft slows and the gas-torque pulsation (speed ripple) grows."""
    from compressor_vib_ros.model.plant import Plant

    def steady(fault):
        p = Plant(comp)
        p.motor_on = True
        p.advance(3 * 20000)
        if fault:
            p.set_compressor(with_fault(comp, kind='valve_leak', valve='discharge', leak_time=0.1))
        p.advance(2 * 20000)
        w = p.advance(20000).block.shaft[:, 1]
        return w.mean(), w.std()
    (w0, ripple0), (w1, ripple1) = steady(False), steady(True)
    assert w1 < w0 - 2 * math.pi * 0.5
    assert ripple1 > 1.2 * ripple0
