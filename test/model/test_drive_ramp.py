"""The drive frequency as a per-step input of the kernel: a ramp in the kernel, block splits,
the same ramp given step by step, and where the ramp goes (issue 14).
"""

import math

import numpy as np
import pytest

from compressor_vib_ros.model import integrator, line, params
from compressor_vib_ros.model.plant import Plant

START, RAMP, END = (
    4000,
    10000,
    16000,
)  # steps: motor on at 0, ramp 60 -> 90 Hz from START, RAMP long


@pytest.fixture(scope='module')
def comp():
    return params.load_compressor()


def make_sim(comp):
    sim = integrator.Simulator(
        comp,
        fast_outputs=integrator.Simulator(comp).point_outputs(comp.sensors[0].position),
        seed=2,
    )
    sim.motor_on = True
    return sim


def ramped(comp, sizes):
    """The 60 -> 90 Hz ramp started at step START, stepped in blocks of ``sizes`` after it."""
    sim = make_sim(comp)
    sim.step(START)
    sim.ramp_line(90.0, RAMP * sim.h)
    blocks = [sim.step(n) for n in sizes]
    return sim, np.concatenate([b.shaft for b in blocks]), np.concatenate([b.fast for b in blocks])


def test_ramp_blocks_of_any_size_match_one_long_run(comp):
    total = END - START
    _, shaft1, fast1 = ramped(comp, [total])
    cuts = [1, 2, 511, 512, 513, 4096, RAMP - 1, RAMP, RAMP + 1, total]
    _, shaft2, fast2 = ramped(comp, np.diff([0] + cuts).tolist())
    assert np.array_equal(shaft1, shaft2) and np.array_equal(fast1, fast2)


def test_ramp_goes_linearly_to_its_end_and_holds_there(comp):
    sim = make_sim(comp)
    sim.ramp_line(90.0, RAMP * sim.h)
    values = []
    for n in (1, RAMP // 2 - 1, RAMP // 2, 1, 5000):
        sim.step(n)
        values.append(sim.line_frequency)
    assert values[0] == pytest.approx(60.0 + 30.0 / RAMP, rel=1e-12)
    assert values[1] == pytest.approx(75.0, rel=1e-12)
    assert values[2] == values[3] == values[4] == 90.0  # reached exactly, then held
    w_sync = 2.0 * math.pi * 90.0 * 2.0 / comp.motor.poles
    assert 0.9 * w_sync < sim.state.w < w_sync  # the shaft followed the synchronous speed up


def step_by_step(comp, steps):
    """The same ramp given as per-step inputs: before every step, a one-step ramp from where the
    kernel's ramp is to where it will be a step later (re-anchored at every step).
    """
    sim = make_sim(comp)
    sim.step(START)
    per_step = 30.0 / RAMP
    shaft, fast = [], []
    for k in range(steps):
        sim.ramp_line(line.ramp_value(60.0, per_step, 90.0, float(k + 1)), sim.h)
        b = sim.step(1)
        shaft.append(b.shaft)
        fast.append(b.fast)
    return sim, np.concatenate(shaft), np.concatenate(fast)


def test_kernel_ramp_equals_the_ramp_as_per_step_inputs(comp):
    """Not the identical computation: re-anchored per step, the midpoint frequency
    ``f_k + slope / 2`` differs from the kernel's ``f_0 + (k + 1/2) slope`` by rounding, a few
    ulp of f (~1e-14 Hz; in this run the two came out identical). Through the stable shaft such
    differences would move w by ~1e-13 rad/s; the tolerances allow 1000x that, and the ramp
    itself moves w by ~19 rad/s over these steps.
    """
    steps = 3000
    sim_k, shaft_k, fast_k = ramped(comp, [steps])
    sim_s, shaft_s, fast_s = step_by_step(comp, steps)
    assert abs(sim_k.line_frequency - sim_s.line_frequency) <= 4 * np.spacing(90.0)
    np.testing.assert_allclose(shaft_s[:, 1], shaft_k[:, 1], rtol=0, atol=1e-10)
    scale = np.abs(fast_k).max(axis=0)
    assert np.all(np.abs(fast_s - fast_k) <= 1e-9 * scale)
    const = make_sim(comp)
    const.step(START)
    effect = np.abs(const.step(steps).shaft[:, 1] - shaft_k[:, 1]).max()
    assert effect > 1e-4  # the ramp matters at this scale: the comparison above can fail


def test_ramp_input_is_checked(comp):
    sim = make_sim(comp)
    with pytest.raises(ValueError, match='duration'):
        sim.ramp_line(90.0, -1.0)
    sim.ramp_line(70.0, 0.0)  # a step
    assert sim.line_frequency == 70.0


#: (global step, Hz) of a setpoint stream: adjacent steps, a grid step of the slow physics
#: (200 steps at the defaults), values after a ramp had started
CHANGES = [(4100, 61.5), (4101, 58.25), (4400, 59.0), (4401, 62.0), (5000, 57.5), (5333, 60.5)]


def drive_plant(comp, one_call: bool, changes=CHANGES):
    """Motor on, a ramp from step 4000, then ``changes``: in one ``Plant.integrate`` call or in
    calls ending at each value's step with ``sim.line_frequency`` set between them.
    """
    comp = params.replace(
        comp,
        circuit=params.replace(comp.circuit, enabled=True, equalisation_time=5.0),
        protector=params.replace(comp.protector, enabled=True, trip_time=3.0, reset_time=10.0),
    )
    plant = Plant(comp, seed=4)
    plant.motor_on = True
    blocks = [plant.integrate(START)]
    plant.sim.ramp_line(90.0, RAMP * plant.sim.h)
    blocks.append(plant.integrate(100))
    end = 6000
    if one_call:
        blocks.append(plant.integrate(end - plant.step, changes))
    else:
        for step, hz in changes:
            blocks.append(plant.integrate(step - plant.step))
            plant.sim.line_frequency = hz
        blocks.append(plant.integrate(end - plant.step))
    blocks.append(plant.integrate(700))
    return plant, integrator.Block.concatenate(blocks)


def test_drive_changes_in_one_call_are_the_calls_between_them(comp):
    """The kernel restarts the slope and the kit load at each change as a call starting there
    does: the identical computation, so bit for bit (stamps, shaft, outputs, states, state).
    """
    one, a = drive_plant(comp, True)
    split, b = drive_plant(comp, False)
    for name in ('index', 'shaft', 'fast', 'state_index', 'states'):
        assert getattr(a, name).tobytes() == getattr(b, name).tobytes(), name
    assert one.sim.drive == split.sim.drive and one.sim.line_frequency == 60.5
    assert one.sim.state.zt.tobytes() == split.sim.state.zt.tobytes()
    assert one.circuit_state == split.circuit_state
    _, ramp_only = drive_plant(comp, True, [])  # the values matter: the comparison can fail
    assert np.abs(ramp_only.shaft[:, 1] - a.shaft[:, 1]).max() > 1e-3


def test_drive_changes_are_checked(comp):
    sim = make_sim(comp)
    for bad in ([(0, 60.0)], [(5, 60.0), (5, 61.0)], [(10, 60.0)], [(3, math.nan)], [(3, 0.0)]):
        with pytest.raises(ValueError, match='drive changes'):
            sim.step(10, bad)
    plant = Plant(comp, seed=0)
    with pytest.raises(ValueError, match=r'drive changes must lie in steps \[0, 10\)'):
        plant.integrate(10, [(10, 60.0)])
