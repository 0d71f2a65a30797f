"""/tf over ROS 2: the plant's and the state publisher's, with the real tf2_msgs, and the bags'.

The arm is the vertical 3-joint preset with its tip frame `gripper` turned about y by its fixed
joint (test_poses.gripper_urdf), along a 0.3 s joint path. The probe subscribes with the
tf2_msgs package run.sh builds from the vendored Jazzy definitions. References: the endpoint's
type hash is Jazzy's official one (robot_state_publisher's `ros2 topic info -v /tf`); every
transform equals fjr_sim.poses of the joint angles it was published for (the plant's published
states, the probe's JointStates) to 1e-12 (test_poses checks fjr_sim.poses against Pinocchio);
a recorded trial's /tf (opened with rosbags) holds, at each live stamp, the live transforms.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from ros_fixtures import REPO, plant_end, stamp_ns
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import JointState
from std_msgs.msg import String
from test_poses import gripper_urdf
from tf2_msgs.msg import TFMessage
import yaml

from fjr_sim import poses
from fjr_sim.topics import COMMAND_TOPIC, TF_TOPIC
from fjr_sim.urdf import chain_from_text

TF_TYPE = 'tf2_msgs/msg/TFMessage'
JAZZY_TF_HASH = 'RIHS01_e369d0f05a23ae52508854b66f6aa0437f3449d652e8cbf22d5abe85d020f087'
DURATION_S = 0.3
PERIOD_NS = 1_000_000  # controller.rate_hz 1000 of config/planar3_vertical.yaml
STEPS = 300  # DURATION_S / period
CLOCK_STEPS = 10  # the plant's default clock_steps
STUDY = {'name': 'live_tf', 'methods': ['link_fl'], 'payload_step': 2.0, 'max_payload': 2.0,
         'tolerance': 1.0, 'probe_steps': 0}
TIMEOUT_S = 120.0


@pytest.fixture
def gripper_config(tmp_path):
    """config/planar3_vertical.yaml on the gripper URDF, a 0.3 s path: (params file, chain)."""
    urdf = tmp_path / 'gripper_arm.urdf'
    urdf.write_text(gripper_urdf(), encoding='utf-8')
    document = yaml.safe_load((REPO / 'config' / 'planar3_vertical.yaml').read_text())
    parameters = document['/**']['ros__parameters']
    parameters['robot'].update(urdf=str(urdf), tip_frame='gripper')
    parameters['path']['duration'] = DURATION_S
    parameters['study'].update(STUDY)
    path = tmp_path / 'gripper.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path, chain_from_text(gripper_urdf(), 'gripper')


def assert_official_tf_endpoint(probe, node):
    """`node` is the only publisher of /tf, with tf2_msgs/msg/TFMessage of Jazzy's type hash."""
    (endpoint,) = probe.node.get_publishers_info_by_topic(TF_TOPIC)
    assert endpoint.node_name == node
    assert endpoint.topic_type == TF_TYPE
    assert str(endpoint.topic_type_hash) == JAZZY_TF_HASH


def assert_transforms_are_the_poses(message, chain, q):
    """Each TransformStamped of a TFMessage is fjr_sim.poses' frame at link angles q, to 1e-12."""
    base, names = poses.frames(chain)
    expected = poses.transforms(names, poses.link_poses(chain, [q])[0])
    assert [t.child_frame_id for t in message.transforms] == list(names)
    for t, (_, xyz, quaternion) in zip(message.transforms, expected):
        assert t.header.frame_id == base
        p, r = t.transform.translation, t.transform.rotation
        np.testing.assert_allclose([p.x, p.y, p.z, r.x, r.y, r.z, r.w], [*xyz, *quaternion],
                                   rtol=0, atol=1e-12)


def as_tuples(message):
    """(child frame, stamp [ns], translation, rotation) of each transform of a TFMessage."""
    return [(t.child_frame_id, stamp_ns(t.header.stamp),
             (t.transform.translation.x, t.transform.translation.y, t.transform.translation.z),
             (t.transform.rotation.x, t.transform.rotation.y, t.transform.rotation.z,
              t.transform.rotation.w)) for t in message.transforms]


def clock_steps(last=STEPS, every=CLOCK_STEPS):
    """The steps the plant publishes /clock (and /tf) at: every `every`, and the last one."""
    steps = list(range(0, last + 1, every))
    return steps if steps[-1] == last else [*steps, last]


def test_the_plant_publishes_live_tf_of_its_states_with_the_official_type(
        ros_nodes, ros_probe, gripper_config):
    """/tf with each /clock of a lockstep trial: Jazzy's TFMessage, the poses of the states."""
    params, chain = gripper_config
    probe = ros_probe
    _, tfs = probe.collect(TF_TOPIC, TFMessage)
    _, states = probe.collect('/joint_states', JointState)
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    ros_nodes.start('plant', params_file=params)
    ros_nodes.start('controller', params_file=params)
    assert probe.wait_for_graph(
        publishers={TF_TOPIC: {'plant'}, COMMAND_TOPIC: {'controller'}},
        subscribers={'/joint_states': {'controller'}, COMMAND_TOPIC: {'plant'}}), (
        'the plant and controller nodes did not appear')
    ok, message = probe.start_plant()
    assert ok, message
    run = int(message.split()[-1])
    wanted = clock_steps()
    assert probe.spin_until(lambda: plant_end(diagnostics, run) is not None
                            and len(tfs) >= len(wanted) and len(states) > STEPS, TIMEOUT_S)
    _, values = plant_end(diagnostics, run)
    assert values['end'] == 'finished' and values['steps'] == str(STEPS)
    assert_official_tf_endpoint(probe, 'plant')

    stamps = [{stamp_ns(t.header.stamp) for t in m.transforms} for m in tfs]
    assert stamps == [{k * PERIOD_NS} for k in wanted]
    by_stamp = {stamp_ns(m.header.stamp): m for m in states}  # exact sensing: the true state
    for m in tfs:
        state = by_stamp[stamp_ns(m.transforms[0].header.stamp)]
        q = [state.position[list(state.name).index(j)] for j in chain.joints]
        assert_transforms_are_the_poses(m, chain, q)


