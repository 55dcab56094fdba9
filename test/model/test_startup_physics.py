"""Pressure equalisation, stall against an unequalised pressure difference, overload protector."""

import math

import numpy as np
import pytest
from conftest import replace

from compressor_vib_ros.model.circuit import CircuitState, ProtectorState
from compressor_vib_ros.model.plant import Plant


@pytest.fixture()
def plant(comp):
    c = replace(
        comp,
        circuit=replace(comp.circuit, enabled=True, equalisation_time=5.0),
        protector=replace(comp.protector, enabled=True, trip_time=3.0, reset_time=10.0),
    )
    return Plant(c)


def run(plant, seconds):
    return plant.advance(int(round(seconds * 20000))).block


def mean_speed_hz(block, last=2000):
    return block.shaft[-last:, 1].mean() / (2 * math.pi)


def test_pressures_relax_exponentially(comp):
    c = replace(comp.circuit, enabled=True, equalisation_time=10.0)
    st = CircuitState.initial(c, comp.gas)
    for _ in range(1000):  # 10 s in 10 ms steps, stopped
        st.advance(c, comp.gas, running=False, dt=0.01)
    expected = c.equalised_pressure + (
        comp.gas.discharge_pressure - c.equalised_pressure
    ) * math.exp(-1.0)
    assert st.discharge == pytest.approx(expected, rel=1e-9)


def test_protector_trips_after_the_locked_rotor_time_and_resets(comp):
    prot = replace(comp.protector, enabled=True, trip_time=3.0, reset_time=10.0)
    st, t = ProtectorState(), 0.0
    while not st.is_open(t):
        st.advance(prot, stalled=True, t=t, dt=0.01)
        t += 0.01
    assert t == pytest.approx(3.0, abs=0.011)
    assert st.is_open(t + 9.9) and not st.is_open(t + 10.1)


def test_restart_too_soon_stalls_and_trips_but_after_equalisation_runs(plant):
    plant.motor_on = True
    assert mean_speed_hz(run(plant, 4.0)) == pytest.approx(58.5, abs=0.3)
    plant.motor_on = False
    run(plant, 1.0)
    plant.motor_on = True  # ~1.2 MPa still across the valves
    stalled = run(plant, 2.0)
    assert abs(mean_speed_hz(stalled)) < 0.5 and plant.stalled
    run(plant, 1.5)
    assert plant.tripped and not plant.sim.motor_on  # protector open after 3 s locked
    plant.motor_on = False
    run(plant, 30.0)  # six equalisation time constants
    suction, discharge = plant.sim.pressures
    assert discharge - suction < 0.01 * (
        plant.comp.gas.discharge_pressure - plant.comp.gas.suction_pressure
    )
    plant.motor_on = True
    assert mean_speed_hz(run(plant, 4.0)) > 55.0 and not plant.tripped


def test_slow_grid_keeps_results_independent_of_block_sizes(comp):
    c = replace(
        comp,
        circuit=replace(comp.circuit, enabled=True),
        protector=replace(comp.protector, enabled=True),
    )
    a, b = Plant(c), Plant(c)
    a.motor_on = b.motor_on = True
    xa = np.vstack([a.advance(n).block.shaft for n in (3333, 777, 5890)])
    xb = np.vstack([b.advance(n).block.shaft for n in (100, 9900)])
    assert np.array_equal(xa, xb)
