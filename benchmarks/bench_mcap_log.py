r"""Throughput of compressor_vib_ros.bag.writer.BagWriter for the 18 s offline scenario.

18 s of sensor_msgs/Imu at 2 kHz (36 000 messages) plus JointState and Float64 at 100 Hz,
a 512-bin Float64MultiArray spectrum at 10 Hz, DiagnosticArray at 1 Hz and a few Bools.
Prints, best of ``--repeat``: the writer on pre-serialised CDR bytes (ms, messages/s, MB/s of
CDR payload, file size), the writer serialising rclpy messages itself, and serialize_message
alone. ``--compare FILE`` times another ``mcap_log.py`` (e.g. the previous version) on the
same bytes in the same run (a standalone module: the flat layout's ``mcap_log.py``). ``--blocks
MS`` times the block-wise hand-over instead (per-topic ``write_many`` against the time-ordering
``write_block``) and counts out-of-order records; ``--release 2`` cuts each block into a batch
per topic and 2 ms, as the node's blocks come. Another tree's writer (a worktree of another
commit) is timed by this script with that tree first on ``PYTHONPATH``, alternated with this
one::

    for tree in /work/wt-base . /work/wt-base .; do
      ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONPATH=$tree \
        python benchmarks/bench_mcap_log.py --blocks 10 --release 2
    done
"""

from __future__ import annotations

import argparse
import importlib.util
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rclpy.serialization import serialize_message
from sensor_msgs.msg import Imu, JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, MultiArrayDimension

from compressor_vib_ros.bag.writer import BagWriter, TopicSpec

TOPICS = [
    TopicSpec('/imu/housing', 'sensor_msgs/msg/Imu', 'sensor_data'),
    TopicSpec('/joint_states', 'sensor_msgs/msg/JointState', 'sensor_data'),
    TopicSpec('/spectrum', 'std_msgs/msg/Float64MultiArray', 'sensor_data'),
    TopicSpec('/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', 'reliable'),
    TopicSpec('/motor/enabled', 'std_msgs/msg/Bool', 'reliable_transient_local'),
    TopicSpec('/shaft/speed', 'std_msgs/msg/Float64', 'sensor_data'),
]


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
        d.status = [
            DiagnosticStatus(
                level=DiagnosticStatus.OK,
                name='compressor',
                message='running',
                values=[KeyValue(key='speed_rpm', value='3510')],
            )
        ]
        out.append(('/diagnostics', d, n * 10**9))
    out += [
        ('/motor/enabled', Bool(data=True), 0),
        ('/motor/enabled', Bool(data=False), 10 * 10**9),
    ]
    return out


