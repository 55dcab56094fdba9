"""The node's line/frequency subscription is raw (CDR bytes): ros/interfaces.float64_data reads
the value rclpy would have deserialised, for every double (NaN and infinities included: the node
must see them to refuse them), in either byte order.
"""

import math
import struct

import pytest
from rclpy.serialization import serialize_message
from std_msgs.msg import Float64

from compressor_vib_ros.ros.interfaces import float64_data

VALUES = [60.0, 0.0, -0.0, 1.0, 400.0, 400.0000001, -5.0, 1e-300, math.inf, -math.inf]


@pytest.mark.parametrize('value', VALUES)
def test_the_value_of_rclpys_own_bytes(value):
    got = float64_data(serialize_message(Float64(data=value)))
    assert got == value and math.copysign(1.0, got) == math.copysign(1.0, value)


def test_nan_stays_nan():
    assert math.isnan(float64_data(serialize_message(Float64(data=math.nan))))


def test_big_endian_and_xcdr2_headers():
    assert float64_data(b'\x00\x00\x00\x00' + struct.pack('>d', 61.5)) == 61.5
    assert float64_data(b'\x00\x07\x00\x00' + struct.pack('<d', 59.25)) == 59.25
    assert float64_data(b'\x00\x06\x00\x00' + struct.pack('>d', 58.0)) == 58.0
