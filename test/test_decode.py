"""The fast CDR decoders against rclpy's own deserialization (the reference), exactly."""

import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from fjr_dlcc.decode import (
    DecodeError,
    decode_clock,
    decode_float64_multi_array,
    decode_joint_state,
)
from fjr_dlcc.recorder import encode_float64_multi_array, encode_joint_state


@pytest.mark.parametrize('seed', range(20))
def test_joint_state_round_trip(seed):
    """Decoding rclpy's serialization gives back every field bit for bit (random sizes/names)."""
    rng = np.random.default_rng(seed)
    n = int(rng.integers(0, 6))
    msg = JointState(name=[f'j{i}_' + 'é' * int(rng.integers(0, 3)) for i in range(n)],
                     position=rng.normal(size=n).tolist(), velocity=rng.normal(size=n).tolist(),
                     effort=rng.normal(size=int(rng.integers(0, 3))).tolist())
    msg.header.stamp.sec = int(rng.integers(0, 2**31 - 1))
    msg.header.stamp.nanosec = int(rng.integers(0, 10**9))
    msg.header.frame_id = 'base' * int(rng.integers(0, 3))
    for raw in (serialize_message(msg), encode_joint_state(
            msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec, msg.name, msg.position,
            msg.velocity, msg.effort, msg.header.frame_id)):
        stamp, names, position, velocity, effort = decode_joint_state(raw)
        assert stamp == msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec
        assert names == tuple(msg.name)
        assert position == tuple(msg.position)
        assert velocity == tuple(msg.velocity)
        assert effort == tuple(msg.effort)


@pytest.mark.parametrize('seed', range(20))
def test_float64_multi_array_round_trip(seed):
    """Decoding gives the data bit for bit, with or without layout dimensions."""
    rng = np.random.default_rng(seed)
    msg = Float64MultiArray(data=rng.normal(size=int(rng.integers(0, 5))).tolist())
    dims = [MultiArrayDimension(label='d' * i, size=i, stride=2 * i)
            for i in range(int(rng.integers(0, 3)))]
    msg.layout.dim = dims
    msg.layout.data_offset = int(rng.integers(0, 4))
    for raw in (serialize_message(msg), encode_float64_multi_array(
            msg.data, [(d.label, d.size, d.stride) for d in dims], msg.layout.data_offset)):
        assert decode_float64_multi_array(raw) == tuple(msg.data)


def test_garbage_is_refused():
    """Truncated or non-CDR bytes raise DecodeError instead of returning wrong values."""
    raw = serialize_message(JointState(name=['a'], position=[1.0]))
    with pytest.raises(DecodeError):
        decode_joint_state(raw[:10])
    with pytest.raises(DecodeError):
        decode_float64_multi_array(b'\x01\x00\x00\x00' + raw[4:])


def test_clock_round_trip():
    """The clock's time in ns, from rclpy's serialization (seeded random stamps)."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = int(rng.integers(0, 2**31 - 1)), int(
            rng.integers(0, 10**9))
        assert decode_clock(serialize_message(msg)) == msg.clock.sec * 10**9 + msg.clock.nanosec
