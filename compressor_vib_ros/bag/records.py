"""MCAP Message records and message indexes of whole batches, built with NumPy (sweep bags).

mcap-python's ``Writer.add_message`` builds a record object and packs six fields in Python for
every message (4-12 us). Here one batch of one channel becomes one :class:`Framed`: a structured
header array for the fixed part of every record (opcode, length, channel, sequence 0, log time,
publish time = log time) and, when the payloads share a size (the fixed-layout streams, handed
over as an ``(n, size)`` uint8 array such as ``ros.fast_cdr.Rows``), one ``(n, 31 + size)`` byte
matrix: one copy of the payloads, straight into the block's buffer (:func:`framed_records`).
The records of one or several blocks are then ordered by log time across channels with a stable
sort, the variable-length records gathered in that order by pyarrow's ``take`` (a C++ gather of
a binary array; no per-record Python work; :func:`in_time_order`). :func:`message_records` does
both for one block.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import Sequence

import numpy as np
import pyarrow as pa
from mcap.opcode import Opcode

HEADER = np.dtype(
    [
        ('opcode', 'u1'),
        ('length', '<u8'),
        ('channel', '<u2'),
        ('sequence', '<u4'),
        ('log_time', '<u8'),
        ('publish_time', '<u8'),
    ]
)  # a Message record's fixed part (31 bytes)
_INDEX_ENTRY = np.dtype([('time', '<u8'), ('offset', '<u8')])


@dataclass(frozen=True)
class Framed:
    """Message records back to back: their bytes, and per record its length [bytes], log time
    [ns] and channel id.
    """

    data: np.ndarray  # uint8, 1-D
    lengths: np.ndarray  # int64
    times: np.ndarray  # int64
    channels: np.ndarray  # uint16


def payload_rows(payloads) -> np.ndarray | None:
    """``payloads`` as an ``(n, size)`` uint8 array if they come as one (an array, or anything
    numpy converts without copying, like ``Rows``); None for a sequence of bytes objects.
    """
    if not hasattr(payloads, '__array__'):
        return None
    rows = np.asarray(payloads)
    if rows.ndim != 2 or rows.dtype != np.uint8:
        raise TypeError(f'payload arrays must be (n, size) uint8, not {rows.dtype}{rows.shape}')
    return rows


def payload_bytes(payloads) -> int:
    """The bytes of ``payloads`` (as :func:`payload_rows` takes them, or rows that fill
    themselves, see :meth:`.chunk_records.ChunkRecords.add`: not filled here).
    """
    if hasattr(payloads, 'fill_into'):
        return len(payloads) * payloads.row_size
    rows = payload_rows(payloads)
    return sum(map(len, payloads)) if rows is None else rows.size


def message_records(batches: Sequence[tuple[int, np.ndarray, Sequence]]) -> Framed:
    """The Message records of one block of time in log-time order: ``(channel id, log times
    [ns], payloads)`` per batch, payloads as bytes objects or an ``(n, size)`` uint8 array (see
    :func:`payload_rows`); ``in_time_order([framed_records(batches)])``.
    """
    return in_time_order([framed_records(batches)])


def framed_records(batches: Sequence[tuple[int, np.ndarray, Sequence]]) -> Framed:
    """The Message records of ``batches`` (as :func:`message_records` takes them) in the
    batches' order: the block's headers are built as one array and every batch is framed
    straight into the block's buffer (one copy of the payloads).
    """
    rows = [payload_rows(payloads) for _, _, payloads in batches]
    counts = np.array([len(times) for _, times, _ in batches])
    channels = np.repeat(np.array([c for c, _, _ in batches], np.uint16), counts)
    times = np.concatenate([np.asarray(t, np.int64) for _, t, _ in batches])
    lengths = HEADER.itemsize + np.concatenate(
        [
            np.fromiter(map(len, p), np.int64, len(t))
            if r is None
            else np.full(len(t), r.shape[1])
            for (_, t, p), r in zip(batches, rows)
        ]
    )
    head = np.zeros(len(times), HEADER)
    head['opcode'] = Opcode.MESSAGE
    head['length'] = lengths - 9
    head['channel'] = channels
    head['log_time'] = head['publish_time'] = times
    ends = np.cumsum(lengths)
    data = np.empty(int(ends[-1]), np.uint8)
    first = np.cumsum(counts) - counts  # each batch's first record
    for (_, _, payloads), r, k, n in zip(batches, rows, first.tolist(), counts.tolist()):
        at, end = int(ends[k] - lengths[k]), int(ends[k + n - 1])
        _frame(data[at:end], head[k : k + n], payloads if r is None else r)
    return Framed(data, lengths, times, channels)


def _frame(out: np.ndarray, head: np.ndarray, payloads) -> None:
    """Write records (``head`` + payload each) into ``out``, the bytes they take."""
    n, step = len(head), HEADER.itemsize
    if isinstance(payloads, np.ndarray):  # fixed layout: an (n, header + size) byte matrix
        matrix = out.reshape(n, step + payloads.shape[1])
        matrix[:, :step] = head.view(np.uint8).reshape(n, step)
        matrix[:, step:] = payloads
        return
    raw = head.tobytes()
    joined = b''.join(
        part for i, p in enumerate(payloads) for part in (raw[i * step : (i + 1) * step], p)
    )
    out[:] = np.frombuffer(joined, np.uint8)


def in_time_order(parts: Sequence[Framed]) -> Framed:
    """The records of ``parts``, one after the other, sorted by log time: a stable sort, so
    equal times keep their order (as ``BagWriter.write_block``) and records already in order
    are not moved. Out-of-order records are gathered by pyarrow's ``take`` (a C++ gather of a
    binary array; no per-record Python work).
    """
    data, lengths, times, channels = (
        np.concatenate([getattr(p, f) for p in parts]) if len(parts) > 1 else getattr(parts[0], f)
        for f in ('data', 'lengths', 'times', 'channels')
    )
    if (np.diff(times) >= 0).all():
        return Framed(data, lengths, times, channels)
    order = np.argsort(times, kind='stable')
    offsets = np.zeros(len(order) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    records = pa.LargeBinaryArray.from_buffers(
        pa.large_binary(), len(order), [None, pa.py_buffer(offsets), pa.py_buffer(data)]
    )
    gathered = records.take(pa.array(order)).buffers()[2]
    data = np.frombuffer(gathered, np.uint8, count=int(offsets[-1]))
    return Framed(data, lengths[order], times[order], channels[order])


def message_index(channel_id: int, times: np.ndarray, offsets: np.ndarray) -> bytes:
    """A MessageIndex record: (log time, offset in the uncompressed chunk) per message."""
    entries = np.empty(len(times), _INDEX_ENTRY)
    entries['time'], entries['offset'] = times, offsets
    body = entries.tobytes()
    return (
        struct.pack('<BQHI', Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id, len(body)) + body
    )
