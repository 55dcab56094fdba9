"""Finish an MCAP file cut short by a hard kill, the way ``mcap recover`` does, for the pip route.

A killed writer leaves a file that ends inside a chunk, without summary or footer: PlotJuggler
and indexed readers refuse it. :func:`repair_file` reads it front to back with mcap-python's
``StreamReader`` (CRCs checked) up to the first record that is torn or fails its check, and
writes what it read -- header, schemas, channels, every message of the complete chunks, metadata
records -- into a new, finished file with mcap-python's ``Writer`` (chunks, indexes, statistics,
summary). The ``rosbag2`` metadata record is rebuilt from the messages kept. The original is
kept beside the result as ``<name>.mcap.truncated`` (nothing is lost). A file that already has
its summary is left as it is.

:func:`update_bag_directory` rewrites ``metadata.yaml`` of a bag directory from its ``.mcap``
files (each file's summary statistics), as ``BagWriter`` would have on a clean shutdown.
"""

from __future__ import annotations

import os
import re
import struct
from dataclasses import dataclass
from pathlib import Path

import yaml
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

from .inspect import finished
from .metadata import FileFacts, bag_metadata, dump_yaml

ROSBAG2_RECORD = 'rosbag2'
BACKUP_SUFFIX = '.truncated'


@dataclass
class RepairResult:
    """What :func:`repair_file` did: ``repaired`` False when the file was already finished."""

    path: Path
    repaired: bool
    messages: int
    start_ns: int
    end_ns: int
    dropped_bytes: int = 0  # bytes after the last good record (the torn tail)
    backup: Path | None = None


def _topic_metadata(schema: Schema, channel: Channel) -> dict:
    """rosbag2's ``topic_metadata`` map of one channel, from what the bag holds."""
    return {
        'name': channel.topic,
        'type': schema.name,
        'serialization_format': channel.message_encoding,
        'offered_qos_profiles': yaml.safe_load(channel.metadata.get('offered_qos_profiles', '[]'))
        or [],
        'type_description_hash': channel.metadata.get('topic_type_hash', ''),
    }


def _bag_info(record: Metadata | None) -> tuple[dict | None, str]:
    """``custom_data`` and ``ros_distro`` of a file's ``rosbag2`` record (defaults without one)."""
    if record is None:
        return None, 'jazzy'
    info = yaml.safe_load(record.metadata.get('serialized_metadata', '')) or {}
    return info.get('custom_data'), info.get('ros_distro', 'jazzy')


def repair_file(path: str | Path, compression: str = 'zstd') -> RepairResult:
    """Rewrite a truncated MCAP file at ``path`` as a finished one (see the module docstring).

    :raises ValueError: ``path`` is not an MCAP file (no header record can be read).
    """
    path = Path(path)
    if finished(path):
        with path.open('rb') as f:
            stats = make_reader(f).get_summary().statistics
        return RepairResult(
            path, False, stats.message_count, stats.message_start_time, stats.message_end_time
        )
    header, schemas, channels, messages, records, good_end = _read_until_torn(path)
    if header is None:
        raise ValueError(f'{path} is not an MCAP file (no readable header)')
    size = path.stat().st_size
    tmp = path.with_name(path.name + '.repairing')
    rosbag2 = next((r for r in reversed(records) if r.name == ROSBAG2_RECORD), None)
    try:
        with tmp.open('xb') as out:
            writer = Writer(out, compression=CompressionType[compression.upper()])
            writer.start(profile=header.profile, library=header.library)
            schema_ids = {
                sid: writer.register_schema(s.name, s.encoding, s.data)
                for sid, s in schemas.items()
            }
            channel_ids = {
                cid: writer.register_channel(
                    c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0), c.metadata
                )
                for cid, c in channels.items()
            }
            counts = dict.fromkeys(channels, 0)
            for m in messages:
                writer.add_message(
                    channel_ids[m.channel_id], m.log_time, m.data, m.publish_time, m.sequence
                )
                counts[m.channel_id] += 1
            start = min((m.log_time for m in messages), default=0)
            end = max((m.log_time for m in messages), default=0)
            for r in records:
                if r.name != ROSBAG2_RECORD:
                    writer.add_metadata(r.name, r.metadata)
            if rosbag2 is not None or header.profile == 'ros2':
                custom, distro = _bag_info(rosbag2)
                topics = [
                    (_topic_metadata(schemas[c.schema_id], c), counts[cid])
                    for cid, c in channels.items()
                    if c.schema_id in schemas
                ]
                info = bag_metadata(
                    [FileFacts(path.name, start, end, len(messages))], topics, custom, distro
                )
                writer.add_metadata(ROSBAG2_RECORD, {'serialized_metadata': dump_yaml(info)})
            writer.finish()
            out.flush()
            os.fsync(out.fileno())
        backup = path.with_name(path.name + BACKUP_SUFFIX)
        os.link(path, backup)  # the original stays, under the backup name
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return RepairResult(path, True, len(messages), start, end, size - good_end, backup)


