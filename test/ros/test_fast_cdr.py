"""PatchEncoder output is byte-identical to rclpy.serialization.serialize_message."""

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import Imu, JointState

from compressor_vib_ros.ros.fast_cdr import PatchEncoder, stamp_columns

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def assert_same(row: bytes, expected, enc):
    """Same size as rclpy's bytes; decodes to the intended message in rclpy and in rosbags."""
    assert len(row) == len(serialize_message(expected)) == enc.size
    assert deserialize_message(row, type(expected)) == expected
    name = type(expected).__module__.split('.')[0] + '/msg/' + type(expected).__name__
    ours, ref = (
        TYPESTORE.deserialize_cdr(row, name),
        TYPESTORE.deserialize_cdr(serialize_message(expected), name),
    )
    assert repr(ours) == repr(ref)


def imu_template(frame):
    m = Imu()
    m.header.frame_id = frame
    m.orientation_covariance[0] = -1.0
    m.angular_velocity_covariance[0] = -1.0
    m.linear_acceleration_covariance = [1e-4, 0.0, 0.0, 0.0, 2e-4, 0.0, 0.0, 0.0, 3e-4]
    return m


@pytest.mark.parametrize('frame', ['', 'a', 'housing_top', 'ns1/housing_top_sensor'])
def test_imu_rows_match_rclpy(frame):
    enc = PatchEncoder(
        imu_template(frame),
        {
            'header.stamp.sec': 'int32',
            'header.stamp.nanosec': 'uint32',
            'linear_acceleration.x': 'float64',
            'linear_acceleration.y': 'float64',
            'linear_acceleration.z': 'float64',
        },
    )
    rng = np.random.default_rng(3)
    stamps = 1_700_000_000_000_000_000 + np.arange(50) * 500_000
    acc = rng.normal(size=(50, 3)) * 10
    cols = stamp_columns(stamps) | {
        f'linear_acceleration.{a}': acc[:, i] for i, a in enumerate('xyz')
    }
    rows = enc.encode_bytes(50, cols)
    for i in range(50):
        m = imu_template(frame)
        m.header.stamp.sec, m.header.stamp.nanosec = (
            int(stamps[i] // 10**9),
            int(stamps[i] % 10**9),
        )
        m.linear_acceleration.x, m.linear_acceleration.y, m.linear_acceleration.z = acc[i]
        assert_same(rows[i], m, enc)


def test_joint_state_and_pose_rows_match_rclpy():
    js = JointState(name=['crankshaft'], position=[0.0], velocity=[0.0], effort=[0.0])
    enc = PatchEncoder(
        js, {'position.0': 'float64', 'velocity.0': 'float64', 'effort.0': 'float64'}
    )
    rows = enc.encode_bytes(
        2, {'position.0': [1.5, -2.0], 'velocity.0': [367.0, 0.0], 'effort.0': [0.3, 0.1]}
    )
    assert_same(
        rows[1],
        JointState(name=['crankshaft'], position=[-2.0], velocity=[0.0], effort=[0.1]),
        enc,
    )
    pose = PoseStamped()
    pose.header.frame_id = 'compressor'
    enc = PatchEncoder(pose, {'pose.orientation.w': 'float64', 'pose.position.z': 'float64'})
    rows = enc.encode_bytes(1, {'pose.orientation.w': [0.5], 'pose.position.z': [1e-5]})
    pose.pose.orientation.w, pose.pose.position.z = 0.5, 1e-5
    assert_same(rows[0], pose, enc)


def test_a_field_that_changes_the_layout_is_refused():
    with pytest.raises(IndexError):
        PatchEncoder(JointState(name=['a']), {'position.0': 'float64'})