def _time(fn, repeat: int) -> float:
    """Best wall time (s) of ``repeat`` calls of ``fn``."""
    best = float('inf')
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def _load(path: str):
    """A ``mcap_log.py`` from a file, as its own module (for ``--compare``)."""
    spec = importlib.util.spec_from_file_location(f'mcap_log_{Path(path).stem}', path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module  # dataclasses look their module up there
    spec.loader.exec_module(module)
    return module


def _bench(writer_cls, items, tmp: str, compression: str, repeat: int) -> tuple[float, int]:
    """Best time (s) to write ``items`` into a fresh bag under ``tmp``, and the
    file size (bytes).
    """

    def write():
        path = Path(tempfile.mkdtemp(dir=tmp), 'run')
        with writer_cls(path, TOPICS, compression=compression) as bag:
            for topic, m, t in items:
                bag.write(topic, m, t)
        return bag

    return _time(write, repeat), write().bytes_written


def blocks(items, block_ns: int, release_ns: int = 0) -> list[list[tuple[str, list[int], list]]]:
    """``items`` cut into blocks of ``block_ns`` of log time, each a list of per-topic batches
    ``(topic, times, payloads)`` in topic order: how the offline runner hands over its output.
    With ``release_ns``, each block holds a batch per topic for every ``release_ns`` of log time
    instead, as the node's blocks hold what its wake-ups released (2 ms: ~18 small batches).
    """
    out: dict[int, dict[tuple[int, str], tuple[str, list, list]]] = {}
    for topic, m, t in items:
        key = (t // release_ns if release_ns else 0, topic)
        batch = out.setdefault(t // block_ns, {}).setdefault(key, (topic, [], []))
        batch[1].append(t)
        batch[2].append(m)
    return [list(out[k].values()) for k in sorted(out)]


def _bench_blocks(writer_cls, block_list, tmp: str, compression: str, repeat: int, merged: bool):
    """Best time (s) to write the blocks, per-topic ``write_many`` (the old way) or ``write_block``
    (``merged``); the file size and how many records step back in log time.
    """

    def write():
        path = Path(tempfile.mkdtemp(dir=tmp), 'run')
        with writer_cls(path, TOPICS, compression=compression) as bag:
            for block in block_list:
                if merged:
                    bag.write_block(block)
                else:
                    for batch in block:
                        bag.write_many(*batch)
        return bag

    dt = _time(write, repeat)
    bag = write()
    return dt, bag.bytes_written, _steps_back(bag.files)


def _steps_back(files) -> int:
    """Records whose log time is before the previous record's, across channels, in file order."""
    from mcap.reader import make_reader

    back, last = 0, -1
    for file in files:
        with open(file, 'rb') as f:
            for _, _, m in make_reader(f).iter_messages(log_time_order=False):
                back += m.log_time < last
                last = m.log_time
    return back


def main() -> None:
    """Time the writer(s) and print a Markdown table."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--repeat', type=int, default=5)
    parser.add_argument('--compression', default='zstd', choices=['zstd', 'lz4', 'none'])
    parser.add_argument(
        '--compare', metavar='FILE', help='another mcap_log.py to time on the same bytes'
    )
    parser.add_argument(
        '--blocks',
        type=float,
        metavar='MS',
        help='instead: hand the messages over in blocks of MS ms of log time (the node: 10, '
        'simulate: 250), per-topic write_many against write_block, and count the '
        'records that step back in log time',
    )
    parser.add_argument(
        '--release',
        type=float,
        default=0.0,
        metavar='MS',
        help='with --blocks: a batch per topic for every MS ms in each block, as the node '
        'releases them (2)',
    )
    args = parser.parse_args()
    if args.blocks:
        return main_blocks(args)
    msgs = scenario()
    raw = [(topic, serialize_message(m), t) for topic, m, t in msgs]
    n, payload = len(msgs), sum(len(b) for _, b, _ in raw)
    writers = [('mcap_log', BagWriter)]
    if args.compare:
        writers.append((args.compare, _load(args.compare).BagWriter))
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for label, cls in writers:
            rows.append(
                (
                    f'{label}: write pre-serialised',
                    *_bench(cls, raw, tmp, args.compression, args.repeat),
                )
            )
        rows.append(
            (
                'mcap_log: serialise + write',
                *_bench(BagWriter, msgs, tmp, args.compression, args.repeat),
            )
        )
    rows.append(
        (
            'serialize_message alone',
            _time(lambda: [serialize_message(m) for _, m, _ in msgs], args.repeat),
            0,
        )
    )
    print(
        f'{n} messages, {payload / 1e6:.2f} MB CDR payload, compression {args.compression}, '
        f'best of {args.repeat}'
    )
    print('| case | ms | kmsg/s | MB/s | file MB |\n|---|---:|---:|---:|---:|')
    for label, dt, size in rows:
        print(
            f'| {label} | {dt * 1e3:.1f} | {n / dt / 1e3:.0f} | {payload / dt / 1e6:.1f} | '
            f'{size / 1e6:.2f} |'
            if size
            else f'| {label} | {dt * 1e3:.1f} | {n / dt / 1e3:.0f} | {payload / dt / 1e6:.1f} | |'
        )


def main_blocks(args) -> None:
    """``--blocks``: the writer's cost of the time ordering, side by side in one run."""
    raw = [(topic, serialize_message(m), t) for topic, m, t in scenario()]
    block_list = blocks(raw, int(args.blocks * 1e6), int(args.release * 1e6))
    cases = [
        ('write_many per topic and block', BagWriter, False),
        ('write_block per block', BagWriter, True),
    ]
    if args.compare:
        cases.insert(
            0,
            (
                f'{args.compare}: write_many per topic and block',
                _load(args.compare).BagWriter,
                False,
            ),
        )
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(2):  # two passes, interleaved, so load changes hit every case alike
            for label, cls, merged in cases:
                rows.append(
                    (
                        label,
                        *_bench_blocks(
                            cls, block_list, tmp, args.compression, args.repeat, merged
                        ),
                    )
                )
    n = len(raw)
    print(
        f'{n} messages in {len(block_list)} blocks of {args.blocks:g} ms '
        f'({sum(map(len, block_list)) / len(block_list):.1f} batches each), compression '
        f'{args.compression}, best of {args.repeat}, two interleaved passes'
    )
    print(
        '| case | ms | kmsg/s | file MB | records stepping back in log time |\n'
        '|---|---:|---:|---:|---:|'
    )
    for label, dt, size, back in rows:
        print(f'| {label} | {dt * 1e3:.1f} | {n / dt / 1e3:.0f} | {size / 1e6:.2f} | {back} |')


if __name__ == '__main__':
    main()
