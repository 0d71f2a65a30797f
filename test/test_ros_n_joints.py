"""A 3-joint arm over ROS 2: config/planar3_vertical.yaml, plant and controller as processes.

One lockstep trial of the vertical 3-joint arm (URDF robot, gravity, joint path) carrying an
offset payload body (robot.payload_com, three radii of robot.payload_gyration) over the
colcon-installed plant and controller, shortened to 0.3 s of its path by an override of
path.duration. References: the pure reference loop fjr_controller.trial.simulate and the
compiled engine's fjr_controller.trial.simulate_fast of the same setup in this process,
compared bit for bit (states, commands, stamps). Also: /robot_description carries the URDF
text and /fjr/markers/desired_path every sample of the controller's desired tip path
(fjr_sim.reference.path_reference, exactly), both transient local: a late subscriber
gets them, and so do the payload body's markers in the tip frame (fjr_sim.markers.payload_markers,
exactly); /fjr/markers/tip holds the forward kinematics (fjr_sim.arm.NumericArm.tip) of the
published state at every /clock step, to 1e-12 m; and a relative robot.urdf is resolved
against the node's current directory, with an error naming both when the file is not there.
"""

from dataclasses import replace
from pathlib import Path
import shutil
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from ros_fixtures import REPO, plant_end, stamp_ns
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from visualization_msgs.msg import Marker, MarkerArray
import yaml

from fjr_controller.trial import setup_trial, simulate, simulate_fast
from fjr_sim import robot as robots
from fjr_sim.markers import DESIRED_PATH, TIP, payload_markers
from fjr_sim.node import CLOCK_STEPS_DEFAULT
from fjr_sim.params import load_config
from fjr_sim.reference import path_reference
from fjr_sim.state import joint_indices, joint_state_names, state_from_joints
from fjr_sim.topics import (
    COMMAND_TOPIC,
    PATH_MARKERS_TOPIC,
    PAYLOAD_MARKERS_TOPIC,
    TIP_MARKERS_TOPIC,
)

PLANAR3 = REPO / 'config' / 'planar3_vertical.yaml'
URDF = REPO / 'config' / 'planar3_vertical.urdf'
DURATION_S = 0.3  # of the path's 5 s: 300 samples at 1 kHz
TRIAL_TIMEOUT_S = 60.0
PAYLOAD_COM = (0.12, -0.05, 0.03)  # [m] in the tip frame
RADII = (0.03, 0.05, 0.07)  # [m]


def short_config(folder):
    """config/planar3_vertical.yaml with path.duration DURATION_S and a payload body, its URDF."""
    document = yaml.safe_load(PLANAR3.read_text())
    parameters = document['/**']['ros__parameters']
    parameters['path']['duration'] = DURATION_S
    parameters['robot'].update(payload_com=list(PAYLOAD_COM), payload_gyration=list(RADII))
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / 'planar3_short.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    shutil.copy(URDF, folder / URDF.name)  # robot.urdf is relative: planar3_vertical.urdf
    return path


def rows(array):
    """A numpy array's rows as tuples of floats."""
    return [tuple(r) for r in np.asarray(array).tolist()]


