"""fjr_ros.cdr against rclpy's own serialization and rosbags' (the references), exactly.

Encoders: rclpy's deserialize_message reads our bytes back to the message, and they equal
rclpy's and rosbags' bytes but for padding. Decoders: every field back bit for bit, from rclpy's
serialize_message and from our encoders (seeded random values).
"""

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, KeyValue
from diagnostic_msgs.msg import DiagnosticStatus as RosDiagnosticStatus
from geometry_msgs.msg import Point, PointStamped
from mcap_ros2._dynamic import serialize_dynamic
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.typesys import Stores, get_typestore
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from visualization_msgs.msg import Marker, MarkerArray

from fjr_dlcc.recorder import message_definition
from fjr_ros.cdr import (
    DIAGNOSTIC_ARRAY,
    JOINT_STATE,
    MARKER_ARRAY,
    TF_MESSAGE,
    DecodeError,
    DiagnosticStatus,
    decode_clock,
    decode_command,
    decode_diagnostic_array,
    decode_joint_state,
    encode_clock,
    encode_diagnostic_array,
    encode_float64_multi_array,
    encode_joint_state,
    encode_marker_array,
    encode_point_stamped,
    encode_tf_message,
)
from fjr_sim.markers import MarkerStyle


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
    """Decoding gives the first label and the data bit for bit, with or without a layout."""
    rng = np.random.default_rng(seed)
    msg = Float64MultiArray(data=rng.normal(size=int(rng.integers(0, 5))).tolist())
    dims = [MultiArrayDimension(label='d' * i, size=i, stride=2 * i)
            for i in range(int(rng.integers(0, 3)))]
    msg.layout.dim = dims
    msg.layout.data_offset = int(rng.integers(0, 4))
    for raw in (serialize_message(msg), encode_float64_multi_array(
            msg.data, [(d.label, d.size, d.stride) for d in dims], msg.layout.data_offset)):
        assert decode_command(raw) == ((dims[0].label if dims else ''), tuple(msg.data))


def test_garbage_is_refused():
    """Truncated or non-CDR bytes raise DecodeError instead of returning wrong values."""
    raw = serialize_message(JointState(name=['a'], position=[1.0]))
    with pytest.raises(DecodeError):
        decode_joint_state(raw[:10])
    with pytest.raises(DecodeError):
        decode_command(b'\x01\x00\x00\x00' + raw[4:])
    with pytest.raises(DecodeError):
        decode_diagnostic_array(encode_diagnostic_array(0, [DiagnosticStatus(0, 'x')])[:12])


def test_clock_round_trip():
    """The clock's time in ns, from rclpy's serialization (seeded random stamps)."""
    rng = np.random.default_rng(0)
    for _ in range(50):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = int(rng.integers(0, 2**31 - 1)), int(
            rng.integers(0, 10**9))
        assert decode_clock(serialize_message(msg)) == msg.clock.sec * 10**9 + msg.clock.nanosec


def _random_status(rng):
    return tuple(DiagnosticStatus(
        level=int(rng.integers(0, 4)), name=_random_text(rng), message=_random_text(rng),
        hardware_id=_random_text(rng), values=tuple((_random_text(rng), _random_text(rng))
                                                    for _ in range(int(rng.integers(0, 3)))))
        for _ in range(int(rng.integers(0, 4))))


def _ros_diagnostic_array(stamp, status, frame):
    msg = DiagnosticArray(status=[
        RosDiagnosticStatus(level=bytes([s.level]), name=s.name, message=s.message,
                            hardware_id=s.hardware_id,
                            values=[KeyValue(key=a, value=b) for a, b in s.values])
        for s in status])
    msg.header.stamp, msg.header.frame_id = _time_msg(stamp), frame
    return msg


