"""Reading our bags back: every message of a ``.mcap`` file or bag directory, deserialised with
rclpy into its ROS message class, with its channel's topic, its type and its ``log_time``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterator

import yaml
from mcap.reader import make_reader
from rclpy.serialization import deserialize_message

from .inspect import finished
from .metadata import message_class


def bag_files(path: str | Path) -> list[Path]:
    """The ``.mcap`` files of a file or bag directory, in rosbag2 order (``_<i>`` index)."""
    path = Path(path)
    if path.is_dir():
        files = sorted(path.glob('*.mcap'), key=lambda p: (len(p.stem), p.stem))
        if not files:
            raise ValueError(f'{path}: no .mcap files in this directory')
        return files
    if not path.exists():
        raise FileNotFoundError(f'{path} does not exist')
    return [path]


def read_messages(path: str | Path) -> Iterator[tuple[str, str, object, int]]:
    """(topic, type, message, log_time [ns]) of every message, file by file, each file's
    messages in the order written. A file cut short by a kill (no summary) raises ValueError
    naming the ``repair`` command that finishes it.
    """
    classes: dict[str, type] = {}
    for file in bag_files(path):
        if not finished(file):
            raise ValueError(
                f'{file} ends without a summary (cut short by a kill?): '
                f'`compressor-vib repair {file}` finishes it'
            )
        with file.open('rb') as f:
            for schema, channel, message in make_reader(f).iter_messages(log_time_order=False):
                cls = classes.get(schema.name) or classes.setdefault(
                    schema.name, message_class(schema.name)
                )
                yield (
                    channel.topic,
                    schema.name,
                    deserialize_message(message.data, cls),
                    message.log_time,
                )


def custom_data(path: str | Path) -> dict[str, str]:
    """``custom_data`` of the ``rosbag2`` metadata record of a bag's first file
    ({} without one).
    """
    with bag_files(path)[0].open('rb') as f:
        for record in make_reader(f).iter_metadata():
            if record.name == 'rosbag2':
                info = yaml.safe_load(record.metadata.get('serialized_metadata', '')) or {}
                return dict(info.get('custom_data') or {})
    return {}
