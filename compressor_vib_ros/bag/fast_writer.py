"""A rosbag2-compatible single-file MCAP writer that builds whole chunks vectorised (offline runs).

:class:`~.writer.BagWriter` hands every message to mcap-python's ``Writer.add_message``, which
builds a record object, updates statistics and packs six fields in Python: 4-12 us a message,
several times what the model takes to compute it. Offline runs deliver a block of time at once,
a batch per topic, the fixed-layout streams as one ``(n, size)`` uint8 array each
(``ros.fast_cdr.Rows``), so :class:`ChunkWriter` copies a block's payloads as the block comes
(one contiguous copy per batch: the caller may reuse its arrays), frames and orders a chunk's
Message records by log time across topics once, when the chunk is written (one pyarrow gather,
:mod:`.chunk_records`), and writes each chunk's message indexes as one array per channel, the
chunk and its indexes in one write; the other records (header, schemas, channels, metadata,
chunk, chunk index, statistics, summary offsets, footer) are mcap-python's own ``mcap.records``
classes. Same
content as ``BagWriter`` writes for a ``.mcap`` path: profile ``ros2``, the same schemas,
channel metadata (``offered_qos_profiles``, ``topic_type_hash``) and ``rosbag2`` metadata record
(opening and closing), from :mod:`.metadata`; Message records in log-time order across channels
(``write_block`` merges as ``BagWriter.write_block`` does); 1 MiB chunks, zstd, lz4 or
uncompressed, each followed by its message indexes; summary with schemas, channels,
statistics, chunk and metadata indexes and summary offsets; summary CRC.

zstd level :data:`ZSTD_LEVEL` = -2 (one of zstd's fast levels), not mcap's 3: on the paper run's
1 MiB chunks (16.8 MB of records, each level's best of 7 in one process) level 3 takes 30.3 ms
for 3.39 MB, level 1 19.1 ms for 3.47 MB, level -2 12.1 ms for 3.59 MB, level -3 11.4 ms for
3.69 MB, lz4 11.4 ms for 4.36 MB (benchmarks/RESULTS_sweep.md). Level -2 saves 7 ms a run
against level 1 for 3.4 % more chunk bytes (2.7 % on the 4.5 MB file, whose message indexes are
not compressed); a sweep chooses another with ``bag_zstd_level``.

CRCs: ``isal_zlib.crc32`` (python-isal, Intel ISA-L's folded CRC-32), the value of
``zlib.crc32`` at 3.4x its speed here (82 against 276 us a MiB): 3 ms of a paper run's 16.8 MB.

Interface: ``write_block``/``write_many``/``close`` as :class:`~.process.BagWriterProcess`, one
``.mcap`` file, no rotation and no time-driven flush (a chunk goes to disk when it reaches
``chunk_size``). Failure semantics as ``BagWriter``: the path must not exist; any I/O error
(disk full, EIO) raises :class:`~.writer.BagWriteError`, the file is cut back to its last
complete chunk (readable by a streaming reader, ``mcap recover`` finishes it) and later writes
raise again.
"""

from __future__ import annotations

import dataclasses
import errno as errno_codes
import functools
import os
import struct
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import lz4.frame
import numpy as np
import yaml
import zstandard
from isal import isal_zlib
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Channel,
    Chunk,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)
from mcap.writer import MCAP0_MAGIC

from .chunk_records import ChunkRecords
from .metadata import FileFacts, TopicSpec, bag_metadata, resolve_topics, topics_metadata
from .records import Framed, message_index
from .writer import LIBRARY, BagWriteError

_DUMPER = getattr(yaml, 'CSafeDumper', yaml.SafeDumper)  # libyaml: the same text, ~20x faster

ZSTD_LEVEL = -2  # see the module docstring
_COMPRESS = {
    'zstd': lambda level: zstandard.ZstdCompressor(level=level).compress,
    'lz4': lambda level: lz4.frame.compress,
    'none': lambda level: None,
}


