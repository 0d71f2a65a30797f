"""Write one trial's recording as a rosbag2 folder (metadata.yaml + MCAP), without ROS.

Layout, as `ros2 bag record -s mcap` writes it on Jazzy (docs/design.md §2)::

    <dir>/metadata.yaml          rosbag2_bagfile_information, version 9
    <dir>/<dirname>_0.mcap       profile 'ros2', schemas 'ros2msg', messages 'cdr'

The MCAP chunks are zstd-compressed (Foxglove, rosbag2 and rosbags all read zstd chunks).
Schemas hold the complete message definition the way rosbag2's LocalMessageDefinitionSource
concatenates it, and channels carry rosbag2's metadata keys `offered_qos_profiles` and
`topic_type_hash`. The trial's reproduction metadata goes into `custom_data` of metadata.yaml
and into an MCAP Metadata record named 'fjr'; the bag metadata is also stored in the MCAP
Metadata record 'rosbag2' (key 'serialized_metadata'), as rosbag2 does, so the .mcap alone is
self-describing.

Crash safety: the folder is written as `<dir>.partial-<pid>` beside `<dir>` and renamed to `<dir>`
(one rename(2), atomic) only once the MCAP file is finished and metadata.yaml written, so a
process killed at any instant leaves either the complete recording or that temporary folder,
which `remove_partial_recordings` deletes (only folders of this naming pattern whose writer is
gone). That covers a killed process, not a power loss (nothing is fsynced). A write that fails
(a full disk) raises fjr_sim.files.WriteError naming the recording and what to do.

The messages come already CDR-serialised (fjr_ros.cdr encodes fjr's message types without
rclpy).
"""

from dataclasses import dataclass
import functools
import json
import operator
import os
from pathlib import Path
import re
import shutil
import sys

from mcap.writer import CompressionType, Writer
import yaml

from fjr_sim import __version__, files

STORAGE_IDENTIFIER = 'mcap'
ROS_DISTRO = 'jazzy'
BAG_VERSION = 9
PROFILE = 'ros2'
SCHEMA_ENCODING = 'ros2msg'
MESSAGE_ENCODING = 'cdr'
LIBRARY = f'fjr {__version__} (fjr_dlcc.recorder, mcap python writer)'
METADATA_NAME = 'fjr'
ERROR_KEY = 'recording_error'
CHUNK_SIZE = 1024 * 1024  # bytes of uncompressed records per chunk
PARTIAL = re.compile(r'^(?P<name>.+)\.partial-(?P<pid>\d+)$')  # a recording being written


# ---------------------------------------------------------------------------------------------
# QoS, serialised as rosbag2 (Jazzy, metadata version 9) does.
# ---------------------------------------------------------------------------------------------

INFINITE_DURATION = (9223372036, 854775807)  # RMW_DURATION_INFINITE as (sec, nsec)

_HISTORY = ('system_default', 'keep_last', 'keep_all', 'unknown')
_RELIABILITY = ('system_default', 'reliable', 'best_effort', 'best_available', 'unknown')
_DURABILITY = ('system_default', 'transient_local', 'volatile', 'best_available', 'unknown')
_LIVELINESS = ('system_default', 'automatic', 'manual_by_topic', 'best_available', 'unknown')


