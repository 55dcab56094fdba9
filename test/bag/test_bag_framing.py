"""BagWriter's block-framed records (bag/pending.py, bag/chunk_file.py) against the old path:
mcap-python's ``Writer``, one ``add_message`` per message in the order ``write_block`` merged
each block, read back by the mcap reader with CRC checks, rosbags and mcap-ros2-support.
"""

from __future__ import annotations

import io
import os
import struct
from operator import itemgetter
from pathlib import Path

import numpy as np
import pytest
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.reader import make_reader
from mcap.records import Chunk
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader

os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')

from helpers import T0, TOPICS, scenario  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from compressor_vib_ros.bag.chunk_file import message_record  # noqa: E402
from compressor_vib_ros.bag.metadata import resolve_topics  # noqa: E402
from compressor_vib_ros.bag.pending import PendingMessages  # noqa: E402
from compressor_vib_ros.bag.writer import LIBRARY, BagWriter  # noqa: E402


def node_blocks(rows: bool) -> list[list[tuple[str, list[int], object]]]:
    """helpers.scenario(2 s) as the node hands it over: a batch per topic for every 2 ms
    wake-up, five wake-ups (10 ms) to a block; with ``rows`` the Imu batches are ``(n, size)``
    uint8 arrays (every other one, so a topic mixes arrays and bytes lists).
    """
    blocks, releases = {}, {}
    for topic, msg, t, _ in scenario(2.0):
        data = msg if isinstance(msg, bytes) else serialize_message(msg)
        release = releases.setdefault((t - T0) // 2_000_000, {})
        times, payloads = release.setdefault(topic, ([], []))
        times.append(t)
        payloads.append(data)
    for k, release in sorted(releases.items()):
        block = blocks.setdefault(k // 5, [])
        for topic, (times, payloads) in release.items():
            if rows and topic == '/imu/housing' and k % 2:
                payloads = np.frombuffer(b''.join(payloads), np.uint8).reshape(len(times), -1)
            block.append((topic, times, payloads))
    return [blocks[k] for k in sorted(blocks)]


def reference_bag(path: Path, blocks, chunk_size: int) -> None:
    """The old path: each block merged by a stable sort on log time, then one
    ``Writer.add_message`` per message (publish time = log time), zstd chunks.
    """
    schemas, channels = resolve_topics(TOPICS)
    with open(path, 'wb') as f:
        w = Writer(f, chunk_size=chunk_size, compression=CompressionType.ZSTD)
        w.start(profile='ros2', library=LIBRARY)
        ids = {name: w.register_schema(name, 'ros2msg', data) for name, data in schemas.items()}
        cid = {
            name: w.register_channel(name, 'cdr', ids[c.spec.msg_type], c.metadata)
            for name, c in channels.items()
        }
        for block in blocks:
            merged = sorted(
                (
                    (t, topic, bytes(p))
                    for topic, times, payloads in block
                    for t, p in zip(times, payloads)
                ),
                key=itemgetter(0),
            )
            for t, topic, data in merged:
                w.add_message(cid[topic], t, data, t)
        w.finish()


def file_messages(path: Path) -> list[tuple]:
    """(topic, log time, publish time, data) of every message in file order, the file's CRCs
    (chunks, summary) checked, every message decoded by mcap-ros2-support.
    """
    with open(path, 'rb') as f:
        assert list(StreamReader(f, validate_crcs=True).records)  # summary CRC, end to end
    with open(path, 'rb') as f:
        reader = make_reader(f, validate_crcs=True, decoder_factories=[DecoderFactory()])
        out = [
            (ch.topic, m.log_time, m.publish_time, m.data)
            for _, ch, m in reader.iter_messages(log_time_order=False)
        ]
        assert sum(1 for _ in reader.iter_decoded_messages(log_time_order=False)) == len(out)
    return out


def chunks_of(path: Path) -> list[bytes]:
    """The uncompressed data of every Chunk record in the file."""
    data, at, out = path.read_bytes(), 8, []
    while at + 9 <= len(data):
        opcode, length = struct.unpack_from('<BQ', data, at)
        if opcode == 0x06:
            chunk = Chunk.read(ReadDataStream(io.BytesIO(data[at + 9 : at + 9 + length])))
            assert chunk.compression == 'zstd'
            out.append(
                zstandard.ZstdDecompressor().decompress(
                    chunk.data, max_output_size=chunk.uncompressed_size
                )
            )
        at += 9 + length
    return out


@pytest.mark.parametrize('rows', [False, True], ids=['bytes', 'bytes and arrays'])
def test_one_chunk_is_the_mcap_writers_bit_for_bit(tmp_path, rows):
    """One chunk on both sides (no flush, no size limit): the same schemas, channels and
    Message records, byte for byte, so the framing is mcap-python's own.
    """
    blocks = node_blocks(rows)
    with BagWriter(tmp_path / 'new.mcap', TOPICS, chunk_size=1 << 30, flush_period=0) as bag:
        for block in blocks:
            bag.write_block(block)
    reference_bag(tmp_path / 'old.mcap', blocks, chunk_size=1 << 30)
    new, old = chunks_of(tmp_path / 'new.mcap'), chunks_of(tmp_path / 'old.mcap')
    assert len(new) == len(old) == 1 and new[0] == old[0]
    assert file_messages(tmp_path / 'new.mcap') == file_messages(tmp_path / 'old.mcap')
    with open(tmp_path / 'new.mcap', 'rb') as f, open(tmp_path / 'old.mcap', 'rb') as g:
        a, b = make_reader(f).get_summary(), make_reader(g).get_summary()
    assert vars(a.statistics) | {'metadata_count': 0} == vars(b.statistics)  # 2 rosbag2 records
    assert [vars(s) for s in a.schemas.values()] == [vars(s) for s in b.schemas.values()]
    assert [vars(c) for c in a.channels.values()] == [vars(c) for c in b.channels.values()]


def test_flushed_rotated_bag_holds_the_old_paths_messages_in_its_order(tmp_path):
    """Chunks every 0.1 s of log time or 32 kB, a new file every 0.5 s: the files hold, in
    order, the messages of the old path, decoded by rosbags and mcap-ros2-support.
    """
    blocks = node_blocks(rows=True)
    bag = BagWriter(
        tmp_path / 'run', TOPICS, chunk_size=32 << 10, flush_period=0.1, max_duration=0.5
    )
    with bag:
        for block in blocks:
            bag.write_block(block)
    reference_bag(tmp_path / 'old.mcap', blocks, chunk_size=1 << 20)
    new = [m for f in bag.files for m in file_messages(f)]
    assert len(bag.files) == 4 and new == file_messages(tmp_path / 'old.mcap')
    assert all(a[1] <= b[1] for a, b in zip(new, new[1:]))  # log time never steps back
    assert all(len(chunks_of(f)) >= 5 for f in bag.files)
    with AnyReader([tmp_path / 'run']) as reader:
        decoded = [
            (c.topic, t) for c, t, raw in reader.messages() if reader.deserialize(raw, c.msgtype)
        ]
    assert sorted(decoded) == sorted(m[:2] for m in new)


def test_pending_messages_frame_as_mcaps_message_record_does():
    """Joined per channel, fixed sizes as one array, variable sizes as bytes: the records are
    those ``mcap.records.Message`` writes, in log-time order, equal times in the order the
    channels first came.
    """
    rng = np.random.default_rng(1)
    fixed = [rng.integers(0, 256, 40, np.uint8).tobytes() for _ in range(9)]
    varied = [bytes(rng.integers(0, 256, k, np.uint8)) for k in (3, 70, 12)]
    pending = PendingMessages()
    pending.add(2, [10, 20], fixed[:2])
    pending.add(5, np.array([10, 15], np.int64), varied[:2])
    pending.add(2, [30, 40], np.frombuffer(b''.join(fixed[2:4]), np.uint8).reshape(2, 40))
    pending.add(7, [5], [b'\x00\x01'])
    pending.add(2, [40], fixed[4:5])
    pending.add(5, [40], varied[2:])
    expected = [
        (5, 7, b'\x00\x01'),
        (10, 2, fixed[0]),
        (10, 5, varied[0]),
        (15, 5, varied[1]),
        (20, 2, fixed[1]),
        (30, 2, fixed[2]),
        (40, 2, fixed[3]),
        (40, 2, fixed[4]),
        (40, 5, varied[2]),
    ]
    framed = pending.framed()
    assert pending.count == 9
    assert pending.size == framed.data.nbytes == sum(31 + len(d) for *_, d in expected)
    records = b''.join(message_record(ch, t, d, t).data.tobytes() for t, ch, d in expected)
    assert framed.data.tobytes() == records
    assert framed.times.tolist() == [t for t, _, _ in expected]
    assert framed.channels.tolist() == [ch for _, ch, _ in expected]
    pending.clear()
    assert pending.framed() is None and pending.size == 0
