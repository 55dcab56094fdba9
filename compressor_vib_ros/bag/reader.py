"""Reading our bags back: every message of a ``.mcap`` file or bag directory, deserialised with
rclpy into its ROS message class, with its channel's topic and its ``log_time``."""
from __future__ import annotations

from pathlib import Path
from typing import Iterator

from mcap.reader import make_reader
from rclpy.serialization import deserialize_message

from .writer import message_class


def bag_files(path: str | Path) -> list[Path]:
    """The ``.mcap`` files of a bag: the file itself, or every one in a bag directory, in order."""
    path = Path(path)
    return sorted(path.glob('*.mcap')) if path.is_dir() else [path]


def read_messages(path: str | Path) -> Iterator[tuple[str, object, int]]:
    """(topic, message, log_time [ns]) of every message, file by file in the order written."""
    for file in bag_files(path):
        with open(file, 'rb') as fh:
            for schema, channel, message in make_reader(fh).iter_messages():
                yield channel.topic, deserialize_message(message.data, message_class(schema.name)), message.log_time
