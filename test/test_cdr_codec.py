"""The per-message JointState codec of the nodes' 1 kHz streams against rclpy's own
serialisation (the independent route): every message it writes reads back through rclpy as
written, and it reads every JointState as rclpy does — its own layout by struct, any other (other
names or lengths, a frame_id, an effort) in full."""

import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState

from vehicle_passenger.interfaces import CHASSIS_JOINTS, PASSENGER_JOINTS, ROAD_JOINTS
from vehicle_passenger.recording.cdr import JointStateCodec

pytestmark = pytest.mark.ros  # (rclpy's serialisation, no graph)

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)
stamps = st.tuples(st.integers(-2**31, 2**31 - 1), st.integers(0, 2**32 - 1))


def same(a, b) -> bool:
    """Equal value by value, NaN equal to NaN and -0.0 told from 0.0 (bit for bit)."""
    return len(a) == len(b) and all(
        (math.isnan(x) and math.isnan(y)) or (x == y and math.copysign(1, x) == math.copysign(1, y))
        for x, y in zip(a, b))


@pytest.mark.parametrize("joints", [ROAD_JOINTS, CHASSIS_JOINTS, PASSENGER_JOINTS])
@given(stamp=stamps, values=st.lists(floats, min_size=4, max_size=4))
@settings(max_examples=200, deadline=None)
def test_encoded_messages_read_back_through_rclpy(joints, stamp, values):
    codec = JointStateCodec(joints)
    data = codec.encode(*stamp, values[:2], values[2:])
    msg = deserialize_message(data, JointState)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == stamp
    assert msg.header.frame_id == ""
    assert msg.name == list(joints)
    assert same(msg.position, values[:2]) and same(msg.velocity, values[2:])
    assert len(msg.effort) == 0


names = st.lists(st.text(min_size=0, max_size=12), min_size=0, max_size=4)


@given(stamp=stamps, frame=st.text(max_size=8), joint_names=names,
       position=st.lists(floats, max_size=4), velocity=st.lists(floats, max_size=4),
       effort=st.lists(floats, max_size=3))
@settings(max_examples=300, deadline=None)
def test_any_joint_state_decodes_as_rclpy_reads_it(stamp, frame, joint_names, position,
                                                   velocity, effort):
    codec = JointStateCodec(CHASSIS_JOINTS)
    msg = JointState(name=joint_names, position=position, velocity=velocity, effort=effort)
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    msg.header.frame_id = frame
    data = serialize_message(msg)
    sample = codec.decode(data)
    read = deserialize_message(data, JointState)  # (a ROS string ends at a NUL)
    assert (sample.sec, sample.nanosec) == stamp
    assert list(sample.names) == read.name
    assert same(sample.position, position) and same(sample.velocity, velocity)


@given(stamp=stamps, values=st.lists(floats, min_size=4, max_size=4))
@settings(max_examples=100, deadline=None)
def test_the_streams_own_layout_decodes_without_rclpy(stamp, values):
    """Messages of the codec's layout, written by rclpy (uninitialised padding), are read by
    struct: the full deserialisation is not called."""
    import rclpy.serialization

    codec = JointStateCodec(CHASSIS_JOINTS)
    msg = JointState(name=list(CHASSIS_JOINTS), position=values[:2], velocity=values[2:])
    msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
    data = serialize_message(msg)
    original = rclpy.serialization.deserialize_message
    rclpy.serialization.deserialize_message = None  # a call would raise TypeError
    try:
        sample = codec.decode(data)
    finally:
        rclpy.serialization.deserialize_message = original
    assert (sample.sec, sample.nanosec) == stamp
    assert tuple(sample.names) == CHASSIS_JOINTS
    assert same(sample.position, values[:2]) and same(sample.velocity, values[2:])
