"""Throughput of compressor_vib_ros.mcap_log.BagWriter for the 18 s offline scenario.

18 s of sensor_msgs/Imu at 2 kHz (36 000 messages) plus JointState and Float64 at 100 Hz,
a 512-bin Float64MultiArray spectrum at 10 Hz, DiagnosticArray at 1 Hz and a few Bools.
Prints three timings (best of ``--repeat``): messages built beforehand and serialised by
the writer, the writer alone on pre-serialised bytes, and serialize_message alone.

    ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST python benchmarks/bench_mcap_log.py
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, MultiArrayDimension

from compressor_vib_ros.mcap_log import BagWriter, TopicSpec

TOPICS = [TopicSpec('/imu/housing', 'sensor_msgs/msg/Imu', 'sensor_data'),
          TopicSpec('/joint_states', 'sensor_msgs/msg/JointState', 'sensor_data'),
          TopicSpec('/spectrum', 'std_msgs/msg/Float64MultiArray', 'sensor_data'),
          TopicSpec('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'reliable'),
          TopicSpec('/motor/enabled', 'std_msgs/msg/Bool', 'reliable_transient_local'),
          TopicSpec('/shaft/speed', 'std_msgs/msg/Float64', 'sensor_data')]


def _stamp(msg, t_ns: int):
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(t_ns, 10**9)
    return msg


def scenario(seconds: float = 18.0, seed: int = 0) -> list[tuple[str, object, int]]:
    """(topic, message, log time ns) of the scenario, in log-time order per topic."""
    rng = np.random.default_rng(seed)
    out = []
    for n in range(int(seconds * 2000)):
        t = n * 500_000
        m = _stamp(Imu(), t)
        m.header.frame_id = 'housing_top'
        m.orientation_covariance[0] = -1.0
        a = rng.normal(0.0, 0.05, 3) + (0.0, 0.0, 9.80665)
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = a
        m.angular_velocity.x, m.angular_velocity.y, m.angular_velocity.z = rng.normal(0.0, 1e-3, 3)
        m.linear_acceleration_covariance = [2.5e-3, 0, 0, 0, 2.5e-3, 0, 0, 0, 2.5e-3]
        out.append(('/imu/housing', m, t))
    for n in range(int(seconds * 100)):
        t = n * 10_000_000
        js = _stamp(JointState(), t)
        js.name, js.position, js.velocity = ['crank'], [n * 0.0367], [367.6]
        out.append(('/joint_states', js, t))
        out.append(('/shaft/speed', Float64(data=367.6 + rng.normal()), t))
    for n in range(int(seconds * 10)):
        spec = Float64MultiArray(data=rng.random(512).tolist())
        spec.layout.dim = [MultiArrayDimension(label='frequency_bin_1Hz', size=512, stride=512)]
        out.append(('/spectrum', spec, n * 100_000_000))
    for n in range(int(seconds)):
        d = _stamp(DiagnosticArray(), n * 10**9)
        d.status = [DiagnosticStatus(level=DiagnosticStatus.OK, name='compressor', message='running',
                                     values=[KeyValue(key='speed_rpm', value='3510')])]
        out.append(('/diagnostics', d, n * 10**9))
    out += [('/motor/enabled', Bool(data=True), 0), ('/motor/enabled', Bool(data=False), 10 * 10**9)]
    return out


def _time(fn, repeat: int) -> float:
    best = float('inf')
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=5)
    parser.add_argument('--compression', default='zstd', choices=['zstd', 'lz4', 'none'])
    args = parser.parse_args()
    msgs = scenario()
    raw = [(topic, serialize_message(m), t) for topic, m, t in msgs]
    payload = sum(len(b) for _, b, _ in raw)
    with tempfile.TemporaryDirectory() as tmp:
        runs = iter(range(10**6))

        def write(items):
            with BagWriter(Path(tmp, f'run{next(runs)}'), TOPICS, compression=args.compression) as bag:
                for topic, m, t in items:
                    bag.write(topic, m, t)
            return bag

        full = _time(lambda: write(msgs), args.repeat)
        writer_only = _time(lambda: write(raw), args.repeat)
        serialise = _time(lambda: [serialize_message(m) for _, m, _ in msgs], args.repeat)
        size = write(raw).bytes_written
    n = len(msgs)
    print(f'{n} messages, {payload / 1e6:.2f} MB CDR payload, file {size / 1e6:.2f} MB ({args.compression})')
    for label, dt in [('serialise + write', full), ('write pre-serialised', writer_only),
                      ('serialize_message alone', serialise)]:
        print(f'{label:26s} {dt * 1e3:7.1f} ms  {n / dt / 1e3:7.0f} kmsg/s  {payload / dt / 1e6:6.1f} MB/s')


if __name__ == '__main__':
    main()
