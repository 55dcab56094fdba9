"""Same seed, same configuration, same command sequence -> identical samples."""

import numpy as np
from conftest import replace

from compressor_vib_ros.model import params
from compressor_vib_ros.model.plant import Plant

COMMANDS = [
    (0, 'motor', True),
    (3000, 'line', 50.0),
    (9000, 'motor', False),
    (9500, 'motor', True),
]


def drive(comp, seed, blocks):
    plant = Plant(comp, seed=seed)
    pending, out = list(COMMANDS), []
    for n in blocks:
        while pending and pending[0][0] <= plant.sim.state.step:
            _, what, value = pending.pop(0)
            if what == 'motor':
                plant.motor_on = value
            else:
                plant.sim.line_frequency = value
        pb = plant.advance(n)
        out.append((pb.sensors['housing_top'].data, pb.block.shaft, pb.block.states))
    return [np.vstack([o[i] for o in out]) for i in range(3)]


def test_same_seed_same_commands_identical_samples(comp):
    blocks = [3000, 6000, 500, 5500]
    a, b = drive(comp, 7, blocks), drive(comp, 7, blocks)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_block_sizes_do_not_change_the_samples(comp):
    a = drive(comp, 7, [3000, 6000, 500, 5500])
    b = drive(comp, 7, [1000] * 3 + [2000] * 3 + [500] + [1100] * 5)
    for x, y in zip(a, b):
        assert np.array_equal(x, y)


def test_another_seed_changes_only_the_sensor_noise(comp):
    a, b = drive(comp, 7, [3000, 6000, 500, 5500]), drive(comp, 8, [3000, 6000, 500, 5500])
    assert not np.array_equal(a[0], b[0])
    assert np.array_equal(a[1], b[1]) and np.array_equal(a[2], b[2])  # the physics is noise-free


def test_a_worn_bearing_noise_follows_the_seed_not_the_blocks(comp):
    """The bearing's random force is a function of (seed, step): blocks do not change
    it, the seed does.
    """
    worn = replace(comp, faults=(params.Fault(kind='bearing', noise_force=20.0),))
    a = drive(worn, 7, [3000, 6000, 500, 5500])
    b = drive(worn, 7, [1000] * 3 + [2000] * 3 + [500] + [1100] * 5)
    c = drive(worn, 8, [3000, 6000, 500, 5500])
    for x, y in zip(a, b):
        assert np.array_equal(x, y)
    assert not np.array_equal(a[2], c[2])  # the structure's motion changes with the seed
    assert np.array_equal(a[1], c[1])  # the radial force does not act on the shaft
