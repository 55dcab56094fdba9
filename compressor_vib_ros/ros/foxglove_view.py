"""Live view of the node in Foxglove without ROS tooling: a Foxglove WebSocket server
(foxglove-sdk).

``foxglove_bridge`` and ``rosbridge`` are not installable from the registries; this server runs
inside the node (``foxglove.enabled``) and offers one channel per topic, named by the topic's
full ROS name, with the type's ``ros2msg`` schema (the text the bag holds, from
:func:`~..bag.writer.message_definition`) and ``cdr`` encoding: Foxglove decodes the live
stream exactly as it decodes the bag. Every message is the CDR the node publishes, logged with
the instant it is published (ROS time, ns) as its log time; the header stamps inside are the
samples' own.

The view may thin out the accelerometer topics (``foxglove.imu_decimation``: every n-th Imu
message of each accelerometer); the ROS topics and the bag keep every sample. Nothing is
serialised when no client is subscribed to a channel. Open it in Foxglove with
"Open connection" -> ``ws://127.0.0.1:8765`` (host and port from the parameters).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import foxglove
from foxglove.websocket import WebSocketServer

from ..bag.writer import message_definition
from .parameters import FoxgloveSettings

IMU_TYPE = 'sensor_msgs/msg/Imu'


@dataclass
class _Channel:
    channel: foxglove.Channel
    every: int
    count: int = 0


class FoxgloveView:
    """A Foxglove WebSocket server mirroring topics; see the module docstring.

    :param settings: host, port, Imu decimation.
    :param topics: ``(full topic name, pkg/msg/Type)`` of every topic to offer.
    :param name: server name shown by Foxglove (the node's fully qualified name).
    :raises OSError: the server cannot bind ``host:port``.
    """

    def __init__(self, settings: FoxgloveSettings, topics: Sequence[tuple[str, str]], name: str):
        self._context = foxglove.Context()
        schemas: dict[str, foxglove.Schema] = {}
        self._channels: dict[str, _Channel] = {}
        for topic, msg_type in topics:
            if msg_type not in schemas:
                schemas[msg_type] = foxglove.Schema(
                    name=msg_type, encoding='ros2msg', data=message_definition(msg_type).encode()
                )
            channel = foxglove.Channel(
                topic, schema=schemas[msg_type], message_encoding='cdr', context=self._context
            )
            self._channels[topic] = _Channel(
                channel, settings.imu_decimation if msg_type == IMU_TYPE else 1
            )
        try:
            self._server: WebSocketServer | None = foxglove.start_server(
                name=name, host=settings.host, port=settings.port, context=self._context
            )
        except RuntimeError as exc:  # the SDK reports a bind failure as RuntimeError
            raise OSError(
                'Foxglove WebSocket server cannot listen on '
                f'{settings.host}:{settings.port}: {exc}'
            ) from exc

    @property
    def port(self) -> int:
        """The TCP port the server listens on (the chosen one when ``port`` was 0)."""
        return self._server.port

    def publish(self, topic: str, payloads: Sequence[bytes], log_time_ns: int) -> None:
        """Offer one topic's messages (CDR bytes) published at ``log_time_ns`` [ns]."""
        c = self._channels.get(topic)
        if c is None or not c.channel.has_sinks():
            return
        start = -c.count % c.every  # the next message due for the view
        c.count += len(payloads)
        log = c.channel.log
        for payload in payloads[start :: c.every]:
            log(payload, log_time=log_time_ns)

    def close(self) -> None:
        """Stop the server (clients are disconnected) and close the channels; idempotent."""
        if self._server is not None:
            self._server.stop()
            self._server = None
            for c in self._channels.values():
                c.channel.close()
