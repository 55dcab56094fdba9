"""The real-time loop's policy on a simulated clock, without ROS (runtime/pacer.py)."""

import numpy as np

from compressor_vib_ros.runtime.pacer import ModelClock, Pacer, PacerSettings
from compressor_vib_ros.runtime.release import Batch

RATE = 20_000.0  # internal rate [Hz]
DEC = 10  # one message every 10 steps (2 kHz)
STEP_NS = 50_000


class FakePlant:
    """Steps at RATE; every DEC-th step makes one message whose payload is its stamp."""

    def __init__(self, t0_ns: int):
        self.t0_ns, self.step = t0_ns, 0

    def computed_ns(self) -> int:
        return self.t0_ns + self.step * STEP_NS

    def advance(self, n: int) -> list[Batch]:
        first = -(-(self.step + 1) // DEC) * DEC
        steps = np.arange(first, self.step + n + 1, DEC)
        self.step += n
        stamps = self.t0_ns + steps * STEP_NS
        return [Batch('imu', 'x/msg/Y', stamps, [str(s).encode() for s in stamps])]


def wake(pacer: Pacer, plant: FakePlant, clock_ns: int) -> tuple[int, list[int]]:
    """One wake-up as the node does it: release, plan, compute, release; (due, released stamps)."""
    due = pacer.due_ns(plant.t0_ns + clock_ns)
    out = pacer.release(due)
    plan = pacer.plan(due, plant.computed_ns())
    if plan.steps:
        pacer.push(plant.advance(plan.steps))
        out += pacer.release(due)
    return due, [int(p) for b in out for p in b.payloads]


def test_the_model_stays_two_wake_ups_to_one_block_ahead_and_releases_on_time():
    """After every wake-up the computed model leads the due stamp by two loop periods to that
    plus one block (and a step), every message released was due no more than one loop period
    before, none early, all in order and none lost.
    """
    settings = PacerSettings()
    loop, block = round(settings.loop_period * 1e9), round(settings.block_period * 1e9)
    pacer, plant = Pacer(settings, RATE), FakePlant(t0_ns=1_700_000_000_000_000_000)
    released, leads, clock = [], [], 0
    for _ in range(1500):  # 3 s of model time
        clock += loop
        due, stamps = wake(pacer, plant, clock)
        assert all(due - loop < s <= due for s in stamps), (due, stamps[:3])
        released += stamps
        leads.append(plant.computed_ns() - due)
    assert 2 * loop <= min(leads) and max(leads) <= 2 * loop + block + STEP_NS, (
        min(leads),
        max(leads),
    )
    assert pacer.overruns == 0 and pacer.behind_ns == 0
    assert np.all(np.diff(released) == DEC * STEP_NS) and len(released) >= 3 * 2000


def test_a_backlog_beyond_max_catch_up_is_skipped_and_the_stamps_stay_gap_free():
    """A 2 s stall (more than max_catch_up = 0.5 s): one overrun, the backlog's whole steps given
    up (behind_ns), the next wake-up computes one lead's worth again, and the released stamps
    continue gap-free instead of bunching 2 s of messages into one wake-up.
    """
    settings = PacerSettings()
    loop = round(settings.loop_period * 1e9)
    pacer, plant = Pacer(settings, RATE), FakePlant(t0_ns=0)
    released, clock = [], 0
    for _ in range(50):
        clock += loop
        released += wake(pacer, plant, clock)[1]
    computed = plant.computed_ns()
    clock += 2_000_000_000
    due, stamps = wake(pacer, plant, clock)
    released += stamps
    assert pacer.overruns == 1
    assert pacer.behind_ns == pacer.skipped_steps * STEP_NS
    assert (
        clock - computed
    ) - pacer.behind_ns < STEP_NS  # all of the lag but a fraction of a step
    assert plant.computed_ns() - due <= 2 * loop + round(settings.block_period * 1e9) + STEP_NS
    for _ in range(50):
        clock += loop
        released += wake(pacer, plant, clock)[1]
    assert pacer.overruns == 1
    assert np.all(np.diff(released) == DEC * STEP_NS)


def test_the_release_lag_is_the_worst_delay_since_it_was_last_taken():
    pacer = Pacer(PacerSettings(), RATE)
    pacer.push([Batch('a', 'x/msg/Y', np.array([100, 200, 300]), [b'1', b'2', b'3'])])
    assert [p for b in pacer.release(250) for p in b.payloads] == [b'1', b'2']
    assert pacer.take_release_lag() == 150 and pacer.take_release_lag() == 0


def test_the_model_clock_changes_rate_without_a_jump():
    now = [1_000]
    clock = ModelClock(now=lambda: now[0])
    now[0] += 2_000_000
    assert clock.read() == 2_000_000
    clock.set_rate(4.0)
    assert clock.read() == 2_000_000  # continues from where it was
    now[0] += 1_000_000
    assert clock.read() == 6_000_000  # then runs 4x
