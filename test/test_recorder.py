"""Recorder round trips into tmp_path (deterministic times), read back by independent readers.

References: rosbags (its own MCAP and CDR code) and mcap/mcap-ros2-support read the bag (the
CDR encoders themselves: test_cdr); definitions and hashes against the installed
share/<pkg>/msg files.
"""

import json
import os
from pathlib import Path
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
import yaml

from fjr_dlcc.bag import read_recording
from fjr_dlcc.recorder import (
    DEFAULT_QOS,
    BagWriter,
    MessageDefinitionNotFoundError,
    QosProfile,
    qos_profiles_yaml,
    share_directories,
)
from fjr_ros.cdr import (
    DiagnosticStatus,
    encode_clock,
    encode_diagnostic_array,
    encode_float64_multi_array,
    encode_joint_state,
    encode_point_stamped,
)

REPO = Path(__file__).resolve().parent.parent
NAMES = ['joint1', 'joint2', 'joint1_rotor', 'joint2_rotor']
PERIOD_NS = 1_000_000  # 1 ms control period
T0_NS = 5 * 10**9 + 123  # a start that exercises both sec and nanosec
CUSTOM = {'method': 'dlcc', 'payload_kg': '1.5', 'gains': json.dumps({'kp': [400.0, 400.0]}),
          'fjr_version': '0.1.0', 'note': 'multi\nline: with "quotes" and ünïcode'}
TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/effort_controller/commands': 'std_msgs/msg/Float64MultiArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/dlcc/tip': 'geometry_msgs/msg/PointStamped',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
N_STEPS = 50


def _share_file(type_name, suffix):
    """The installed interface file, first hit in AMENT_PREFIX_PATH then sys.prefix."""
    package, *_, name = type_name.split('/')
    for share in share_directories():
        if (path := share / package / 'msg' / f'{name}{suffix}').is_file():
            return path
    raise FileNotFoundError(f'{type_name}{suffix} is not installed')


def _expected_values(k):
    """The values written at step k (deterministic)."""
    t = T0_NS + k * PERIOD_NS
    q = [0.1 * k, -0.2 * k, 0.1 * k + 1e-3, -0.2 * k - 1e-3]
    v = [1.0 + k, 2.0 - k, 3.5, -4.25]
    tau = [0.5 * k, -0.5 * k, 1.0, -1.0]
    u = [10.0 + k, -10.0 - k]
    tip = (1.0 + k, 2.0 - k, 0.25 * k)
    status = (DiagnosticStatus(level=k % 4, name='dlcc/constraints', message=f'step {k}',
                               hardware_id='sim',
                               values=(('k', str(k)), ('tau_max', '12.5'))),
              DiagnosticStatus(level=0, name='dlcc/empty'))
    return t, q, v, tau, u, tip, status


def _write_trial(directory, n_steps=N_STEPS):
    with BagWriter(directory, CUSTOM) as bag:
        for name, type_name in TOPICS.items():
            bag.add_topic(name, type_name,
                          QosProfile(depth=1, reliability='best_effort')
                          if name == '/clock' else DEFAULT_QOS)
        for k in range(n_steps):
            t, q, v, tau, u, tip, status = _expected_values(k)
            bag.write('/clock', encode_clock(t), t)
            bag.write('/joint_states', encode_joint_state(t, NAMES, q, v, tau), t)
            bag.write('/effort_controller/commands', encode_float64_multi_array(u), t + 1000,
                      publish_time_ns=t + 500)
            if k % 10 == 0:
                bag.write('/dlcc/tip', encode_point_stamped(t, *tip, frame_id='base_link'), t)
                bag.write('/diagnostics', encode_diagnostic_array(t, status), t)
        bag.update_custom_data({'verdict': 'feasible'})
    return bag


def _expected_counts(n_steps=N_STEPS):
    sparse = len(range(0, n_steps, 10))
    return {'/joint_states': n_steps, '/effort_controller/commands': n_steps,
            '/clock': n_steps, '/dlcc/tip': sparse, '/diagnostics': sparse}


def _stamp_ns(stamp):
    return stamp.sec * 10**9 + stamp.nanosec


@pytest.fixture
def trial(tmp_path):
    directory = tmp_path / 'trial_001'
    _write_trial(directory)
    return directory


