"""Messages computed ahead of the clock, handed out when their stamps come due (no ROS imports).

The node computes the model in blocks a little ahead of real time and releases each message at
the first wake-up at or after its stamp, so a subscriber sees samples within one wake-up period
of their instant, a few per wake-up instead of a block's worth in one burst. Per topic, messages
come out in stamp order.
"""

from __future__ import annotations

from bisect import bisect_right
from collections import deque
from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class Batch:
    """Messages of one topic from one block: stamps [ns] and serialised payloads."""

    topic: str
    msg_type: str
    stamps_ns: np.ndarray
    payloads: list[bytes]


@dataclass
class _Pending:
    batch: Batch
    stamps_ns: list[int]
    pos: int = field(default=0)


class ReleaseQueue:
    """FIFO of message batches, released by stamp [ns]."""

    def __init__(self):
        self._pending: deque[_Pending] = deque()

    def __len__(self) -> int:
        """Messages not released yet."""
        return sum(len(p.stamps_ns) - p.pos for p in self._pending)

    def push(self, batches: list[Batch]) -> None:
        """Queue batches (each in stamp order; a topic's batches pushed in stamp order)."""
        self._pending.extend(_Pending(b, b.stamps_ns.tolist()) for b in batches)

    def drop_after(self, stamp_ns: int) -> None:
        """Drop every message stamped after ``stamp_ns`` (provisional ones being recomputed)."""
        keep = deque()
        for p in self._pending:
            k = bisect_right(p.stamps_ns, stamp_ns, p.pos)
            if k > p.pos:
                b = p.batch
                keep.append(
                    _Pending(
                        Batch(b.topic, b.msg_type, b.stamps_ns[:k], b.payloads[:k]),
                        p.stamps_ns[:k],
                        p.pos,
                    )
                )
        self._pending = keep

    def pop_due(self, now_ns: int) -> tuple[list[Batch], int | None]:
        """Every message stamped at or before ``now_ns``, as batches (per topic in stamp order),
        and the earliest of their stamps [ns] (None when nothing is due).
        """
        out, oldest, keep = [], None, deque()
        for p in self._pending:
            k = bisect_right(p.stamps_ns, now_ns, p.pos)
            if k > p.pos:
                b = p.batch
                out.append(
                    Batch(b.topic, b.msg_type, b.stamps_ns[p.pos : k], b.payloads[p.pos : k])
                )
                first = p.stamps_ns[p.pos]
                oldest = first if oldest is None else min(oldest, first)
                p.pos = k
            if p.pos < len(p.stamps_ns):
                keep.append(p)
        self._pending = keep
        return out, oldest


def after(batches: list[Batch], stamp_ns: int) -> list[Batch]:
    """The messages of ``batches`` stamped after ``stamp_ns`` (those at or before it are out)."""
    out = []
    for b in batches:
        k = int(np.searchsorted(b.stamps_ns, stamp_ns, side='right'))
        if k < len(b.payloads):
            out.append(Batch(b.topic, b.msg_type, b.stamps_ns[k:], b.payloads[k:]))
    return out
