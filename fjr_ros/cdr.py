"""CDR encoding and decoding of the message types fjr records, without rclpy.

XCDR1 little endian, as rmw_fastrtps on Jazzy: the encapsulation header 00 01 00 00, alignment
counted from its end. The encoders give exactly the message's bytes (zero padding); rclpy's
serialize_message gives the same apart from the padding, which it leaves uninitialised, and a
few trailing bytes of its buffer-size estimate. The decoders take what either writes (checked
against rclpy's serialize_message/deserialize_message in test_decode and test_recorder).
"""

from dataclasses import dataclass
import functools
import operator
import struct

from fjr_sim.markers import ADD

# The message types, as rosbag2 names them.
JOINT_STATE = 'sensor_msgs/msg/JointState'
FLOAT64_MULTI_ARRAY = 'std_msgs/msg/Float64MultiArray'
CLOCK = 'rosgraph_msgs/msg/Clock'
POINT_STAMPED = 'geometry_msgs/msg/PointStamped'
DIAGNOSTIC_ARRAY = 'diagnostic_msgs/msg/DiagnosticArray'
STRING = 'std_msgs/msg/String'
TF_MESSAGE = 'tf2_msgs/msg/TFMessage'
MARKER_ARRAY = 'visualization_msgs/msg/MarkerArray'

_ENCAPSULATION = b'\x00\x01\x00\x00'  # CDR_LE
_LITTLE_ENDIAN_CDR = (b'\x00\x01', b'\x00\x03')  # CDR_LE, PL_CDR_LE
_HEADER_SIZE = 4
_U32 = struct.Struct('<I')
_TIME = struct.Struct('<iI')
_DIM_TAIL = struct.Struct('<II')
_POINT = struct.Struct('<3d')
_POSE = struct.Struct('<7d')  # translation x, y, z, rotation x, y, z, w
_MARKER_KIND = struct.Struct('<3i')  # id, type, action
_COLOR = struct.Struct('<4f')  # r, g, b, a
_ZERO_TIME = _TIME.pack(0, 0)
_ZEROS = bytes(8)
_NS = 1_000_000_000

# diagnostic_msgs/msg/DiagnosticStatus levels fjr writes
OK, WARN, ERROR = 0, 1, 2


@dataclass(frozen=True)
class DiagnosticStatus:
    """One diagnostic_msgs/msg/DiagnosticStatus; `values` are (key, value) string pairs."""

    level: int
    name: str
    message: str = ''
    hardware_id: str = ''
    values: tuple[tuple[str, str], ...] = ()

    def __post_init__(self):
        if not 0 <= self.level <= 255:
            raise ValueError(f'DiagnosticStatus.level = {self.level!r}; allowed: 0 … 255 '
                             '(OK=0, WARN=1, ERROR=2, STALE=3)')


# Encoding ----------------------------------------------------------------------------------


def _pad(buf, alignment):
    """Zero-pad `buf` so that the payload (after the 4-byte header) length is a multiple."""
    pad = -(len(buf) - 4) % alignment
    if pad:
        buf += _ZEROS[:pad]


def _string(buf, text):
    data = text.encode('utf-8')
    _pad(buf, 4)
    buf += _U32.pack(len(data) + 1)
    buf += data
    buf += b'\x00'


def _string_sequence(buf, texts):
    _pad(buf, 4)
    buf += _U32.pack(len(texts))
    for text in texts:
        _string(buf, text)


def _float64_sequence(buf, values):
    n = len(values)
    _pad(buf, 4)
    buf += _U32.pack(n)
    if n:
        _pad(buf, 8)
        buf += struct.pack(f'<{n}d', *values)


def _time(stamp_ns):
    sec, nanosec = divmod(operator.index(stamp_ns), _NS)
    if not -2**31 <= sec < 2**31:
        raise ValueError(f'stamp {stamp_ns} ns is outside builtin_interfaces/Time (int32 sec)')
    return _TIME.pack(sec, nanosec)


