"""The release queue: computed-ahead messages go out exactly when their stamps come due."""

import numpy as np

from compressor_vib_ros.runtime import timebase
from compressor_vib_ros.runtime.release import Batch, ReleaseQueue


def batch(topic: str, stamps: list[int]) -> Batch:
    return Batch(
        topic,
        'x/msg/Y',
        np.array(stamps, dtype=np.int64),
        [f'{topic}@{s}'.encode() for s in stamps],
    )


def test_each_message_is_released_once_at_its_stamp_in_stamp_order_per_topic():
    q = ReleaseQueue()
    q.push([batch('imu', [0, 5, 10, 15]), batch('pose', [0, 20])])
    q.push([batch('imu', [20, 25])])
    assert len(q) == 8
    released = {}
    for now in range(-5, 40):  # one wake-up per ns step of the clock
        out, oldest = q.pop_due(now)
        for b in out:
            topic = b.topic
            for p in b.payloads:
                stamp = int(p.decode().split('@')[1])
                assert stamp == now  # a wake-up every ns: out at its stamp, never early or late
                released.setdefault(topic, []).append(stamp)
        if out:
            assert oldest == min(int(p.decode().split('@')[1]) for b in out for p in b.payloads)
        else:
            assert oldest is None
    assert released == {'imu': [0, 5, 10, 15, 20, 25], 'pose': [0, 20]}
    assert len(q) == 0


def test_a_late_wake_up_releases_the_backlog_and_reports_the_oldest():
    q = ReleaseQueue()
    q.push([batch('imu', [0, 5, 10]), batch('pose', [3, 30])])
    out, oldest = q.pop_due(12)
    assert [(b.topic, len(b.payloads)) for b in out] == [('imu', 3), ('pose', 1)] and oldest == 0
    assert out[0].stamps_ns.tolist() == [0, 5, 10] and out[0].msg_type == 'x/msg/Y'
    assert len(q) == 1
    assert q.pop_due(29) == ([], None)
    out, oldest = q.pop_due(30)
    assert [(b.topic, b.payloads) for b in out] == [('pose', [b'pose@30'])] and oldest == 30


def test_scalar_stamp_equals_the_array_stamps():
    """timebase.stamp_ns (Python scalars) gives stamps() (numpy) of the same index exactly: at
    rates that do not divide 1e9, at halves (round half to even) and far from t0.
    """
    rng = np.random.default_rng(3)
    index = np.concatenate([np.arange(5000), rng.integers(0, 1 << 32, 5000)])
    for rate, t0 in ((20000.0, 1_700_000_000_123_456_789), (3.0, 7), (1.6e9, 0), (2e9, 5)):
        expected = timebase.stamps(t0, index, rate)
        assert [timebase.stamp_ns(t0, int(i), rate) for i in index] == expected.tolist()
