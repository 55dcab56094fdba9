"""The Message records of an open chunk, gathered once, in log-time order (sweep bags).

:func:`.records.message_records` frames a block with NumPy (one strided copy per batch into an
``(n, 31 + size)`` matrix) and orders it with pyarrow's ``take`` (a second copy); done per block
and then per chunk that was 20 and 14 ms of a paper run's writer time, mostly per-call overhead
and strided byte copies. :class:`ChunkRecords` instead copies each block's payloads as they come,
back to back, into one reused buffer (one contiguous copy per batch: the caller may reuse its
arrays at once). When the chunk is written it sorts the chunk's log times once (stable, as
``BagWriter.write_block``), builds the headers (:data:`.records.HEADER` rows) in that order
after the payloads, and one pyarrow ``take`` over the buffer read as a binary array gathers
header, payload, header, payload ... (one copy, in C++). The result is byte for byte
``records.in_time_order`` of the blocks' ``framed_records`` (``test/bag/test_fast_writer.py``),
and the files read back with CRCs checked.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pyarrow as pa
from mcap.opcode import Opcode

from .records import HEADER, Framed, payload_rows


class ChunkRecords:
    """The Message records of the open chunk: ``add`` blocks, then :meth:`records`, then
    :meth:`clear`.
    """

    def __init__(self, capacity: int = 1 << 21):
        self._buffer = np.empty(capacity, np.uint8)  # the payloads back to back
        self._used = self._count = 0
        self._times: list[np.ndarray] = []
        self._sizes: list[np.ndarray] = []
        self._channels: list[tuple[int, int]] = []  # (channel id, messages) per batch

    @property
    def count(self) -> int:
        """Messages added since the last :meth:`clear`."""
        return self._count

    @property
    def nbytes(self) -> int:
        """Bytes the records added take (headers and payloads)."""
        return self._used + HEADER.itemsize * self.count

    def add(self, batches: Sequence[tuple[int, np.ndarray, Sequence]]) -> None:
        """Copy the payloads of ``(channel id, log times [ns] as int64, payloads)`` batches,
        payloads as bytes objects or an ``(n, size)`` uint8 array (``records.payload_rows``).
        """
        for channel, times, payloads in batches:
            rows = payload_rows(payloads)
            if rows is None:
                sizes = np.fromiter(map(len, payloads), np.int64, len(times))
                data = np.frombuffer(b''.join(payloads), np.uint8)
            else:
                sizes = np.full(len(times), rows.shape[1], np.int64)
                data = rows.reshape(-1)
            self._reserve(data.size)
            self._buffer[self._used : self._used + data.size] = data
            self._used += data.size
            self._times.append(times)
            self._sizes.append(sizes)
            self._channels.append((channel, len(times)))
            self._count += len(times)

    def _reserve(self, extra: int) -> None:
        if self._used + extra > self._buffer.size:
            grown = np.empty(max(2 * self._buffer.size, self._used + extra), np.uint8)
            grown[: self._used] = self._buffer[: self._used]
            self._buffer = grown

    def records(self) -> Framed:
        """The records added, in log-time order (a stable sort: equal times keep the order in
        which they were added).
        """
        times = np.concatenate(self._times)
        sizes = np.concatenate(self._sizes)
        ids, counts = zip(*self._channels)
        channels = np.repeat(np.array(ids, np.uint16), counts)
        order = np.arange(len(times))
        if not (np.diff(times) >= 0).all():
            order = np.argsort(times, kind='stable')
            times, channels = times[order], channels[order]
        lengths = sizes[order] + HEADER.itemsize
        head = np.zeros(len(times), HEADER)
        head['opcode'] = Opcode.MESSAGE
        head['length'] = lengths - 9
        head['channel'] = channels
        head['log_time'] = head['publish_time'] = times
        return Framed(self._interleaved(head, sizes, order), lengths, times, channels)

    def _interleaved(self, head: np.ndarray, sizes: np.ndarray, order: np.ndarray) -> np.ndarray:
        """``head[i]`` then payload ``order[i]`` for every ``i``, back to back. The headers are
        put after the payloads (``sizes`` in the order added), the buffer is read as one binary
        array whose elements are the payloads then the headers, and pyarrow's ``take`` gathers
        header 0, payload ``order[0]``, header 1, ... in one pass.
        """
        n, step = len(head), HEADER.itemsize
        self._reserve(n * step)
        end = self._used + n * step
        self._buffer[self._used : end] = head.view(np.uint8)
        offsets = np.empty(2 * n + 1, np.int64)
        offsets[0] = 0
        np.cumsum(sizes, out=offsets[1 : n + 1])
        offsets[n + 1 :] = self._used + step * np.arange(1, n + 1)
        elements = pa.LargeBinaryArray.from_buffers(
            pa.large_binary(), 2 * n, [None, pa.py_buffer(offsets), pa.py_buffer(self._buffer)]
        )
        picks = np.empty((n, 2), np.int64)
        picks[:, 0] = n + np.arange(n)
        picks[:, 1] = order
        gathered = elements.take(pa.array(picks.reshape(-1))).buffers()[2]
        return np.frombuffer(gathered, np.uint8, count=end)

    def clear(self) -> None:
        """Forget the records (the buffer is kept for the next chunk)."""
        self._used = self._count = 0
        self._times, self._sizes, self._channels = [], [], []