@dataclass(frozen=True)
class QosProfile:
    """An offered QoS profile with rosbag2's (rmw's) policy names; durations are (sec, nsec).

    The defaults are rclpy's default publisher profile (keep_last 10, reliable, volatile) with
    deadline, lifespan and lease duration infinite, which is how Jazzy's rmw reports an
    unspecified duration of a discovered publisher.
    """

    history: str = 'keep_last'
    depth: int = 10
    reliability: str = 'reliable'
    durability: str = 'volatile'
    deadline: tuple[int, int] = INFINITE_DURATION
    lifespan: tuple[int, int] = INFINITE_DURATION
    liveliness: str = 'automatic'
    liveliness_lease_duration: tuple[int, int] = INFINITE_DURATION
    avoid_ros_namespace_conventions: bool = False

    def __post_init__(self):
        for field, allowed in (('history', _HISTORY), ('reliability', _RELIABILITY),
                               ('durability', _DURABILITY), ('liveliness', _LIVELINESS)):
            value = getattr(self, field)
            if value not in allowed:
                raise ValueError(f'QosProfile.{field} = {value!r}; allowed: {allowed}')
        if not 0 <= self.depth < 2**32:
            raise ValueError(f'QosProfile.depth = {self.depth!r}; allowed: 0 … 2**32 − 1')
        for field in ('deadline', 'lifespan', 'liveliness_lease_duration'):
            sec, nsec = getattr(self, field)
            if not (0 <= sec < 2**63 and 0 <= nsec < 2**63):
                raise ValueError(f'QosProfile.{field} = {(sec, nsec)!r}; need sec, nsec ≥ 0')

    def to_dict(self):
        """The profile as the mapping rosbag2 writes (keys in rosbag2's order)."""
        return {
            'history': self.history,
            'depth': self.depth,
            'reliability': self.reliability,
            'durability': self.durability,
            'deadline': _duration_dict(self.deadline),
            'lifespan': _duration_dict(self.lifespan),
            'liveliness': self.liveliness,
            'liveliness_lease_duration': _duration_dict(self.liveliness_lease_duration),
            'avoid_ros_namespace_conventions': self.avoid_ros_namespace_conventions,
        }


DEFAULT_QOS = QosProfile()


def _duration_dict(duration):
    sec, nsec = duration
    return {'sec': sec, 'nsec': nsec}


def qos_profiles_yaml(profiles):
    """The channel-metadata text `offered_qos_profiles`, byte for byte as yaml-cpp emits it.

    rosbag2 stores `YAML::Dump` of the profile sequence (block style, two-space indent, no
    trailing newline); an empty sequence is '[]'.
    """
    if not profiles:
        return '[]'
    lines = []
    for profile in profiles:
        first = True
        for key, value in profile.to_dict().items():
            lead = '- ' if first else '  '
            first = False
            if isinstance(value, dict):
                lines.append(f'{lead}{key}:')
                lines.extend(f'    {k}: {v}' for k, v in value.items())
            elif isinstance(value, bool):
                lines.append(f'{lead}{key}: {"true" if value else "false"}')
            else:
                lines.append(f'{lead}{key}: {value}')
    return '\n'.join(lines)


# ---------------------------------------------------------------------------------------------
# Message definitions and type hashes from the installed share/<pkg>/msg/<Type>.msg/.json.
# ---------------------------------------------------------------------------------------------

class MessageDefinitionNotFoundError(LookupError):
    """The .msg or .json file of a message type is not installed where we look."""


_TYPE_NAME = re.compile(r'^([A-Za-z0-9_]+)/(?:msg/)?([A-Za-z0-9_]+)$')
# rosbag2_cpp local_message_definition_source.cpp: field types of a .msg ("pkg/Type" in
# "pkg/Type[] name"), dependencies sorted as in its std::set.
_MSG_FIELD_TYPE = re.compile(r'(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+')
_PRIMITIVE_TYPES = frozenset((
    'bool', 'byte', 'char', 'float32', 'float64', 'int8', 'uint8', 'int16', 'uint16', 'int32',
    'uint32', 'int64', 'uint64', 'string'))
_DELIMITER = '=' * 80 + '\n'
_MAX_DEPTH = 50  # ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH


def _split_type(type_name):
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise ValueError(f'message type {type_name!r} is not of the form pkg/msg/Type')
    return match.group(1), match.group(2)