@functools.lru_cache(maxsize=8)
def _resolved(topics: tuple[TopicSpec, ...]):
    """``BagWriter``'s schemas and channels of ``topics``, computed once per process (it reads
    ``.msg``/``.json`` files and dumps QoS YAML: tens of milliseconds).
    """
    return resolve_topics(topics)


class _Represented:
    """A value that every metadata record holds unchanged (a topic's metadata: name, type, QoS
    profiles, type hash), represented as a YAML node once and the node reused: PyYAML's
    representer walks Python objects at ~10 us a node, most of a record's 2 ms.
    """

    def __init__(self, value):
        self.value, self.node = value, None


class _Dumper(_DUMPER):
    """``_DUMPER`` that represents a :class:`_Represented` once."""


def _represent_once(dumper, data: _Represented):
    if data.node is None:
        data.node = dumper.represent_data(data.value)
    return data.node


_Dumper.add_representer(_Represented, _represent_once)


def _yaml(value) -> str:
    """``metadata.dump_yaml``'s block-style YAML, through libyaml when PyYAML has it."""
    return yaml.dump(value, Dumper=_Dumper, sort_keys=False, default_flow_style=False)


@dataclass
class _Pending:
    """The open chunk: its first records' bytes (schemas and channels, in the first chunk) and
    its Message records (:class:`~.chunk_records.ChunkRecords`, time-ordered when the chunk is
    written).
    """

    prefix: bytes = b''
    messages: ChunkRecords = field(default_factory=ChunkRecords)

    @property
    def size(self) -> int:
        """Bytes of the prefix and the records."""
        return len(self.prefix) + self.messages.nbytes

    def records(self) -> tuple[Framed, np.ndarray]:
        """The chunk's Message records in log-time order and each one's offset in the chunk."""
        framed = self.messages.records()
        offsets = np.empty(len(framed.lengths), np.int64)
        offsets[0] = len(self.prefix)
        np.cumsum(framed.lengths[:-1], out=offsets[1:])
        offsets[1:] += len(self.prefix)
        return framed, offsets

    def clear(self) -> None:
        """An empty chunk follows (without the prefix)."""
        self.prefix = b''
        self.messages.clear()


def _indexes(framed: Framed, offsets: np.ndarray) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """(log times, offsets) of each channel's messages in the chunk's order, by channel id
    (one stable sort by channel, split where the channel changes).
    """
    by_channel = np.argsort(framed.channels, kind='stable')
    channels = framed.channels[by_channel]
    cuts = (np.flatnonzero(channels[1:] != channels[:-1]) + 1).tolist()
    firsts = [0] + cuts
    times = np.split(framed.times[by_channel], cuts)
    at = np.split(offsets[by_channel], cuts)
    return {int(channels[i]): (t, a) for i, t, a in zip(firsts, times, at)}


@dataclass
class _OnDisk:
    """What the file holds up to its last complete chunk (the fields ``BagWriter`` reports)."""

    path: Path
    start: int = 2**63 - 1
    end: int = 0
    count: int = 0


