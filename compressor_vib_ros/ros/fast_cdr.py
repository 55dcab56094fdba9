"""Vectorised serialisation of fixed-layout ROS messages, byte-identical to rclpy's.

High-rate streams (2 kHz ``sensor_msgs/Imu`` and friends) cost ~10 us per message to build and
serialise through rclpy. Once a message's strings and sequence lengths are fixed (a frame id,
one joint name), its CDR layout is fixed too, and only a few scalar fields change from message
to message. :class:`PatchEncoder` serialises a template once with
``rclpy.serialization.serialize_message``, finds where each varying field lives by serialising
probes (so no CDR rule is hand-written), and then writes whole columns of values into a
``(n, size)`` byte array at once.

rclpy leaves CDR alignment padding uninitialised (two serialisations of one message can differ
in those bytes), so a field is located where two different probe values both appear; the tests
check that every row decodes to exactly the intended message and equals rclpy's bytes outside
the padding.
"""

from __future__ import annotations

import copy
from typing import Sequence

import numpy as np
from rclpy.serialization import serialize_message

_KINDS = {
    'float64': ('<f8', (1.2345678901234567e-289, -9.87654321012345e271)),
    'int32': ('<i4', (0x5A3C1E07, -0x2B4D6F11)),
    'uint32': ('<u4', (0xA5C3E17B, 0x1F2E3D4C)),
}


def _set_path(msg, path: str, value) -> None:
    *parents, leaf = path.split('.')
    obj = msg
    for name in parents:
        obj = obj[int(name)] if name.isdigit() else getattr(obj, name)
    if leaf.isdigit():
        obj[int(leaf)] = value
    else:
        setattr(obj, leaf, value)


class PatchEncoder:
    """Serialise many messages that differ from ``template`` only in scalar ``fields``.

    ``fields`` maps a dotted path (``'header.stamp.sec'``, ``'linear_acceleration.x'``,
    ``'velocity.0'`` for element 0 of a fixed-length sequence) to its kind: float64, int32 or
    uint32. The template's big-endian/little-endian choice is whatever rclpy produces (CDR LE).
    """

    def __init__(self, template, fields: dict[str, str]):
        self.template = template
        self.base = np.frombuffer(serialize_message(template), dtype=np.uint8)
        self.fields = {
            path: (self._locate(path, kind), np.dtype(_KINDS[kind][0]))
            for path, kind in fields.items()
        }

    def _locate(self, path: str, kind: str) -> int:
        """Byte offset of ``path``: the one place where both probe values show up."""
        dtype, probes = _KINDS[kind]
        hits = []
        for probe in probes:
            msg = copy.deepcopy(self.template)
            _set_path(msg, path, probe)
            data = serialize_message(msg)
            if len(data) != self.base.size:
                raise ValueError(f'field {path} changes the message size: layout is not fixed')
            pattern = np.array([probe], dtype=dtype).tobytes()
            hits.append({i for i in range(len(data)) if data.startswith(pattern, i)})
        common = hits[0] & hits[1]
        if len(common) != 1:
            raise ValueError(f'could not locate field {path} in the serialised template')
        return common.pop()

    @property
    def size(self) -> int:
        """Bytes per serialised message."""
        return self.base.size

    def encode(self, n: int, columns: dict[str, Sequence]) -> np.ndarray:
        """(n, size) uint8 array: the template with ``columns[path][i]`` written into row i."""
        out = np.tile(self.base, (n, 1))
        for path, values in columns.items():
            offset, dtype = self.fields[path]
            col = (
                np.ascontiguousarray(np.asarray(values, dtype=dtype))
                .view(np.uint8)
                .reshape(n, dtype.itemsize)
            )
            out[:, offset : offset + dtype.itemsize] = col
        return out

    def encode_bytes(self, n: int, columns: dict[str, Sequence]) -> list[bytes]:
        """As :meth:`encode`, one ``bytes`` object per message (for publish_raw / MCAP)."""
        return [row.tobytes() for row in self.encode(n, columns)]


def stamp_columns(stamps_ns: np.ndarray, prefix: str = 'header.stamp') -> dict[str, np.ndarray]:
    """``builtin_interfaces/Time`` columns (sec, nanosec) from integer nanoseconds."""
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    return {
        f'{prefix}.sec': stamps_ns // 1_000_000_000,
        f'{prefix}.nanosec': stamps_ns % 1_000_000_000,
    }