@pytest.mark.parametrize('seed', range(20))
def test_diagnostic_array_round_trip(seed):
    """Decoding ours and rclpy's bytes gives back the stamp and every status field."""
    rng = np.random.default_rng(seed)
    stamp, frame = int(rng.integers(0, 2**31 * 10**9)), _random_text(rng)
    status = _random_status(rng)
    for raw in (encode_diagnostic_array(stamp, status, frame),
                serialize_message(_ros_diagnostic_array(stamp, status, frame))):
        assert decode_diagnostic_array(raw) == (stamp, status)


# -- the encoders against rclpy and rosbags --------------------------------------------------

def _assert_same_cdr(ours, msg):
    """Compare our bytes with rclpy's serialisation of the same message `msg`.

    rclpy sizes its buffer by Fast-CDR's size estimate, an upper bound, so it can carry junk
    after the message, and it leaves alignment padding uninitialised. So: rclpy's decoder must
    read our bytes back to `msg` (every field at the place rclpy expects it), and every byte
    where rclpy's output differs from ours must be one of our zero padding bytes.
    """
    theirs = serialize_message(msg)
    assert ours[:4] == b'\x00\x01\x00\x00'
    assert len(ours) <= len(theirs) < len(ours) + 16
    assert deserialize_message(ours, type(msg)) == msg
    differing = [i for i in range(len(ours)) if ours[i] != theirs[i]]
    assert all(ours[i] == 0 for i in differing)


def _rosbags_again(store, raw, type_name):
    """`raw` as rosbags serializes what it decodes from it."""
    return bytes(store.serialize_cdr(store.deserialize_cdr(raw, type_name), type_name))


