"""A Cartesian task over ROS 2: waypoints and path.seed_q as the nodes' parameters.

One lockstep trial of the vertical 3-joint arm along timed tool poses (path.waypoints: x, y and
yaw at t = 0, 0.15, 0.3 s), over the colcon-installed plant and controller, from a params file
with the waypoints as a nested mapping (rclpy flattens it to path.waypoints.<name>).
References: the pure reference loop fjr_controller.trial.simulate of the same setup in this
process, bit for bit (states and commands); fjr_sim.protocol.settings_digest of the same path
with its waypoints in another order; the params file's values for fjr_ros.parameters'
section_parameters.
"""

from dataclasses import replace
import shutil
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
from ros_fixtures import REPO, plant_end
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
import yaml

from fjr_controller.trial import setup_trial, simulate
from fjr_ros.parameters import section_parameters
from fjr_sim.params import load_config
from fjr_sim.protocol import settings_digest
from fjr_sim.state import joint_indices, joint_state_names, state_from_joints
from fjr_sim.topics import COMMAND_TOPIC

PLANAR3 = REPO / 'config' / 'planar3_cartesian.yaml'
URDF = REPO / 'config' / 'planar3_vertical.urdf'
WAYPOINTS = {'t': [0.0, 0.15, 0.3], 'x': [0.85, 0.86, 0.88], 'y': [-0.59, -0.56, -0.52],
             'yaw': [0.1, 0.12, 0.15]}
TRIAL_TIMEOUT_S = 60.0


def waypoint_config(folder):
    """config/planar3_cartesian.yaml along WAYPOINTS (0.3 s), and its URDF beside it."""
    document = yaml.safe_load(PLANAR3.read_text())
    path = document['/**']['ros__parameters']['path']
    for name in ('x', 'y', 'yaw'):
        del path[name]
    path.update(duration=0.3, waypoints=WAYPOINTS)
    folder.mkdir(parents=True, exist_ok=True)
    written = folder / 'planar3_waypoints.yaml'
    written.write_text(yaml.safe_dump(document, sort_keys=False))
    shutil.copy(URDF, folder / URDF.name)
    return written


def test_waypoints_go_as_parameters_and_digest_in_any_order(tmp_path):
    """The waypoints and seed_q go to the nodes as the file gives them, in any order.

    section_parameters sends path.waypoints.<name> and path.seed_q with the file's values; the
    settings digest does not depend on the waypoints' order.
    """
    config = load_config(waypoint_config(tmp_path))
    sent = {p.name: p.value for p in section_parameters(config, ['path'])}
    for name, values in WAYPOINTS.items():
        assert list(sent[f'path.waypoints.{name}']) == values
    assert list(sent['path.seed_q']) == [-1.2, 0.8, 0.5]
    assert 'path.waypoints' not in sent and list(sent['path.x']) == []
    shuffled = replace(config.path, waypoints=tuple(reversed(config.path.waypoints)))
    assert settings_digest({'path': shuffled}) == settings_digest({'path': config.path})


def test_a_waypoint_trial_over_ros_equals_the_pure_loop(ros_nodes, ros_probe):
    """Every state and command of the trial over ROS equals simulate's, bit for bit."""
    params = waypoint_config(ros_nodes.directory)
    config = load_config(params)
    setup = setup_trial(config, 0.2)
    plant = ros_nodes.start('plant', 'payload:=0.2', params_file=params)
    controller = ros_nodes.start('controller', 'payload:=0.2', params_file=params)
    probe = ros_probe
    _, states = probe.collect('/joint_states', JointState)
    _, commands = probe.collect(COMMAND_TOPIC, Float64MultiArray)
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    assert probe.wait_for_graph(
        publishers={'/joint_states': {'plant'}, COMMAND_TOPIC: {'controller'}},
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
        f'the trial did not end:\n{plant.output()}\n{controller.output()}')
    assert probe.spin_until(lambda: len(states) >= n and len(commands) >= n)
    status, values = plant_end(diagnostics, run)
    assert status.level == DiagnosticStatus.OK, status.message
    assert values['steps'] == str(setup.steps) and values['rejected_commands'] == '0'
    names = joint_state_names(setup.chain.joints)
    indices = joint_indices(names, setup.chain.joints)
    got_states = [state_from_joints(indices, m.position, m.velocity) for m in states]
    reference = simulate(setup)
    assert reference.reason == ''
    assert got_states == [tuple(r) for r in np.asarray(reference.states).tolist()]
    assert [tuple(c.data) for c in commands] == [
        tuple(r) for r in np.asarray(reference.commands).tolist()]
    assert plant.alive() and controller.alive()
    print(f'waypoint trial over ROS: {setup.steps} steps in {time.monotonic() - start:.2f} s')