class ChunkWriter:
    """Write one rosbag2-compatible ``.mcap`` file; see the module docstring.

    :param path: the ``.mcap`` file to create (it must not exist; its directory is created).
    :param topics: the topics, as for ``BagWriter``.
    :param compression: ``'zstd'``, ``'lz4'`` or ``'none'``.
    :param chunk_size: uncompressed bytes after which the open chunk is written.
    :param zstd_level: the zstd level of ``'zstd'`` chunks (:data:`ZSTD_LEVEL`).
    :raises BagWriteError: the file cannot be created.
    """

    def __init__(
        self,
        path,
        topics: Sequence[TopicSpec],
        *,
        compression: str = 'zstd',
        chunk_size: int = 1 << 20,
        zstd_level: int = ZSTD_LEVEL,
    ):
        path = Path(path)
        if path.suffix != '.mcap':
            raise ValueError(f'{path}: ChunkWriter writes one .mcap file')
        if compression not in _COMPRESS or chunk_size <= 0:
            raise ValueError(
                f"compression must be 'zstd', 'lz4' or 'none' (got {compression!r}), "
                'chunk_size > 0'
            )
        self._compression, self._chunk_size = compression, chunk_size
        self._compress = _COMPRESS[compression](zstd_level)
        self._schemas, channels = _resolved(tuple(topics))
        self._channels = {name: dataclasses.replace(c) for name, c in channels.items()}
        self._topic_metadata = [
            _Represented(meta) for meta, _ in topics_metadata(self._channels.values())
        ]
        self._ros_distro = os.environ.get('ROS_DISTRO', 'jazzy')
        self._file = _OnDisk(path)
        self._last = {name: 0 for name in self._channels}
        self._pending, self._chunk_indexes, self._metadata_indexes = _Pending(), [], []
        self._error: BagWriteError | None = None
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            self._stream = open(path, 'xb', buffering=0)  # never overwrite
        except OSError as err:
            raise BagWriteError(
                err.errno, f'cannot create bag file {path}: {err.strerror}', str(path)
            ) from err
        self._offset = 0
        self._guarded(self._start)

    # --- public API ---------------------------------------------------------------------------

    def write_many(self, topic: str, log_times_ns: Sequence[int], payloads) -> None:
        """Record messages of one topic: ``write_block([(topic, log_times_ns, payloads)])``."""
        self.write_block([(topic, log_times_ns, payloads)])

    def write_block(self, batches: Sequence[tuple[str, Sequence[int], Sequence]]) -> None:
        """Record the messages of one block of time, several topics, in log-time order.

        :param batches: ``(topic, log times [ns], payloads)`` per topic; payloads are CDR bytes
            objects or one ``(n, size)`` uint8 array (``ros.fast_cdr.Rows``); each topic's
            times must be non-decreasing and not precede its previous message.
        :raises ValueError: an unknown topic or bad times (nothing of the block is written).
        :raises BagWriteError: an I/O error, now or earlier.

        As ``BagWriter.write_block``: the messages are merged by log time across the topics
        (stable: equal times keep the batches' order), so blocks handed over in time order give
        a file whose log times never decrease from one Message record to the next.
        """
        self._refuse_if_stopped()
        checked = [self._checked(*batch) for batch in batches]
        framed = [
            (self._channels[topic].id, times, payloads)
            for topic, times, payloads in checked
            if len(times)
        ]
        if not framed:
            return
        self._pending.messages.add(framed)
        for topic, times, _ in checked:
            if len(times):
                self._last[topic] = int(times[-1])
        if self._pending.size >= self._chunk_size:
            self._guarded(self._write_chunk)

    def _checked(self, topic: str, log_times_ns, payloads) -> tuple[str, np.ndarray, Sequence]:
        """``(topic, log times as int64, payloads)``; ValueError if they cannot be recorded."""
        if topic not in self._channels:
            raise ValueError(f'unknown topic {topic!r}; known: {sorted(self._channels)}')
        times = np.asarray(log_times_ns, dtype=np.int64)
        if len(times) != len(payloads) or (
            len(times) and (times[0] < self._last[topic] or (times[1:] < times[:-1]).any())
        ):
            raise ValueError(
                f'{topic}: one payload per log time, log times >= 0 and non-decreasing per topic'
            )
        return topic, times, payloads

    def close(self) -> None:
        """Write the open chunk, the closing ``rosbag2`` metadata and the summary; idempotent."""
        if self._stream is None:
            return
        self._refuse_if_stopped()
        self._guarded(self._finish)

    def __enter__(self) -> ChunkWriter:
        return self

    def __exit__(self, exc_type, *_exc) -> None:
        if exc_type is None:
            self.close()
        elif self._stream is not None:  # an exception is on its way out: keep what is complete
            self._stream.close()
            self._stream = None

    @property
    def files(self) -> list[Path]:
        return [self._file.path]

    @property
    def bytes_written(self) -> int:
        return self._offset

    @property
    def messages_written(self) -> int:
        """Messages in complete chunks on disk."""
        return self._file.count

    @property
    def error(self) -> BagWriteError | None:
        return self._error

    # --- records --------------------------------------------------------------------------------

    def _emit(self, *records) -> None:
        """Write records (bytes or mcap record objects) to the file and count its size."""
        builder = RecordBuilder()
        for r in records:
            builder.write(r) if isinstance(r, (bytes, bytearray)) else r.write(builder)
        data = builder.end()
        view = memoryview(data)
        while view:  # raw files may write short
            view = view[self._stream.write(view) :]
        self._offset += len(data)

    def bag_metadata(self, topics: list[tuple] | None = None) -> dict:
        """``rosbag2_storage::BagMetadata`` of what is on disk, as :class:`BagWriter` gives it
        (``topics``: the topics' ``(metadata, count)``, by default ``topics_metadata``'s).
        """
        f = self._file
        return bag_metadata(
            [FileFacts(f.path.name, f.start, f.end, f.count)],
            topics_metadata(self._channels.values()) if topics is None else topics,
            None,
            self._ros_distro,
        )

    def _metadata(self) -> Metadata:
        """The ``rosbag2`` metadata record of what is on disk (BagWriter's bag metadata)."""
        counts = [c.total_count for c in self._channels.values()]
        text = _yaml(self.bag_metadata(list(zip(self._topic_metadata, counts))))
        return Metadata(name='rosbag2', metadata={'serialized_metadata': text})

    def _add_metadata(self) -> None:
        record = self._metadata()
        start = self._offset
        self._emit(record)
        self._metadata_indexes.append(
            MetadataIndex(offset=start, length=self._offset - start, name=record.name)
        )

    def _start(self) -> None:
        self._emit(MCAP0_MAGIC, Header(profile='ros2', library=LIBRARY))
        self._add_metadata()
        builder = RecordBuilder()  # schemas and channels open the first chunk
        for r in self._definitions():
            r.write(builder)
        self._pending.prefix = builder.end()

    def _definitions(self) -> list:
        ids = {t: i + 1 for i, t in enumerate(self._schemas)}
        out = [
            Schema(id=ids[t], name=t, encoding='ros2msg', data=d) for t, d in self._schemas.items()
        ]
        for i, c in enumerate(self._channels.values()):
            c.id = i + 1
            out.append(
                Channel(
                    id=c.id,
                    topic=c.spec.name,
                    message_encoding='cdr',
                    schema_id=ids[c.spec.msg_type],
                    metadata=c.metadata,
                )
            )
        return out

    def _write_chunk(self) -> None:
        """The open chunk, compressed, then its message indexes; counted as on disk."""
        p = self._pending
        if not p.messages.count:
            return
        framed, at = p.records()
        indexes = _indexes(framed, at)
        start, end = int(framed.times[0]), int(framed.times[-1])
        data = b''.join((p.prefix, framed.data)) if p.prefix else memoryview(framed.data)
        packed = self._compress(data) if self._compress else data
        chunk = Chunk(
            compression=self._compression if self._compress else '',
            data=packed,
            message_start_time=start,
            message_end_time=end,
            uncompressed_crc=isal_zlib.crc32(data),
            uncompressed_size=len(data),
        )
        builder = RecordBuilder()
        chunk.write(builder)
        records = [builder.end()] + [message_index(ch, t, at) for ch, (t, at) in indexes.items()]
        chunk_start = self._offset
        index_start = chunk_start + len(records[0])
        ends = (index_start + np.cumsum([len(r) for r in records[1:]])).tolist()
        offsets = dict(zip(indexes, [index_start] + ends[:-1]))
        self._emit(*records)  # the chunk and its indexes in one write
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=start,
                message_end_time=end,
                chunk_start_offset=chunk_start,
                chunk_length=index_start - chunk_start,
                message_index_offsets=offsets,
                message_index_length=self._offset - index_start,
                compression=chunk.compression,
                compressed_size=len(packed),
                uncompressed_size=len(data),
            )
        )
        self._count_on_disk({ch: len(t) for ch, (t, _) in indexes.items()}, start, end)
        p.clear()

    def _count_on_disk(self, counts: dict[int, int], start: int, end: int) -> None:
        f = self._file
        f.start, f.end = min(f.start, start), max(f.end, end)
        for c in self._channels.values():
            n = counts.get(c.id, 0)
            c.total_count += n
            f.count += n

    def _finish(self) -> None:
        self._write_chunk()
        self._add_metadata()
        self._emit(DataEnd(data_section_crc=0))
        summary_start = self._offset
        builder, offsets = RecordBuilder(), []
        for opcode, records in self._summary_groups():
            group_start = builder.count
            for r in records:
                r.write(builder)
            offsets.append(
                SummaryOffset(
                    group_opcode=opcode,
                    group_start=summary_start + group_start,
                    group_length=builder.count - group_start,
                )
            )
        offset_start = summary_start + builder.count
        for o in offsets:
            o.write(builder)
        summary = builder.end()
        crc = isal_zlib.crc32(
            struct.pack('<BQQQ', Opcode.FOOTER, 20, summary_start, offset_start),
            isal_zlib.crc32(summary),
        )
        self._emit(
            summary,
            Footer(
                summary_start=summary_start, summary_offset_start=offset_start, summary_crc=crc
            ),
            MCAP0_MAGIC,
        )
        self._stream.close()
        self._stream = None

    def _summary_groups(self) -> list[tuple[int, list]]:
        definitions = self._definitions()
        counts = {
            c.id: c.total_count for c in self._channels.values() if c.total_count
        }  # as mcap.Writer
        f = self._file
        stats = Statistics(
            message_count=f.count,
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=0,
            metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes),
            message_start_time=f.start if f.count else 0,
            message_end_time=f.end,
            channel_message_counts=counts,
        )
        return [
            (Opcode.SCHEMA, [r for r in definitions if isinstance(r, Schema)]),
            (Opcode.CHANNEL, [r for r in definitions if isinstance(r, Channel)]),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, self._chunk_indexes),
            (Opcode.METADATA_INDEX, self._metadata_indexes),
        ]

    # --- errors ---------------------------------------------------------------------------------

    def _guarded(self, action, *args):
        """Run an I/O action; an OSError stops the writer (see :meth:`_fail`)."""
        try:
            return action(*args)
        except OSError as err:
            self._fail(err)

    def _fail(self, err: OSError) -> None:
        """Cut the file back to its last complete chunk, stop, raise BagWriteError."""
        lost = self._pending.messages.count
        path, end = self._file.path, self._complete_end()
        if self._stream is not None:
            try:
                self._stream.close()
            except OSError:
                pass
            self._stream = None
        note = ''
        try:
            if end:
                os.truncate(path, end)
                note = (
                    f'; {path.name} ends at its last complete chunk (byte {end}), '
                    'without a summary'
                )
            else:
                path.unlink()
                note = f'; {path.name} held nothing and was removed'
        except OSError as cut:
            note = (
                f'; {path.name} could not be cut back ({cut.strerror}): '
                'it may end in a torn record'
            )
        self._error = BagWriteError(
            err.errno or errno_codes.EIO,
            f'writing {path} failed: {err.strerror or err}; {lost} messages lost{note}',
            str(path),
        )
        raise self._error from err

    def _complete_end(self) -> int:
        """File size after the last complete chunk and its indexes (or after the opening
        records).
        """
        last = self._chunk_indexes[-1] if self._chunk_indexes else None
        if last is None:
            return (
                self._metadata_indexes[0].offset + self._metadata_indexes[0].length
                if self._metadata_indexes
                else 0
            )
        return last.chunk_start_offset + last.chunk_length + last.message_index_length

    def _refuse_if_stopped(self) -> None:
        if self._error is not None:
            raise BagWriteError(
                self._error.errno,
                f'bag writer stopped earlier: {self._error.strerror}',
                self._error.filename,
            )
        if self._stream is None:
            raise ValueError('ChunkWriter is closed')
