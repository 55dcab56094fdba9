"""The node's Foxglove WebSocket view, through a real WebSocket client speaking the Foxglove
protocol (issue 12, item 1): advertise, subscribe, binary message data decoded with the
advertised schema to the same values as the ROS messages.
"""

from __future__ import annotations

import asyncio
import json
import random
import socket
import struct
import time

import pytest
import rclpy
from helpers import Spinner
from mcap.records import Schema
from mcap_ros2.decoder import DecoderFactory
from rclpy.context import Context
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from sensor_msgs.msg import Imu
from std_msgs.msg import Bool
from websockets.asyncio.client import connect

from compressor_vib_ros.bag.writer import QOS_PROFILES, message_definition
from compressor_vib_ros.model.schema import ConfigError
from compressor_vib_ros.ros.node import CompressorVibNode

SUBPROTOCOL = 'foxglove.sdk.v1'  # what foxglove-sdk 0.30 accepts (GUIDE.md section 4)
MESSAGE_DATA = 0x01  # binary opcode: uint32 subscription id, uint64 log time, payload
DECIMATION = 4


@pytest.fixture(scope='module')
def live(tmp_path_factory):
    """The node with the view on (any free port, every 4th Imu), a probe subscribed to housing/imu
    keeping every sample, both spun; yields (node, probe).
    """
    ctx = Context()
    rclpy.init(context=ctx, domain_id=random.SystemRandom().randint(101, 200))
    params = {
        'bag.path': str(tmp_path_factory.mktemp('bag')),
        'motor_autostart': True,
        'status_period': 0.0,
        'diagnostics_period': 0.25,
        'foxglove.enabled': True,
        'foxglove.port': 0,
        'foxglove.imu_decimation': DECIMATION,
    }
    node = CompressorVibNode(
        context=ctx, parameter_overrides=[Parameter(k, value=v) for k, v in params.items()]
    )
    probe = Node('foxglove_probe', context=ctx)
    probe.imu = {}
    probe.create_subscription(
        Imu,
        node.full_names['housing/imu'],
        lambda m: probe.imu.__setitem__(m.header.stamp.sec * 10**9 + m.header.stamp.nanosec, m),
        QoSProfile(depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT),
    )
    probe.motor = probe.create_publisher(
        Bool, node.full_names['motor/enable'], QOS_PROFILES['reliable']
    )
    spinners = [Spinner(ctx, n) for n in (node, probe)]
    yield node, probe
    for spinner in spinners:
        spinner.stop()
    node.close()
    node.destroy_node()
    probe.destroy_node()
    ctx.try_shutdown()


async def session(port: int, topics: list[str], until, probe=None, timeout: float = 30.0):
    """Connect, collect the advertisements, subscribe to ``topics``, gather message data until
    ``until(messages)``; returns (server info, {topic: channel}, {topic: [(log time, payload)]}).
    """
    async with connect(f'ws://127.0.0.1:{port}', subprotocols=[SUBPROTOCOL], max_size=None) as ws:
        assert ws.subprotocol == SUBPROTOCOL
        info, channels = None, {}
        deadline = time.monotonic() + timeout
        while not (info and all(t in channels for t in topics)):
            frame = json.loads(await asyncio.wait_for(ws.recv(), deadline - time.monotonic()))
            if frame['op'] == 'serverInfo':
                info = frame
            elif frame['op'] == 'advertise':
                channels |= {c['topic']: c for c in frame['channels']}
        subs = {i + 1: t for i, t in enumerate(topics)}
        await ws.send(
            json.dumps(
                {
                    'op': 'subscribe',
                    'subscriptions': [
                        {'id': i, 'channelId': channels[t]['id']} for i, t in subs.items()
                    ],
                }
            )
        )
        if probe is not None:
            probe()
        got: dict[str, list] = {t: [] for t in topics}
        while not until(got):
            frame = await asyncio.wait_for(ws.recv(), deadline - time.monotonic())
            if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
                sub, log_time = struct.unpack_from('<IQ', frame, 1)
                got[subs[sub]].append((log_time, frame[13:]))
        return info, channels, got


def decoder(channel: dict):
    """Decode with the advertised schema, as Foxglove does (mcap-ros2-support's decoder)."""
    schema = Schema(
        id=1,
        name=channel['schemaName'],
        encoding=channel['schemaEncoding'],
        data=channel['schema'].encode(),
    )
    return DecoderFactory().decoder_for(channel['encoding'], schema)


