"""Read a recording back with the independent `rosbags` library, into plain Python objects.

Messages decode to rosbags' dataclasses (Jazzy type store; float64[] fields are numpy arrays).
A type that store does not know is registered from the definition stored in the bag.
"""

from dataclasses import dataclass
import functools
from pathlib import Path

from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_types_from_msg, get_typestore
import yaml


@dataclass(frozen=True)
class Recording:
    """One rosbag2 recording: its metadata and, per topic, [(log_time_ns, message), …]."""

    path: Path
    metadata: dict        # rosbag2_bagfile_information of metadata.yaml
    custom_data: dict     # str -> str: the trial's reproduction metadata and verdict
    types: dict           # topic -> message type, e.g. 'sensor_msgs/msg/JointState'
    messages: dict        # topic -> list of (log_time_ns, decoded message), in time order


@functools.cache
def _typestore():
    return get_typestore(Stores.ROS2_JAZZY)


def _ensure_type(store, connection):
    if connection.msgtype not in store.types:
        store.register(get_types_from_msg(connection.msgdef.data, connection.msgtype))


def read_recording(directory, topics=None):
    """Read the rosbag2 folder `directory`; only `topics` (names) if given, else all."""
    directory = Path(directory)
    metadata = yaml.safe_load((directory / 'metadata.yaml').read_text(encoding='utf-8'))
    info = metadata['rosbag2_bagfile_information']
    store = _typestore()
    with Reader(directory) as reader:
        connections = [c for c in reader.connections if topics is None or c.topic in topics]
        types = {c.topic: c.msgtype for c in connections}
        messages = {topic: [] for topic in types}
        for connection in connections:
            _ensure_type(store, connection)
        if connections:
            for connection, log_time_ns, raw in reader.messages(connections=connections):
                messages[connection.topic].append(
                    (log_time_ns, store.deserialize_cdr(raw, connection.msgtype)))
    custom_data = dict(info.get('custom_data') or {})
    return Recording(path=directory, metadata=info, custom_data=custom_data, types=types,
                     messages=messages)