def _header(stamp_ns, frame_id):
    buf = bytearray(_ENCAPSULATION)
    buf += _time(stamp_ns)
    _string(buf, frame_id)
    return buf


def _element_header(buf, stamp, frame_id):
    """A std_msgs/Header inside a sequence's element: aligned, `stamp` (packed), `frame_id`."""
    _pad(buf, 4)
    buf += stamp
    _string(buf, frame_id)


@functools.lru_cache(maxsize=64)
def _header_and_names(frame_id, names):
    """The JointState bytes after the stamp up to its position array (constant per trial)."""
    buf = bytearray(_ENCAPSULATION)
    buf += _ZEROS
    _string(buf, frame_id)
    _string_sequence(buf, names)
    return bytes(buf[12:])


def encode_joint_state(stamp_ns, name, position, velocity, effort, frame_id=''):
    """sensor_msgs/msg/JointState as CDR: header stamp [ns], joint names, SI values."""
    buf = bytearray(_ENCAPSULATION)
    buf += _time(stamp_ns)
    buf += _header_and_names(frame_id, tuple(name))
    _float64_sequence(buf, position)
    _float64_sequence(buf, velocity)
    _float64_sequence(buf, effort)
    return bytes(buf)


def encode_float64_multi_array(data, dims=(), data_offset=0):
    """std_msgs/msg/Float64MultiArray as CDR; `dims` are (label, size, stride) triples."""
    buf = bytearray(_ENCAPSULATION)
    buf += _U32.pack(len(dims))
    for label, size, stride in dims:
        _string(buf, label)
        _pad(buf, 4)
        buf += _DIM_TAIL.pack(size, stride)
    _pad(buf, 4)
    buf += _U32.pack(data_offset)
    _float64_sequence(buf, data)
    return bytes(buf)


def encode_string(text):
    """std_msgs/msg/String as CDR."""
    buf = bytearray(_ENCAPSULATION)
    _string(buf, text)
    return bytes(buf)


def encode_clock(clock_ns):
    """rosgraph_msgs/msg/Clock as CDR: the time `clock_ns` [ns]."""
    return _ENCAPSULATION + _time(clock_ns)


def encode_point_stamped(stamp_ns, x, y, z, frame_id=''):
    """geometry_msgs/msg/PointStamped as CDR: header stamp [ns], point (x, y, z) [m]."""
    buf = _header(stamp_ns, frame_id)
    _pad(buf, 8)
    buf += _POINT.pack(x, y, z)
    return bytes(buf)


def encode_tf_message(stamp_ns, frame_id, transforms):
    """tf2_msgs/msg/TFMessage as CDR: (child frame, (x, y, z), (qx, qy, qz, qw)) in frame_id.

    Every TransformStamped has the same stamp [ns] and parent frame.
    """
    buf = bytearray(_ENCAPSULATION)
    buf += _U32.pack(len(transforms))
    stamp = _time(stamp_ns)
    for child, translation, rotation in transforms:
        _element_header(buf, stamp, frame_id)
        _string(buf, child)
        _pad(buf, 8)
        buf += _POSE.pack(*translation, *rotation)
    return bytes(buf)