def test_layout_is_rosbag2(trial):
    assert sorted(p.name for p in trial.iterdir()) == ['metadata.yaml', 'trial_001_0.mcap']


def test_rosbags_reads_topics_counts_and_every_value(trial):
    store = get_typestore(Stores.ROS2_JAZZY)
    counts = _expected_counts()
    with Reader(trial) as reader:
        assert {c.topic: c.msgtype for c in reader.connections} == TOPICS
        assert {c.topic: c.msgcount for c in reader.connections} == counts
        assert reader.message_count == sum(counts.values())
        assert reader.ros_distro == 'jazzy'
        for c in reader.connections:
            assert c.ext.serialization_format == 'cdr'
            assert c.digest == json.loads(_share_file(c.msgtype, '.json').read_text())[
                'type_hashes'][0]['hash_string']
            (qos,) = c.ext.offered_qos_profiles
            assert qos.depth == (1 if c.topic == '/clock' else 10)
            assert qos.reliability.name == ('BEST_EFFORT' if c.topic == '/clock' else 'RELIABLE')
            assert c.msgdef.data.startswith(_share_file(c.msgtype, '.msg').read_text())
        seen = {topic: [] for topic in TOPICS}
        for c, log_time, raw in reader.messages():
            seen[c.topic].append((log_time, store.deserialize_cdr(raw, c.msgtype)))
    assert {topic: len(items) for topic, items in seen.items()} == counts
    for k, (log_time, msg) in enumerate(seen['/joint_states']):
        t, q, v, tau, *_ = _expected_values(k)
        assert log_time == t and _stamp_ns(msg.header.stamp) == t
        assert msg.name == NAMES and msg.header.frame_id == ''
        np.testing.assert_array_equal(msg.position, q)
        np.testing.assert_array_equal(msg.velocity, v)
        np.testing.assert_array_equal(msg.effort, tau)
    for k, (log_time, msg) in enumerate(seen['/effort_controller/commands']):
        t, *_, u, _, _ = _expected_values(k)
        assert log_time == t + 1000
        np.testing.assert_array_equal(msg.data, u)
        assert msg.layout.dim == [] and msg.layout.data_offset == 0
    for k, (log_time, msg) in enumerate(seen['/clock']):
        assert log_time == _stamp_ns(msg.clock) == _expected_values(k)[0]
    for i, (log_time, msg) in enumerate(seen['/dlcc/tip']):
        t, *_, tip, _ = _expected_values(10 * i)
        assert log_time == _stamp_ns(msg.header.stamp) == t
        assert msg.header.frame_id == 'base_link'
        assert (msg.point.x, msg.point.y, msg.point.z) == tip
    for i, (log_time, msg) in enumerate(seen['/diagnostics']):
        t, *_, status = _expected_values(10 * i)
        assert log_time == _stamp_ns(msg.header.stamp) == t
        decoded = [DiagnosticStatus(s.level, s.name, s.message, s.hardware_id,
                                    tuple((kv.key, kv.value) for kv in s.values))
                   for s in msg.status]
        assert decoded == list(status)


def test_mcap_reader_sees_ros2_profile_schemas_channels_and_decodes(trial):
    with open(trial / 'trial_001_0.mcap', 'rb') as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        assert header.profile == 'ros2' and 'fjr' in header.library
        summary = reader.get_summary()
        assert summary.statistics.message_count == sum(_expected_counts().values())
        assert {ch.topic for ch in summary.channels.values()} == set(TOPICS)
        assert all(chunk.compression == 'zstd' for chunk in summary.chunk_indexes)
        for channel in summary.channels.values():
            schema = summary.schemas[channel.schema_id]
            assert schema.name == TOPICS[channel.topic]
            assert schema.encoding == 'ros2msg'
            assert channel.message_encoding == 'cdr'
            assert channel.metadata['topic_type_hash'] == json.loads(
                _share_file(schema.name, '.json').read_text())['type_hashes'][0]['hash_string']
            profiles = yaml.safe_load(channel.metadata['offered_qos_profiles'])
            assert profiles[0]['history'] == 'keep_last'
            assert profiles[0]['durability'] == 'volatile'
        decoded = {topic: 0 for topic in TOPICS}
        for _schema, channel, message, msg in reader.iter_decoded_messages():
            decoded[channel.topic] += 1
            if channel.topic == '/joint_states':
                assert list(msg.name) == NAMES
                assert _stamp_ns(msg.header.stamp) == message.log_time
            if channel.topic == '/diagnostics':
                assert [s.name for s in msg.status] == ['dlcc/constraints', 'dlcc/empty']
        assert decoded == _expected_counts()
        records = {m.name: m.metadata for m in reader.iter_metadata()}
    assert records['fjr'] == {**CUSTOM, 'verdict': 'feasible'}
    rosbag2 = yaml.safe_load(records['rosbag2']['serialized_metadata'])
    assert rosbag2['version'] == 9 and rosbag2['custom_data']['verdict'] == 'feasible'