def test_channels_mirror_every_topic_with_its_ros2msg_schema_and_cdr(live):
    node, _ = live
    expected = {
        node.full_names[t]: ty
        for t, ty in node.streams.topics()
        + node.diagnostics.topics()
        + [('motor/enable', 'std_msgs/msg/Bool'), ('line/frequency', 'std_msgs/msg/Float64')]
    }
    info, channels, _ = asyncio.run(session(node.foxglove.port, list(expected), lambda got: True))
    assert info['name'] == node.get_fully_qualified_name()
    assert {t: c['schemaName'] for t, c in channels.items()} == expected
    for topic, c in channels.items():
        assert (c['encoding'], c['schemaEncoding']) == ('cdr', 'ros2msg'), topic
        assert c['schema'] == message_definition(c['schemaName']), topic


def test_imu_decodes_to_the_ros_messages_and_is_decimated_for_the_view_only(live):
    node, probe = live
    topic = node.full_names['housing/imu']
    _, channels, got = asyncio.run(
        session(node.foxglove.port, [topic], lambda g: len(g[topic]) >= 400)
    )
    decode = decoder(channels[topic])
    views = [decode(payload) for _, payload in got[topic]]
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in views]
    assert all(b - a == DECIMATION * 500_000 for a, b in zip(stamps, stamps[1:])), (
        'every 4th 2 kHz sample'
    )
    ros_steps = sorted(probe.imu)[-200:]
    assert all(b - a == 500_000 for a, b in zip(ros_steps, ros_steps[1:])), (
        'the ROS topic keeps every sample'
    )
    time.sleep(0.5)
    matched = 0
    for log_time, view in zip((t for t, _ in got[topic]), views):
        stamp = view.header.stamp.sec * 10**9 + view.header.stamp.nanosec
        ros = probe.imu.get(stamp)
        if ros is None:
            continue  # best effort: the probe may have missed it
        matched += 1
        assert view.header.frame_id == ros.header.frame_id
        assert [
            view.linear_acceleration.x,
            view.linear_acceleration.y,
            view.linear_acceleration.z,
        ] == [ros.linear_acceleration.x, ros.linear_acceleration.y, ros.linear_acceleration.z]
        assert list(view.linear_acceleration_covariance) == list(
            ros.linear_acceleration_covariance
        )
        assert view.orientation_covariance[0] == ros.orientation_covariance[0] == -1.0
        assert (
            0 <= log_time - stamp < 1_000_000_000
        )  # logged when published: at or after its stamp
    assert matched >= 100  # the in-process best-effort probe may miss some on a loaded machine


def test_diagnostics_and_received_commands_reach_the_view(live):
    node, probe = live
    diag, motor = node.full_names['/diagnostics'], node.full_names['motor/enable']
    _, channels, got = asyncio.run(
        session(
            node.foxglove.port,
            [diag, motor],
            lambda g: len(g[diag]) >= 2 and g[motor],
            probe=lambda: probe.motor.publish(Bool(data=True)),
        )
    )
    (status,) = decoder(channels[diag])(got[diag][-1][1]).status
    keys = {kv.key: kv.value for kv in status.values}
    assert (
        status.name == f'{node.get_fully_qualified_name()}: virtual compressor'
        and 'speed_hz' in keys
    )
    assert decoder(channels[motor])(got[motor][0][1]).data is True


def _node(ctx, **params):
    return CompressorVibNode(
        context=ctx,
        parameter_overrides=[
            Parameter(k.replace('__', '.'), value=v)
            for k, v in (
                {'bag__enabled': False, 'status_period': 0.0, 'foxglove__enabled': True} | params
            ).items()
        ],
    )


def test_close_frees_the_port_and_a_taken_port_is_a_configuration_error():
    ctx = Context()
    rclpy.init(context=ctx, domain_id=random.SystemRandom().randint(101, 200))
    try:
        node = _node(ctx, foxglove__port=0)
        port = node.foxglove.port
        with socket.create_connection(('127.0.0.1', port), timeout=5.0):
            pass  # listening
        node.close()
        node.destroy_node()
        with pytest.raises(OSError):
            socket.create_connection(('127.0.0.1', port), timeout=5.0).close()
        with socket.socket() as taken:
            taken.bind(('127.0.0.1', 0))
            taken.listen()
            with pytest.raises(
                ConfigError, match='foxglove.host/port: .*cannot listen on 127.0.0.1:'
            ):
                _node(ctx, foxglove__port=taken.getsockname()[1])
    finally:
        ctx.try_shutdown()