def share_directories():
    """Where message packages are looked for: $AMENT_PREFIX_PATH/share…, then sys.prefix/share."""
    prefixes = [p for p in os.environ.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    prefixes.append(sys.prefix)
    return [Path(p) / 'share' for p in dict.fromkeys(prefixes)]


def _interface_file(type_name, suffix):
    package, name = _split_type(type_name)
    looked = []
    for share in share_directories():
        path = share / package / 'msg' / f'{name}{suffix}'
        if path.is_file():
            return path
        looked.append(str(path))
    raise MessageDefinitionNotFoundError(
        f'no {suffix} file for message type {type_name!r}; looked for ' + ', '.join(looked)
        + f'. Install the {package} package or add its prefix to AMENT_PREFIX_PATH.')


# Message types fjr records that the installed wheels lack: their .msg text (ROS 2 Jazzy's).
KNOWN_DEFINITIONS = {
    'tf2_msgs/msg/TFMessage': 'geometry_msgs/TransformStamped[] transforms\n',
}


@functools.cache
def _msg_text(type_name):
    package, name = _split_type(type_name)
    try:
        return _interface_file(type_name, '.msg').read_bytes().decode('utf-8')
    except MessageDefinitionNotFoundError:
        known = KNOWN_DEFINITIONS.get(f'{package}/msg/{name}')
        if known is None:
            raise
        return known


def _msg_dependencies(text, package):
    deps = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        field_type = match.group(1)
        if field_type in _PRIMITIVE_TYPES:
            continue
        deps.add(field_type if '/' in field_type else f'{package}/{field_type}')
    return sorted(deps)


@functools.cache
def message_definition(type_name):
    """Complete 'ros2msg' definition of `type_name` ('pkg/msg/Type'), as rosbag2 Jazzy writes it.

    The type's .msg text comes first; each nested type follows once, depth first in sorted order,
    after a line of 80 '=' and a line 'MSG: <name as written in the referring .msg>' (so
    'MSG: std_msgs/Header', as rosbag2 writes it).
    """
    seen = set()

    def append(name, depth):
        if depth <= 0:
            raise RecursionError(f'nesting too deep resolving the definition of {type_name!r}')
        text = _msg_text(name)
        parts = [text]
        for dep in _msg_dependencies(text, _split_type(name)[0]):
            if dep not in seen:
                seen.add(dep)
                parts.append(f'\n{_DELIMITER}MSG: {dep}\n')
                parts.append(append(dep, depth - 1))
        return ''.join(parts)

    return append(type_name, _MAX_DEPTH)


@functools.cache
def type_description_hash(type_name):
    """The RIHS01 type hash of `type_name` from the installed <Type>.json (rosidl's output)."""
    package, name = _split_type(type_name)
    canonical = f'{package}/msg/{name}'
    if canonical in KNOWN_DEFINITIONS:
        try:
            path = _interface_file(canonical, '.json')
        except MessageDefinitionNotFoundError:
            return ''  # not installed: rosbag2 then reads the type from the schema alone
    else:
        path = _interface_file(canonical, '.json')
    hashes = json.loads(path.read_text(encoding='utf-8')).get('type_hashes', [])
    for entry in hashes:
        if entry.get('type_name') == canonical:
            return entry['hash_string']
    raise MessageDefinitionNotFoundError(f'{path} holds no type hash for {canonical!r}')


# ---------------------------------------------------------------------------------------------
# The writer.
# ---------------------------------------------------------------------------------------------

@dataclass
class _Topic:
    name: str
    type_name: str
    qos: QosProfile
    type_hash: str
    channel_id: int
    message_count: int = 0


def _check_custom_data(custom_data):
    for key, value in custom_data.items():
        if not isinstance(key, str) or not isinstance(value, str):
            raise TypeError(
                f'custom_data must map str to str; got {key!r}: {type(value).__name__} '
                f'{value!r} (format the value yourself, e.g. with json.dumps)')


def partial_directory(directory, pid=None):
    """Where BagWriter writes `directory` until it is complete: `<directory>.partial-<pid>`."""
    directory = Path(directory)
    return directory.with_name(f'{directory.name}.partial-{os.getpid() if pid is None else pid}')


def remove_partial_recordings(parent):
    """Delete the temporary folders of recordings whose writer is gone in `parent`; their paths.

    Only folders named `<name>.partial-<pid>` (BagWriter's pattern) holding nothing but what
    BagWriter writes (`<name>_0.mcap`, metadata.yaml), and whose process is gone
    (fjr_sim.files.writer_gone: no such pid, or its pid reused by a later process) or is this
    one (a writer of this process closes its folder before returning).
    """
    removed = []
    parent = Path(parent)
    if not parent.is_dir():
        return removed
    for folder in sorted(parent.iterdir()):
        match = PARTIAL.match(folder.name)
        if match is None or not folder.is_dir() or folder.is_symlink():
            continue
        pid = int(match['pid'])
        if pid != os.getpid() and not files.writer_gone(pid, folder):
            continue
        expected = {f'{match["name"]}_0.mcap', 'metadata.yaml'}
        if any(p.name not in expected or not p.is_file() for p in folder.iterdir()):
            continue
        shutil.rmtree(folder)
        removed.append(folder)
    return removed


class BagWriter:
    """Write one recording: `<directory>/metadata.yaml` and `<directory>/<name>_0.mcap`.

    The files are written into `partial_directory(directory)` and the folder renamed to
    `directory` when the recording is closed complete. Use as a context manager; leaving the
    block closes the recording, also on an exception, in which case
    `custom_data['recording_error']` names it and the exception propagates::

        with BagWriter(bags / 'trial_007', {'method': 'dlcc', 'payload_kg': '1.5'}) as bag:
            bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
            bag.write('/joint_states', cdr.encode_joint_state(t_ns, names, q, v, tau), t_ns)
            bag.update_custom_data({'verdict': 'feasible'})

    Times are integer nanoseconds (log time = rosbag2's receive time).
    """

    def __init__(self, directory, custom_data=None, *, chunk_size=CHUNK_SIZE):
        self.directory = Path(directory)
        self.mcap_path = self.directory / f'{self.directory.name}_0.mcap'
        self.metadata_path = self.directory / 'metadata.yaml'
        custom_data = dict(custom_data or {})
        _check_custom_data(custom_data)
        self.custom_data = custom_data
        for path in (self.mcap_path, self.metadata_path):
            if path.exists():
                raise FileExistsError(f'{path} exists; a recording is never overwritten')
        self._partial = partial_directory(self.directory)
        self._topics = {}
        self._schemas = {}
        self._start_ns = None
        self._end_ns = None
        self._count = 0
        self._closed = False
        with self._writing():
            self.directory.parent.mkdir(parents=True, exist_ok=True)
            self._partial.mkdir()
            self._stream = open(self._partial / self.mcap_path.name, 'wb')  # closed in close()
            self._mcap = Writer(self._stream, chunk_size=chunk_size,
                                compression=CompressionType.ZSTD)
            self._mcap.start(profile=PROFILE, library=LIBRARY)

    def _writing(self):
        """An OSError inside becomes a WriteError naming this recording (fjr_sim.files)."""
        return files.writing(self.directory)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is not None and not self._closed:
            self.custom_data[ERROR_KEY] = f'{exc_type.__name__}: {exc}'
        self.close()
        return False

    def add_topic(self, name, type_name, qos=DEFAULT_QOS):
        """Declare topic `name` of message type `type_name` ('sensor_msgs/msg/JointState').

        Looks up the type's definition and hash (MessageDefinitionNotFoundError if the type is
        not installed) and registers its MCAP schema and channel.
        """
        self._check_open()
        if name in self._topics:
            raise ValueError(f'topic {name!r} was already added')
        package, short = _split_type(type_name)
        type_name = f'{package}/msg/{short}'
        type_hash = type_description_hash(type_name)
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            definition = message_definition(type_name).encode('utf-8')
            with self._writing():
                schema_id = self._mcap.register_schema(type_name, SCHEMA_ENCODING, definition)
            self._schemas[type_name] = schema_id
        with self._writing():
            channel_id = self._mcap.register_channel(
                topic=name, message_encoding=MESSAGE_ENCODING, schema_id=schema_id,
                metadata={'offered_qos_profiles': qos_profiles_yaml([qos]),
                          'topic_type_hash': type_hash})
        self._topics[name] = _Topic(name, type_name, qos, type_hash, channel_id)

    def write(self, name, data, log_time_ns, publish_time_ns=None):
        """Append one CDR-serialised message `data` on topic `name` at `log_time_ns` [ns]."""
        topic = self._topics.get(name)
        if topic is None:
            self._check_open()
            raise ValueError(f'topic {name!r} was not added; call add_topic({name!r}, type) first')
        log_time_ns = operator.index(log_time_ns)
        publish_time_ns = log_time_ns if publish_time_ns is None else operator.index(
            publish_time_ns)
        if log_time_ns < 0 or publish_time_ns < 0:
            raise ValueError(f'times must be ≥ 0 ns; got log {log_time_ns}, '
                             f'publish {publish_time_ns} on {name!r}')
        self._check_open()
        try:  # not `with self._writing()`: this is the hot path
            self._mcap.add_message(topic.channel_id, log_time_ns, data, publish_time_ns)
        except OSError as error:
            raise files.write_error(error, self.directory) from error
        topic.message_count += 1
        self._count += 1
        if self._start_ns is None:
            self._start_ns = self._end_ns = log_time_ns
        elif log_time_ns < self._start_ns:
            self._start_ns = log_time_ns
        elif log_time_ns > self._end_ns:
            self._end_ns = log_time_ns

    def update_custom_data(self, items):
        """Add or replace custom_data entries (str → str), e.g. the verdict once it is known."""
        self._check_open()
        items = dict(items)
        _check_custom_data(items)
        self.custom_data.update(items)

    def close(self):
        """Finish the MCAP file, write metadata.yaml, rename the folder into place.

        Closing twice is harmless. If finishing fails, the temporary folder stays (and the
        exception propagates): an incomplete recording never takes the recording's name.
        """
        if self._closed:
            return
        self._closed = True
        metadata = self.bag_metadata()
        text = yaml.safe_dump({'rosbag2_bagfile_information': metadata}, sort_keys=False,
                              allow_unicode=True, width=2**31)
        with self._writing():
            try:
                self._mcap.add_metadata(METADATA_NAME, dict(self.custom_data))
                self._mcap.add_metadata('rosbag2', {'serialized_metadata': yaml.safe_dump(
                    metadata, sort_keys=False, allow_unicode=True, width=2**31)})
                self._mcap.finish()
            finally:
                self._stream.close()
            (self._partial / self.metadata_path.name).write_text(text, encoding='utf-8')
            os.rename(self._partial, self.directory)  # replaces an empty folder, never a bag

    def bag_metadata(self):
        """The rosbag2_bagfile_information mapping (version 9) for what was written so far."""
        start = self._start_ns or 0
        duration = 0 if self._start_ns is None else self._end_ns - self._start_ns
        file_name = self.mcap_path.name
        return {
            'version': BAG_VERSION,
            'storage_identifier': STORAGE_IDENTIFIER,
            'duration': {'nanoseconds': duration},
            'starting_time': {'nanoseconds_since_epoch': start},
            'message_count': self._count,
            'topics_with_message_count': [
                {'topic_metadata': {
                    'name': t.name,
                    'type': t.type_name,
                    'serialization_format': MESSAGE_ENCODING,
                    'offered_qos_profiles': [t.qos.to_dict()],
                    'type_description_hash': t.type_hash},
                 'message_count': t.message_count}
                for t in self._topics.values()],
            'compression_format': '',
            'compression_mode': '',
            'relative_file_paths': [file_name],
            'files': [{'path': file_name,
                       'starting_time': {'nanoseconds_since_epoch': start},
                       'duration': {'nanoseconds': duration},
                       'message_count': self._count}],
            'custom_data': dict(self.custom_data),
            'ros_distro': ROS_DISTRO,
        }

    def _check_open(self):
        if self._closed:
            raise ValueError(f'recording {self.directory} is closed')