def _read_until_torn(path: Path):
    """Records of ``path`` up to the first torn or corrupt one, and the offset where it starts."""
    header, schemas, channels, messages, records = None, {}, {}, [], []
    good_end = 0
    with path.open('rb') as f:
        reader = StreamReader(f, validate_crcs=True)
        try:
            for rec in reader.records:
                if isinstance(rec, Header):
                    header = rec
                elif isinstance(rec, Schema):
                    schemas[rec.id] = rec
                elif isinstance(rec, Channel):
                    channels[rec.id] = rec
                elif isinstance(rec, Message):
                    messages.append(rec)
                elif isinstance(rec, Metadata):
                    records.append(rec)
                good_end = f.tell()
        except (McapError, EOFError, ValueError, OSError, KeyError, struct.error):
            pass  # the torn end
    # a message whose chunk was read in full but whose channel record was lost cannot be kept
    messages = [m for m in messages if m.channel_id in channels]
    return header, schemas, channels, messages, records, good_end


_INDEX = re.compile(r'_(\d+)\.mcap$')


def _file_order(path: Path) -> tuple[int, str]:
    """Bag files in rosbag2's order: by the ``_<i>`` index of ``<name>_<i>.mcap``."""
    m = _INDEX.search(path.name)
    return (int(m.group(1)) if m else -1, path.name)


def update_bag_directory(directory: str | Path) -> Path:
    """(Re)write ``metadata.yaml`` of a bag directory from the summaries of its ``.mcap`` files.

    Every file must be finished (:func:`repair_file` the others first). Returns its path.
    :raises ValueError: a file has no summary.
    """
    directory = Path(directory)
    files = sorted(directory.glob('*.mcap'), key=_file_order)
    facts, topics, custom, distro = [], {}, None, 'jazzy'
    for file in files:
        with file.open('rb') as f:
            reader = make_reader(f)
            summary = reader.get_summary()
            if summary is None:
                raise ValueError(f'{file} has no summary: repair it first')
            stats = summary.statistics
            facts.append(
                FileFacts(
                    file.name,
                    stats.message_start_time,
                    stats.message_end_time,
                    stats.message_count,
                )
            )
            for cid, c in summary.channels.items():
                meta, count = topics.get(
                    c.topic, (_topic_metadata(summary.schemas[c.schema_id], c), 0)
                )
                topics[c.topic] = (meta, count + stats.channel_message_counts.get(cid, 0))
            records = [r for r in reader.iter_metadata() if r.name == ROSBAG2_RECORD]
            if records:
                custom, distro = _bag_info(records[-1])
    text = dump_yaml(
        {'rosbag2_bagfile_information': bag_metadata(facts, list(topics.values()), custom, distro)}
    )
    target, tmp = directory / 'metadata.yaml', directory / 'metadata.yaml.tmp'
    tmp.write_text(text, encoding='utf-8')
    os.replace(tmp, target)
    return target