def _time_msg(ns):
    return Time(sec=ns // 10**9, nanosec=ns % 10**9)


def _random_text(rng, max_len=12):
    alphabet = [*'abcdefghijklmnopqrstuvwxyz_/0123456789 ', 'ü', 'µ', '→']
    return ''.join(rng.choice(alphabet, size=int(rng.integers(0, max_len + 1))))


def test_encoders_match_rclpy_and_rosbags_for_random_values():
    rng = np.random.default_rng(20240517)
    store = get_typestore(Stores.ROS2_JAZZY)
    for _ in range(200):
        stamp = int(rng.integers(0, 2**31 * 10**9))
        frame = _random_text(rng)
        n = int(rng.integers(0, 6))
        names = [_random_text(rng) for _ in range(n)]
        q, v, tau = (rng.normal(size=int(rng.integers(0, 6))) * 10.0 for _ in range(3))
        ours = encode_joint_state(stamp, names, q, v, tau, frame_id=frame)
        msg = JointState(name=names, position=q.tolist(), velocity=v.tolist(),
                         effort=tau.tolist())
        msg.header.stamp, msg.header.frame_id = _time_msg(stamp), frame
        _assert_same_cdr(ours, msg)
        assert ours == _rosbags_again(store, ours, JOINT_STATE)

        data = rng.normal(size=int(rng.integers(0, 8)))
        dims = [(_random_text(rng), int(rng.integers(0, 2**32)), int(rng.integers(0, 2**32)))
                for _ in range(int(rng.integers(0, 3)))]
        offset = int(rng.integers(0, 2**32))
        ours = encode_float64_multi_array(data, dims, data_offset=offset)
        msg = Float64MultiArray(data=data.tolist())
        msg.layout.dim = [MultiArrayDimension(label=a, size=b, stride=c) for a, b, c in dims]
        msg.layout.data_offset = offset
        _assert_same_cdr(ours, msg)

        ours = encode_clock(stamp)
        _assert_same_cdr(ours, Clock(clock=_time_msg(stamp)))

        x, y, z = rng.normal(size=3)
        ours = encode_point_stamped(stamp, x, y, z, frame_id=frame)
        msg = PointStamped()
        msg.header.stamp, msg.header.frame_id = _time_msg(stamp), frame
        msg.point.x, msg.point.y, msg.point.z = float(x), float(y), float(z)
        _assert_same_cdr(ours, msg)

        status = _random_status(rng)
        ours = encode_diagnostic_array(stamp, status, frame_id=frame)
        _assert_same_cdr(ours, _ros_diagnostic_array(stamp, status, frame))
        assert ours == _rosbags_again(store, ours, DIAGNOSTIC_ARRAY)


@pytest.mark.parametrize('seed', range(3))
def test_tf_message_matches_mcap_ros2_and_rosbags(seed):
    """encode_tf_message gives mcap-ros2-support's bytes; rosbags reads back every field.

    mcap-ros2-support serializes from the recorder's definition text of the type.
    """
    rng = np.random.default_rng(seed)
    names = [f'link{i}' for i in range(1, int(rng.integers(1, 7)) + 1)] + ['tip']
    transforms = [(name, rng.normal(size=3).tolist(), rng.normal(size=4).tolist())
                  for name in names]
    stamp = int(rng.integers(0, 10 ** 12))
    data = encode_tf_message(stamp, 'base_link', transforms)
    encode = serialize_dynamic(TF_MESSAGE, message_definition(TF_MESSAGE))[TF_MESSAGE]
    sec, nanosec = divmod(stamp, 10 ** 9)
    expected = encode({'transforms': [
        {'header': {'stamp': {'sec': sec, 'nanosec': nanosec}, 'frame_id': 'base_link'},
         'child_frame_id': name,
         'transform': {'translation': dict(zip('xyz', t)), 'rotation': dict(zip('xyzw', r))}}
        for name, t, r in transforms]})
    assert data == bytes(expected)
    message = get_typestore(Stores.ROS2_JAZZY).deserialize_cdr(data, TF_MESSAGE)
    for got, (name, t, r) in zip(message.transforms, transforms, strict=True):
        assert got.child_frame_id == name and got.header.frame_id == 'base_link'
        assert (got.header.stamp.sec, got.header.stamp.nanosec) == (sec, nanosec)
        tr, rot = got.transform.translation, got.transform.rotation
        assert [tr.x, tr.y, tr.z] == t and [rot.x, rot.y, rot.z, rot.w] == r


def _ros_marker_array(stamp, frame, markers):
    """The rclpy MarkerArray of encode_marker_array's (style, position, points) markers."""
    out = MarkerArray()
    for style, position, points in markers:
        m = Marker(ns=style.ns, id=style.id, type=style.type, action=Marker.ADD)
        m.header.stamp, m.header.frame_id = _time_msg(stamp), frame
        m.pose.position.x, m.pose.position.y, m.pose.position.z = position
        m.scale.x, m.scale.y, m.scale.z = style.scale
        m.color.r, m.color.g, m.color.b, m.color.a = style.color
        m.points = [Point(x=x, y=y, z=z) for x, y, z in points]
        out.markers.append(m)
    return out


@pytest.mark.parametrize('seed', range(5))
def test_marker_array_matches_rclpy_and_rosbags(seed):
    """encode_marker_array gives rclpy's MarkerArray bytes (but padding) and rosbags' bytes.

    rclpy reads our bytes back to the same message; rosbags decodes and re-encodes them equal.
    Seeded random markers; the colours are float32 values (the field's type), so exact.
    """
    rng = np.random.default_rng(seed)
    markers = []
    for _ in range(int(rng.integers(1, 4))):
        style = MarkerStyle(_random_text(rng), int(rng.integers(-2**31, 2**31)),
                            int(rng.integers(0, 13)), tuple(rng.normal(size=3).tolist()),
                            tuple(rng.random(4).astype(np.float32).tolist()))
        points = [tuple(p) for p in rng.normal(size=(int(rng.integers(0, 5)), 3)).tolist()]
        markers.append((style, tuple(rng.normal(size=3).tolist()), points))
    stamp, frame = int(rng.integers(0, 2**31 * 10**9)), _random_text(rng)
    ours = encode_marker_array(stamp, frame, markers)
    _assert_same_cdr(ours, _ros_marker_array(stamp, frame, markers))
    store = get_typestore(Stores.ROS2_JAZZY)
    assert ours == _rosbags_again(store, ours, MARKER_ARRAY)