def test_schema_is_rosbag2s_complete_definition():
    """Reference: rosbag2_cpp LocalMessageDefinitionSource, depth first, dependencies sorted."""
    from fjr_dlcc.recorder import message_definition
    delimiter = '\n' + '=' * 80 + '\n'
    cases = {
        'sensor_msgs/msg/JointState': ['std_msgs/Header', 'builtin_interfaces/Time'],
        'geometry_msgs/msg/PointStamped': ['geometry_msgs/Point', 'std_msgs/Header',
                                           'builtin_interfaces/Time'],
        'diagnostic_msgs/msg/DiagnosticArray': ['diagnostic_msgs/DiagnosticStatus',
                                                'diagnostic_msgs/KeyValue', 'std_msgs/Header',
                                                'builtin_interfaces/Time'],
        'std_msgs/msg/Float64MultiArray': ['std_msgs/MultiArrayLayout',
                                           'std_msgs/MultiArrayDimension'],
        'rosgraph_msgs/msg/Clock': ['builtin_interfaces/Time'],
    }
    for root, deps in cases.items():
        parts = message_definition(root).split(delimiter)
        assert parts[0] == _share_file(root, '.msg').read_text()
        assert len(parts) == len(deps) + 1
        for dep, part in zip(deps, parts[1:], strict=True):
            assert part == f'MSG: {dep}\n' + _share_file(dep, '.msg').read_text()


def test_qos_text_is_what_yaml_cpp_dumps():
    expected = '\n'.join([
        '- history: keep_last', '  depth: 10', '  reliability: reliable',
        '  durability: volatile', '  deadline:', '    sec: 9223372036', '    nsec: 854775807',
        '  lifespan:', '    sec: 9223372036', '    nsec: 854775807', '  liveliness: automatic',
        '  liveliness_lease_duration:', '    sec: 9223372036', '    nsec: 854775807',
        '  avoid_ros_namespace_conventions: false'])
    assert qos_profiles_yaml([DEFAULT_QOS]) == expected
    assert yaml.safe_load(expected) == [DEFAULT_QOS.to_dict()]
    assert qos_profiles_yaml([]) == '[]'
    with pytest.raises(ValueError, match='reliability'):
        QosProfile(reliability='sometimes')