def test_a_three_joint_trial_over_ros_equals_the_pure_loops(ros_nodes, ros_probe):
    """Every state and command of the trial over ROS equals simulate and simulate_fast's."""
    # The nodes run in ros_nodes.directory: the relative robot.urdf resolves there.
    params = short_config(ros_nodes.directory)
    config = load_config(params)
    setup = setup_trial(config, 0.5)
    point = replace(config.robot, payload_com=(0.0, 0.0, 0.0), payload_gyration=0.0)
    assert setup_trial(replace(config, robot=point), 0.5).x0 != setup.x0  # the body counts
    joints = setup.chain.joints
    assert joints == ('joint1', 'joint2', 'joint3')
    plant = ros_nodes.start('plant', 'payload:=0.5', params_file=params)
    controller = ros_nodes.start('controller', 'payload:=0.5', params_file=params)
    probe = ros_probe
    _, states = probe.collect('/joint_states', JointState)
    _, commands = probe.collect(COMMAND_TOPIC, Float64MultiArray)
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    _, tips = probe.collect(TIP_MARKERS_TOPIC, MarkerArray)
    assert probe.wait_for_graph(
        publishers={'/joint_states': {'plant'}, COMMAND_TOPIC: {'controller'},
                    TIP_MARKERS_TOPIC: {'plant'}},
        subscribers={'/joint_states': {'controller'}, COMMAND_TOPIC: {'plant'}}), (
        f'nodes did not appear:\n{plant.output()}\n{controller.output()}')
    (result,) = probe.set_parameters('plant', {'initial_state': list(setup.x0)})
    assert result.successful, result.reason
    assert probe.trigger('/controller/reset')[0]
    assert probe.trigger('/plant/reset')[0]
    ok, message = probe.start_plant()
    assert ok, message
    run = int(message.split()[-1])
    n = setup.steps + 1
    start = time.monotonic()
    assert probe.spin_until(lambda: plant_end(diagnostics, run) is not None, TRIAL_TIMEOUT_S), (
        f'the trial did not end:\n{plant.output()}')
    tip_steps = range(0, setup.steps + 1, CLOCK_STEPS_DEFAULT)  # 300 steps: the last is in
    assert probe.spin_until(
        lambda: len(states) >= n and len(commands) >= n and len(tips) >= len(tip_steps))
    wall = time.monotonic() - start
    status, values = plant_end(diagnostics, run)
    assert status.level == DiagnosticStatus.OK, status.message
    assert values['steps'] == str(setup.steps) and values['rejected_commands'] == '0'

    names = joint_state_names(joints)
    assert all(tuple(m.name) == names for m in states)
    assert [stamp_ns(m.header.stamp) for m in states] == [k * setup.period_ns for k in range(n)]
    indices = joint_indices(names, joints)
    got_states = [state_from_joints(indices, m.position, m.velocity) for m in states]
    got_commands = [tuple(c.data) for c in commands]
    assert all(len(c) == 3 for c in got_commands)
    assert all(c.layout.dim[0].size == 3 for c in commands)
    for reference in (simulate(setup), simulate_fast(setup)):
        assert reference.reason == ''
        assert got_states == rows(reference.states)
        assert got_commands == rows(reference.commands)
    # Link efforts: the true spring torques K_i·(θ_i − q_i); config K = [30, 20, 10] N·m/rad.
    K = config.robot.K
    for m, x in zip(states[1:], got_states[1:]):
        assert tuple(m.effort[:3]) == tuple(k * (x[3 + i] - x[i]) for i, k in enumerate(K))
    # The tip marker: the true tip (exact sensing: /joint_states is the true state) at each /clock.
    assert config.sensing.exact
    assert [stamp_ns(a.markers[0].header.stamp) for a in tips] == [
        k * setup.period_ns for k in tip_steps]
    fk = robots.numeric(config.robot).tip
    for k, array in zip(tip_steps, tips):
        (m,) = array.markers
        assert (m.ns, m.id, m.type, m.header.frame_id) == (TIP.ns, TIP.id, Marker.SPHERE,
                                                           setup.chain.base_link)
        p = m.pose.position
        assert np.allclose([p.x, p.y, p.z], fk(got_states[k][:3]), atol=1e-12, rtol=0)
    assert plant.alive() and controller.alive()
    print(f'3-joint lockstep trial over ROS: {setup.steps} steps in {wall:.2f} s')


def test_robot_description_and_the_desired_path_are_latched(ros_nodes, ros_probe):
    """A subscriber that joins after the plant started still gets the URDF, path and payload.

    The path marker's points are the controller's desired tips at every control sample, exactly.
    """
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    params = short_config(ros_nodes.directory)
    plant = ros_nodes.start('plant', params_file=params)
    assert plant.wait_for_output('plant ready', 30), plant.output()
    received = []
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
    ros_probe.node.create_subscription(String, '/robot_description', received.append, latched)
    assert ros_probe.spin_until(lambda: received, 30), 'no /robot_description'
    assert received[0].data == URDF.read_text()
    paths = []
    ros_probe.node.create_subscription(MarkerArray, PATH_MARKERS_TOPIC, paths.append, latched)
    assert ros_probe.spin_until(lambda: paths, 30), f'no {PATH_MARKERS_TOPIC}'
    config = load_config(params)
    tips = path_reference(config.path, config.robot, config.controller.period_ns).tips
    (m,) = paths[0].markers
    assert (m.ns, m.id, m.type, m.header.frame_id) == (
        DESIRED_PATH.ns, DESIRED_PATH.id, Marker.LINE_STRIP, 'base_link')
    assert len(m.points) == len(tips) == 301  # 0.3 s at 1 kHz, both ends
    assert [(p.x, p.y, p.z) for p in m.points] == rows(tips)
    bodies = []
    ros_probe.node.create_subscription(MarkerArray, PAYLOAD_MARKERS_TOPIC, bodies.append, latched)
    assert ros_probe.spin_until(lambda: bodies, 30), f'no {PAYLOAD_MARKERS_TOPIC}'
    assert config.robot.payload_com == PAYLOAD_COM and config.robot.payload_gyration == RADII
    expected = payload_markers(config.robot)
    assert len(bodies[0].markers) == len(expected) == 2
    for m, (style, com) in zip(bodies[0].markers, expected):
        assert (m.ns, m.id, m.type, m.header.frame_id) == (style.ns, style.id, Marker.SPHERE,
                                                           'tip')
        assert (m.pose.position.x, m.pose.position.y, m.pose.position.z) == com
        assert (m.scale.x, m.scale.y, m.scale.z) == style.scale


def test_a_relative_urdf_that_is_not_there_is_refused_naming_where_it_looked(ros_nodes):
    """robot.urdf relative to a directory without the file: exit 2, the error says where."""
    folder = ros_nodes.directory / 'elsewhere'
    params = short_config(folder)
    (folder / URDF.name).unlink()
    plant = ros_nodes.start('plant', params_file=Path(params))
    deadline = time.monotonic() + 30
    while plant.popen.poll() is None and time.monotonic() < deadline:
        time.sleep(0.1)
    assert plant.popen.returncode == 2, plant.output()
    output = plant.output()
    assert "robot.urdf = 'planar3_vertical.urdf' is relative" in output, output
    assert str(ros_nodes.directory) in output, output
