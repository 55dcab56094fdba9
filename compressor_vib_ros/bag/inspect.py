"""Checks of a bag on disk without deserialising it: its files in rotation order, whether each
is finished (has a summary), one topic's log times, and the gaps in a stamp sequence.
"""

from __future__ import annotations

import struct
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader


def mcap_files(root: Path) -> list[Path]:
    """Every ``.mcap`` below ``root``, rotated files in their order (_0, _1, ... _10)."""

    def order(p: Path):
        tail = p.stem.rsplit('_', 1)[-1]
        return (str(p.parent), int(tail) if tail.isdigit() else -1, p.name)

    return sorted(Path(root).rglob('*.mcap'), key=order)


def bag_stamps(
    files: list[Path], topic_suffix: str = 'housing/imu'
) -> tuple[list[int], list[int]]:
    """(log times [ns] of the topic ending in ``topic_suffix`` over every file in order, messages
    per file); our bags log each message at its stamp.
    """
    stamps, per_file = [], []
    for path in files:
        n = 0
        with path.open('rb') as f:
            for _, channel, message in make_reader(f).iter_messages(log_time_order=False):
                if channel.topic.endswith(topic_suffix):
                    stamps.append(message.log_time)
                    n += 1
        per_file.append(n)
    return stamps, per_file


def finished(path: Path) -> bool:
    """Whether the file was finished: it ends with a summary and footer (an indexed reader opens
    it); a file torn anywhere reads as not finished.
    """
    try:
        with Path(path).open('rb') as f:
            return make_reader(f).get_summary() is not None
    except (McapError, ValueError, EOFError, OSError, IndexError, KeyError, struct.error):
        return False


def gaps(stamps: list[int], step: int) -> dict[str, int]:
    """Counts of gaps, duplicates, reversals and irregular steps in a stamp sequence [ns] that
    should advance by ``step`` [ns].
    """
    d = np.diff(np.asarray(stamps, dtype=np.int64))
    return {
        'gaps': int(np.sum(d > step)),
        'duplicates': int(np.sum(d == 0)),
        'reversals': int(np.sum(d < 0)),
        'irregular': int(np.sum((d > 0) & (d != step))),
    }
