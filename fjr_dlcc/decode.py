"""Fast CDR decoders of the message types the supervisor reads back every control step.

Little-endian CDR with the 4-byte encapsulation header; alignment counts from its end. Checked
against rclpy's deserialize_message in test_decode.
"""

import struct

_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_HEADER_SIZE = 4
_LITTLE_ENDIAN_CDR = (b'\x00\x01', b'\x00\x03')


class DecodeError(ValueError):
    """The bytes are not the CDR of the expected message."""


class _Reader:
    __slots__ = ('data', 'pos')

    def __init__(self, data):
        if bytes(data[:2]) not in _LITTLE_ENDIAN_CDR:
            raise DecodeError(f'not little-endian CDR (encapsulation {bytes(data[:4]).hex()})')
        self.data, self.pos = data, _HEADER_SIZE

    def align(self, n):
        self.pos += -(self.pos - _HEADER_SIZE) % n

    def u32(self):
        self.align(4)
        (value,) = _U32.unpack_from(self.data, self.pos)
        self.pos += 4
        return value

    def string(self):
        size = self.u32()
        text = bytes(self.data[self.pos:self.pos + size - 1]).decode('utf-8')
        self.pos += size
        return text

    def float64s(self):
        count = self.u32()
        if count:
            self.align(8)
        values = struct.unpack_from(f'<{count}d', self.data, self.pos)
        self.pos += 8 * count
        return values


def decode_joint_state(data):
    """sensor_msgs/msg/JointState → (stamp [ns], names, position, velocity, effort)."""
    try:
        r = _Reader(data)
        sec, nanosec = _TIME.unpack_from(data, r.pos)
        r.pos += _TIME.size
        r.string()  # frame_id
        names = tuple(r.string() for _ in range(r.u32()))
        return sec * 1_000_000_000 + nanosec, names, r.float64s(), r.float64s(), r.float64s()
    except (struct.error, UnicodeDecodeError) as error:
        raise DecodeError(f'not a sensor_msgs/msg/JointState: {error}') from error


def decode_clock(data):
    """rosgraph_msgs/msg/Clock → its time [ns]."""
    try:
        _Reader(data)
        sec, nanosec = _TIME.unpack_from(data, _HEADER_SIZE)
    except struct.error as error:
        raise DecodeError(f'not a rosgraph_msgs/msg/Clock: {error}') from error
    return sec * 1_000_000_000 + nanosec


def decode_command(data):
    """std_msgs/msg/Float64MultiArray → (label of its first layout dimension or '', its data).

    The label is the tag fjr's controller puts on its commands (fjr_controller.node).
    """
    try:
        r = _Reader(data)
        labels = []
        for _ in range(r.u32()):  # layout.dim: label, size, stride
            labels.append(r.string())
            r.u32()
            r.u32()
        r.u32()  # layout.data_offset
        return (labels[0] if labels else ''), r.float64s()
    except (struct.error, UnicodeDecodeError) as error:
        raise DecodeError(f'not a std_msgs/msg/Float64MultiArray: {error}') from error


def decode_float64_multi_array(data):
    """std_msgs/msg/Float64MultiArray → its data (the layout is skipped)."""
    return decode_command(data)[1]