def test_metadata_yaml_is_version_9_with_counts_duration_and_custom_data(trial):
    info = yaml.safe_load((trial / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    counts = _expected_counts()
    last_ns = _expected_values(N_STEPS - 1)[0] + 1000  # the last command's log time
    assert info['version'] == 9
    assert info['storage_identifier'] == 'mcap'
    assert info['ros_distro'] == 'jazzy'
    assert info['compression_format'] == '' and info['compression_mode'] == ''
    assert info['message_count'] == sum(counts.values())
    assert info['starting_time'] == {'nanoseconds_since_epoch': T0_NS}
    assert info['duration'] == {'nanoseconds': last_ns - T0_NS}
    assert info['relative_file_paths'] == ['trial_001_0.mcap']
    assert info['files'] == [{'path': 'trial_001_0.mcap',
                              'starting_time': {'nanoseconds_since_epoch': T0_NS},
                              'duration': {'nanoseconds': last_ns - T0_NS},
                              'message_count': sum(counts.values())}]
    topics = {t['topic_metadata']['name']: t for t in info['topics_with_message_count']}
    assert {name: t['message_count'] for name, t in topics.items()} == counts
    for name, t in topics.items():
        meta = t['topic_metadata']
        assert meta['type'] == TOPICS[name] and meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'].startswith('RIHS01_')
        assert meta['offered_qos_profiles'][0]['reliability'] in ('reliable', 'best_effort')
    assert info['custom_data'] == {**CUSTOM, 'verdict': 'feasible'}
    assert all(isinstance(v, str) for v in info['custom_data'].values())


def test_read_recording_gives_plain_python(trial):
    rec = read_recording(trial)
    assert rec.custom_data == {**CUSTOM, 'verdict': 'feasible'}
    assert rec.types == TOPICS
    assert {topic: len(items) for topic, items in rec.messages.items()} == _expected_counts()
    times = [t for t, _ in rec.messages['/joint_states']]
    assert times == [_expected_values(k)[0] for k in range(N_STEPS)]
    only = read_recording(trial, topics={'/clock'})
    assert list(only.messages) == ['/clock'] and len(only.messages['/clock']) == N_STEPS


def test_exception_inside_the_block_still_leaves_a_readable_bag(tmp_path):
    directory = tmp_path / 'crashed'
    with pytest.raises(RuntimeError, match='controller diverged'):
        with BagWriter(directory, {'method': 'dlcc'}) as bag:
            bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
            for k in range(7):
                bag.write('/clock', encode_clock(k * PERIOD_NS), k * PERIOD_NS)
            raise RuntimeError('controller diverged')
    rec = read_recording(directory)
    assert [t for t, _ in rec.messages['/clock']] == [k * PERIOD_NS for k in range(7)]
    assert rec.custom_data == {'method': 'dlcc',
                               'recording_error': 'RuntimeError: controller diverged'}
    with pytest.raises(ValueError, match='closed'):
        bag.write('/clock', encode_clock(0), 0)


def test_empty_recording_is_readable(tmp_path):
    with BagWriter(tmp_path / 'empty', {}) as bag:
        bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
    rec = read_recording(tmp_path / 'empty')
    assert rec.messages == {'/clock': []} and rec.metadata['message_count'] == 0


def test_misuse_gives_clear_errors(tmp_path):
    with pytest.raises(TypeError, match='payload_kg'):
        BagWriter(tmp_path / 'a', {'payload_kg': 1.5})
    with BagWriter(tmp_path / 'b') as bag:
        with pytest.raises(MessageDefinitionNotFoundError, match='nosuch_msgs/msg/Thing'):
            bag.add_topic('/x', 'nosuch_msgs/msg/Thing')
        with pytest.raises(ValueError, match='pkg/msg/Type'):
            bag.add_topic('/x', 'JointState')
        with pytest.raises(ValueError, match='add_topic'):
            bag.write('/never_added', b'', 0)
        bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        with pytest.raises(ValueError, match='already'):
            bag.add_topic('/clock', 'rosgraph_msgs/msg/Clock')
        with pytest.raises(ValueError, match='≥ 0'):
            bag.write('/clock', encode_clock(0), -1)
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / 'b')


def test_recorder_bag_and_cdr_do_not_load_rclpy():
    code = ('import sys, fjr_dlcc.recorder, fjr_dlcc.bag, fjr_ros.cdr; '
            'assert "rclpy" not in sys.modules, sorted(m for m in sys.modules if "rcl" in m)')
    env = {**os.environ, 'PYTHONPATH': str(REPO)}
    subprocess.run([sys.executable, '-c', code], check=True, env=env, cwd=REPO)


def test_writing_25k_messages_is_fast(tmp_path):
    n = 25_000
    q = [0.1, -0.2, 0.3, -0.4]
    start = time.perf_counter()
    with BagWriter(tmp_path / 'fast', {'purpose': 'benchmark'}) as bag:
        bag.add_topic('/joint_states', 'sensor_msgs/msg/JointState')
        for k in range(n):
            t = k * PERIOD_NS
            bag.write('/joint_states', encode_joint_state(t, NAMES, q, q, q), t)
    elapsed = time.perf_counter() - start
    size = (tmp_path / 'fast' / 'fast_0.mcap').stat().st_size
    print(f'\n{n} JointState messages encoded and written in {elapsed:.3f} s '
          f'({n / elapsed:,.0f} msg/s); .mcap {size / 1024:.1f} KiB')
    assert elapsed < 5.0
    assert read_recording(tmp_path / 'fast').metadata['message_count'] == n
