"""Bags are in log-time order across channels, record by record (issue 12, item 4; sweep bags:
issue 13).
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
import pytest
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Message
from mcap.stream_reader import StreamReader

from compressor_vib_ros.bag.fast_writer import ChunkWriter
from compressor_vib_ros.bag.writer import BagWriter, TopicSpec

TOPICS = [
    TopicSpec('/a', 'std_msgs/msg/Float64'),
    TopicSpec('/b', 'std_msgs/msg/Float64'),
    TopicSpec('/c', 'std_msgs/msg/Bool', 'reliable'),
]


def message_records(path: Path) -> list[Message]:
    """Every Message record in file order, front to back (a truncated file: up to its torn end)."""
    out = []
    with path.open('rb') as f:
        try:
            for record in StreamReader(f, validate_crcs=True).records:
                if isinstance(record, Message):
                    out.append(record)
        except (McapError, EOFError, ValueError, struct.error):  # the torn end
            pass
    return out


def assert_time_ordered(path: Path) -> int:
    times = np.array([m.log_time for m in message_records(path)], dtype=np.int64)
    back = np.flatnonzero(np.diff(times) < 0)
    assert back.size == 0, (
        f'{path.name}: log_time runs back at {back.size} records, e.g. record {back[:3]}'
    )
    return times.size


def _f64(value: float) -> bytes:
    from rclpy.serialization import serialize_message
    from std_msgs.msg import Float64

    return serialize_message(Float64(data=value))


def _block(block: int) -> list[tuple[str, list[int], list[bytes]]]:
    """Block ``block`` of three topics at different rates (10 ms blocks)."""
    t0 = block * 10_000_000
    a = [t0 + k * 500_000 for k in range(20)]  # 2 kHz
    b = [t0 + k * 2_000_000 for k in range(1, 6)]  # 500 Hz, not on the block start
    batches = [('/a', a, [_f64(t) for t in a]), ('/b', b, [_f64(t) for t in b])]
    if block % 7 == 0:
        batches.append(('/c', [t0 + 10_000_000], [b'\x00\x01\x00\x00\x01']))  # at the block's end
    return batches


def _by_topic(path: Path) -> dict[str, list[int]]:
    with path.open('rb') as f:
        got = {}
        for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
            got.setdefault(channel.topic, []).append(message.log_time)
    return got


def test_write_block_merges_topics_by_log_time_across_flushes_and_chunks(tmp_path):
    """Blocks of three topics at different rates, flushed every 30 ms and closing chunks at 2 kB:
    every record follows the previous one in log time, and every message is there.
    """
    path = tmp_path / 'blocks.mcap'
    written = {}
    with BagWriter(path, TOPICS, chunk_size=2048, flush_period=0.03) as bag:
        for block in range(50):
            batches = _block(block)
            for topic, times, _ in batches:
                written.setdefault(topic, []).extend(times)
            bag.write_block(batches)
        bag.write('/c', b'\x00\x01\x00\x00\x00', 500_000_000)  # a single message after the blocks
    written['/c'].append(500_000_000)
    assert assert_time_ordered(path) == sum(len(v) for v in written.values())
    assert _by_topic(path) == written


def test_chunk_writer_merges_topics_by_log_time_across_chunks(tmp_path):
    """The sweep's ChunkWriter, with the fixed-size topic handed over as one (n, size) array:
    the same order, record by record, across 2 kB chunks.
    """
    path = tmp_path / 'sweep.mcap'
    written = {}
    with ChunkWriter(path, TOPICS, chunk_size=2048) as bag:
        for block in range(50):
            batches = _block(block)
            for topic, times, _ in batches:
                written.setdefault(topic, []).extend(times)
            topic, times, payloads = batches[0]
            rows = np.frombuffer(b''.join(payloads), np.uint8).reshape(len(payloads), -1)
            bag.write_block([(topic, times, rows), *batches[1:]])
    assert assert_time_ordered(path) == sum(len(v) for v in written.values())
    assert _by_topic(path) == written
    with path.open('rb') as f:
        assert len(make_reader(f).get_summary().chunk_indexes) > 10


def test_write_block_refuses_a_topic_going_back_and_writes_nothing_of_that_block(tmp_path):
    path = tmp_path / 'back.mcap'
    with BagWriter(path, TOPICS) as bag:
        bag.write_block([('/a', [10, 20], [_f64(1), _f64(2)])])
        with pytest.raises(ValueError, match='before the previous 20'):
            bag.write_block([('/b', [30], [_f64(3)]), ('/a', [15], [_f64(4)])])
        with pytest.raises(ValueError, match='2 log times for 1 payloads'):
            bag.write_block([('/b', [30, 40], [_f64(3)])])
        with pytest.raises(TypeError, match='takes std_msgs/msg/Float64 or bytes'):
            bag.write_block([('/b', [30], [3.0])])
        assert bag.messages_written == 2


def test_offline_bag_is_in_time_order(offline_bag):
    files = sorted(offline_bag.glob('*.mcap'))
    assert files and all(assert_time_ordered(f) > 9000 for f in files)


def test_live_bag_of_a_killed_node_is_in_time_order(killed_node_bag):
    (file,) = killed_node_bag.glob('*.mcap')
    assert assert_time_ordered(file) > 5000
