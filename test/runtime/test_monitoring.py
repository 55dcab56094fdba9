"""The period summary behind /diagnostics and the status line (runtime/monitoring.py)."""

import math

import numpy as np

from compressor_vib_ros.model.plant import Plant
from compressor_vib_ros.runtime.monitoring import Monitor, MonitorSettings


def test_speed_is_the_period_mean_with_its_ripple_beside_it(comp):
    """At a steady 58.5 Hz the instantaneous speed swings by more than a hertz over a turn (gas
    torque); the summary's ``speed_hz`` is the mean over the period and ``speed_ripple_hz`` the
    swing, as the shaft record of the same blocks gives them. The monitor's window starts and
    ends a sample or two from the blocks' (sample 0 of a block precedes it): the means differ by
    at most ~2 samples / 2000 x the ~2 Hz swing = 2e-3 Hz.
    """
    plant = Plant(comp)
    plant.motor_on = True
    plant.advance(int(6.0 * plant.rate))
    monitor = Monitor(plant, MonitorSettings(diagnostics_period=1.0))
    steps = []
    while True:
        pb = plant.advance(int(0.1 * plant.rate))
        steps.append(pb.block.shaft[:, 1] / (2 * math.pi))
        if monitor.push(pb).diagnostics:
            break
    summary = monitor.close_period()
    recorded = np.concatenate(steps)
    assert abs(summary['speed_hz'] - recorded.mean()) < 4e-3
    assert summary['speed_ripple_hz'] > 0.5
    assert abs(summary['speed_ripple_hz'] - np.ptp(recorded)) < 0.01 * np.ptp(recorded)
    assert abs(summary['speed_hz'] - comp.motor.rated_speed) < 0.05


def test_the_last_summary_is_of_a_whole_period(comp):
    """After a period closes, ``last_summary`` keeps its RMS while the next period fills: the
    status line reports the same window as the last /diagnostics message.
    """
    plant = Plant(comp)
    plant.motor_on = True
    monitor = Monitor(plant, MonitorSettings(diagnostics_period=0.5))
    while not monitor.push(plant.advance(int(0.05 * plant.rate))).diagnostics:
        pass
    closed = monitor.close_period()
    monitor.push(plant.advance(int(0.05 * plant.rate)))
    assert monitor.last_summary == closed
    assert monitor.summary()['rms_x_ms2'] != closed['rms_x_ms2']