def test_the_state_publisher_turns_joint_states_into_the_same_tf(ros_nodes, ros_probe,
                                                                 gripper_config):
    """JointStates in any joint order, with rotor entries: /tf of their angles; the URDF latched.

    A JointState without joint3 gives no /tf and a warning naming it.
    """
    params, chain = gripper_config
    probe = ros_probe
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    descriptions = []
    probe.node.create_subscription(String, '/robot_description', descriptions.append, latched)
    _, tfs = probe.collect(TF_TOPIC, TFMessage)
    joints = probe.publisher('/joint_states', JointState)
    node = ros_nodes.start('state_publisher', params_file=params)
    assert probe.wait_for_graph(publishers={TF_TOPIC: {'state_publisher'}},
                                subscribers={'/joint_states': {'state_publisher'}}), node.output()
    assert probe.spin_until(lambda: descriptions, 10.0), 'no /robot_description'
    assert [d.data for d in descriptions] == [chain.text]
    assert_official_tf_endpoint(probe, 'state_publisher')

    names = ['joint3_rotor', 'joint2', 'joint1_rotor', 'joint3', 'joint1', 'joint2_rotor']
    rng = np.random.default_rng(11)
    sent = {}
    for k in range(1, 6):
        q = dict(zip(chain.joints, rng.uniform(-math.pi, math.pi, size=chain.n)))
        rotor = 10.0  # rotor angles are not link angles: the state publisher ignores them
        state = JointState(name=names, position=[
            q[n.removesuffix('_rotor')] + (rotor if n.endswith('_rotor') else 0.0)
            for n in names])
        state.header.stamp.sec = k
        sent[k * 1_000_000_000] = [q[j] for j in chain.joints]
        assert publish_until_answered(probe, joints, state, tfs), f'no /tf for the state at {k} s'
    for m in tfs:
        assert_transforms_are_the_poses(m, chain, sent[stamp_ns(m.transforms[0].header.stamp)])

    lacking = JointState(name=['joint1', 'joint2'], position=[0.1, 0.2])
    lacking.header.stamp.sec = 100
    joints.publish(lacking)
    assert node.wait_for_output('it lacks joint3', 10.0), node.output()
    state.header.stamp.sec = 101  # after it, from the same publisher: answered after it
    assert publish_until_answered(probe, joints, state, tfs)
    assert 100 * 1_000_000_000 not in stamps_received(tfs)


def stamps_received(tfs):
    """The stamps [ns] of the TFMessages received so far."""
    return {stamp_ns(m.transforms[0].header.stamp) for m in tfs}


def publish_until_answered(probe, publisher, state, tfs, timeout=10.0):
    """Publish `state` (again every 0.5 s: best effort) until a /tf of its stamp arrives."""
    stamp = stamp_ns(state.header.stamp)
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        publisher.publish(state)
        if probe.spin_until(lambda: stamp in stamps_received(tfs), 0.5):
            return True
    return False


def test_a_recorded_trial_holds_the_live_tf(ros_nodes, ros_probe, gripper_config, tmp_path):
    """The supervisor's bag of the first trial: /tf at every sample, the live one at its stamps.

    The bag opens with rosbags (Jazzy type store); at each stamp the plant published live, the
    recorded TFMessage's transforms are the live ones, bit for bit.
    """
    params, chain = gripper_config
    probe = ros_probe
    _, tfs = probe.collect(TF_TOPIC, TFMessage)
    ros_nodes.start('plant', params_file=params)
    ros_nodes.start('controller', params_file=params)
    assert probe.wait_for_graph(publishers={TF_TOPIC: {'plant'}})
    dlcc = ros_nodes.start('dlcc', f'bags:={tmp_path / "bags"}', f'out:={tmp_path / "out"}',
                           'progress:=false', params_file=params)
    assert dlcc.popen.wait(TIMEOUT_S) == 0, dlcc.output()[-3000:]
    first = clock_steps()
    assert probe.spin_until(lambda: len(tfs) >= len(first), 10.0)
    live = [as_tuples(m) for m in tfs[:len(first)]]  # the first trial's (stamps restart after)
    assert [frame[0][1] for frame in live] == [k * PERIOD_NS for k in first]

    (folder, *_) = sorted((tmp_path / 'bags' / STUDY['name']).iterdir())
    assert folder.name.startswith('link_fl_000_')
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(folder) as reader:
        (connection,) = [c for c in reader.connections if c.topic == TF_TOPIC]
        assert connection.msgtype == TF_TYPE
        recorded = {log_ns: as_tuples(store.deserialize_cdr(raw, TF_TYPE))
                    for _, log_ns, raw in reader.messages(connections=[connection])}
    assert sorted(recorded) == [k * PERIOD_NS for k in range(STEPS + 1)]
    for frame in live:
        assert recorded[frame[0][1]] == frame
    assert [name for name, *_ in live[0]] == list(poses.frames(chain)[1])