def encode_marker_array(stamp_ns, frame_id, markers):
    """visualization_msgs/msg/MarkerArray as CDR of (MarkerStyle, position, points) markers.

    fjr_sim.markers.MarkerStyle gives ns, id, type, scale and colour; position (x, y, z) [m] is
    the pose's (identity rotation); points a sequence of (x, y, z) [m]. Every marker is ADD in
    `frame_id` at stamp_ns, lifetime 0, not frame-locked, without per-point colours, texture,
    text or mesh.
    """
    buf = bytearray(_ENCAPSULATION)
    buf += _U32.pack(len(markers))
    stamp = _time(stamp_ns)
    for style, position, points in markers:
        _element_header(buf, stamp, frame_id)
        _string(buf, style.ns)
        _pad(buf, 4)
        buf += _MARKER_KIND.pack(style.id, style.type, ADD)
        _pad(buf, 8)
        buf += _POSE.pack(*position, 0.0, 0.0, 0.0, 1.0)
        buf += _POINT.pack(*style.scale)
        buf += _COLOR.pack(*style.color)
        buf += _ZERO_TIME  # lifetime
        buf.append(0)  # frame_locked
        _pad(buf, 4)
        buf += _U32.pack(len(points))
        if len(points):
            _pad(buf, 8)
            buf += struct.pack(f'<{3 * len(points)}d', *(v for p in points for v in p))
        _pad(buf, 4)
        buf += _U32.pack(0)  # colors
        _string(buf, '')  # texture_resource
        _pad(buf, 4)
        buf += _ZERO_TIME  # texture: sensor_msgs/CompressedImage header stamp
        _string(buf, '')  # its frame_id
        _string(buf, '')  # format
        _pad(buf, 4)
        buf += _U32.pack(0)  # data
        buf += _U32.pack(0)  # uv_coordinates
        _string(buf, '')  # text
        _string(buf, '')  # mesh_resource
        _string(buf, '')  # mesh_file.filename
        _pad(buf, 4)
        buf += _U32.pack(0)  # mesh_file.data
        buf.append(0)  # mesh_use_embedded_materials
    return bytes(buf)


def encode_diagnostic_array(stamp_ns, status, frame_id=''):
    """diagnostic_msgs/msg/DiagnosticArray as CDR from a sequence of DiagnosticStatus."""
    buf = _header(stamp_ns, frame_id)
    _pad(buf, 4)
    buf += _U32.pack(len(status))
    for item in status:
        buf.append(item.level)
        _string(buf, item.name)
        _string(buf, item.message)
        _string(buf, item.hardware_id)
        _pad(buf, 4)
        buf += _U32.pack(len(item.values))
        for key, value in item.values:
            _string(buf, key)
            _string(buf, value)
    return bytes(buf)


# Decoding ----------------------------------------------------------------------------------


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

    def u8(self):
        value = self.data[self.pos]
        self.pos += 1
        return value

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

    def stamp(self):
        """A builtin_interfaces/Time as integer nanoseconds."""
        self.align(4)
        sec, nanosec = _TIME.unpack_from(self.data, self.pos)
        self.pos += _TIME.size
        return sec * _NS + nanosec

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
        stamp = r.stamp()
        r.string()  # frame_id
        names = tuple(r.string() for _ in range(r.u32()))
        return stamp, names, r.float64s(), r.float64s(), r.float64s()
    except (struct.error, UnicodeDecodeError) as error:
        raise DecodeError(f'not a sensor_msgs/msg/JointState: {error}') from error


def decode_frame_id(data):
    """header.frame_id of a message that starts with a std_msgs/Header (a JointState)."""
    try:
        r = _Reader(data)
        r.stamp()
        return r.string()
    except (struct.error, UnicodeDecodeError) as error:
        raise DecodeError(f'no std_msgs/Header first: {error}') from error


def decode_clock(data):
    """rosgraph_msgs/msg/Clock → its time [ns]."""
    try:
        return _Reader(data).stamp()
    except struct.error as error:
        raise DecodeError(f'not a rosgraph_msgs/msg/Clock: {error}') from error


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


def decode_diagnostic_array(data):
    """diagnostic_msgs/msg/DiagnosticArray → (stamp [ns], tuple of DiagnosticStatus)."""
    try:
        r = _Reader(data)
        stamp = r.stamp()
        r.string()  # frame_id
        status = []
        for _ in range(r.u32()):
            level, name, message, hardware_id = r.u8(), r.string(), r.string(), r.string()
            values = tuple((r.string(), r.string()) for _ in range(r.u32()))
            status.append(DiagnosticStatus(level, name, message, hardware_id, values))
        return stamp, tuple(status)
    except (IndexError, struct.error, UnicodeDecodeError) as error:
        raise DecodeError(f'not a diagnostic_msgs/msg/DiagnosticArray: {error}') from error
