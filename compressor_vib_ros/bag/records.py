"""MCAP Message records and message indexes of whole batches, built with NumPy (sweep bags).

mcap-python's ``Writer.add_message`` builds a record object and packs six fields in Python for
every message (4-12 us). Here one batch of one channel becomes one :class:`Framed`: a structured
header array for the fixed part of every record (opcode, length, channel, sequence 0, log time,
publish time = log time) and, when the payloads share a size (the fixed-layout streams, handed
over as an ``(n, size)`` uint8 array such as ``ros.fast_cdr.Rows``), one ``(n, 31 + size)`` byte
matrix: one copy of the payloads. :func:`merge_by_time` orders several channels' records by log
time with a stable sort and gathers the variable-length records in that order with pyarrow's
``take`` (a C++ gather of a binary array; no per-record Python work).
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


def message_records(channel_id: int, log_times: np.ndarray, payloads) -> Framed:
    """The Message records of one channel's messages (payloads: bytes objects, or an
    ``(n, size)`` uint8 array, see :func:`payload_rows`).
    """
    n, rows = len(log_times), payload_rows(payloads)
    if rows is None:
        sizes = np.fromiter(map(len, payloads), dtype=np.int64, count=n)
    else:
        sizes = np.full(n, rows.shape[1], dtype=np.int64)
    head = np.zeros(n, HEADER)
    head['opcode'] = Opcode.MESSAGE
    head['length'] = HEADER.itemsize - 9 + sizes
    head['channel'] = channel_id
    head['log_time'] = head['publish_time'] = log_times
    if rows is None and n and (sizes == sizes[0]).all():
        rows = np.frombuffer(b''.join(payloads), np.uint8).reshape(n, -1)
    if rows is not None:  # fixed layout: one (n, header + size) byte matrix
        out = np.empty((n, HEADER.itemsize + rows.shape[1]), np.uint8)
        out[:, : HEADER.itemsize] = head.view(np.uint8).reshape(n, HEADER.itemsize)
        out[:, HEADER.itemsize :] = rows
        data = out.reshape(-1)
    else:
        raw, step = head.tobytes(), HEADER.itemsize
        joined = b''.join(
            part for i, p in enumerate(payloads) for part in (raw[i * step : (i + 1) * step], p)
        )
        data = np.frombuffer(joined, np.uint8)
    channels = np.full(n, channel_id, dtype=np.uint16)
    return Framed(data, sizes + HEADER.itemsize, np.asarray(log_times, np.int64), channels)


def merge_by_time(parts: Sequence[Framed]) -> Framed:
    """The records of ``parts`` in log-time order; a stable sort, so equal times keep the order
    of ``parts`` (as ``BagWriter.write_block``) and records already in order are not moved.
    """
    if len(parts) == 1:
        return parts[0]
    data = np.concatenate([p.data for p in parts])
    lengths, times, channels = (
        np.concatenate([getattr(p, name) for p in parts])
        for name in ('lengths', 'times', 'channels')
    )
    if (np.diff(times) >= 0).all():
        return Framed(data, lengths, times, channels)
    order = np.argsort(times, kind='stable')
    offsets = np.zeros(len(lengths) + 1, np.int64)
    np.cumsum(lengths, out=offsets[1:])
    records = pa.LargeBinaryArray.from_buffers(
        pa.large_binary(), len(lengths), [None, pa.py_buffer(offsets), pa.py_buffer(data)]
    )
    gathered = records.take(pa.array(order)).buffers()[2]
    merged = np.frombuffer(gathered, np.uint8, count=int(offsets[-1]))
    return Framed(merged, lengths[order], times[order], channels[order])


def message_index(channel_id: int, times: np.ndarray, offsets: np.ndarray) -> bytes:
    """A MessageIndex record: (log time, offset in the uncompressed chunk) per message."""
    entries = np.empty(len(times), _INDEX_ENTRY)
    entries['time'], entries['offset'] = times, offsets
    body = entries.tobytes()
    return (
        struct.pack('<BQHI', Opcode.MESSAGE_INDEX, 2 + 4 + len(body), channel_id, len(body)) + body
    )
