"""What the nodes accept: tagged commands only (when told), integer values for floats, ~/stop.

The tag check: decode_command against rclpy's serialization; the plant (an executable, started
as in test_nodes) integrating only commands of its `command_source` tag and ending a trial as
interfered at the first other one, counted and its publishers named in its end status; the
controller's tag in its commands and in its reset status (fjr_sim.protocol). Integer
parameters: a params file with `m1: 1` (rclpy types it integer) gives the nodes the floats
fjr_sim.params gives the pure tools. Reference for the plant's steps: fjr_sim.plant.Plant from
the same state.
"""

from pathlib import Path
import re
import time

from diagnostic_msgs.msg import DiagnosticArray
import pytest
from rclpy.serialization import serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension
from test_nodes import (
    controller_statuses,
    plant_end,
    plant_started_alone,
    run_id_of,
    states_of,
    wait_for_plant_and_controller,
)
import yaml

from fjr_controller.trial import setup_trial
from fjr_ros.cdr import decode_command, encode_joint_state
from fjr_sim.plant import Plant
from fjr_sim.topics import COMMAND_TOPIC, STATE_TOPIC

PAPER_YAML = Path(__file__).resolve().parent.parent / 'config' / 'paper.yaml'
TAG = '/controller#0123abcd.0'
TAG_PATTERN = re.compile(r'^/controller#[0-9a-f]{8}\.(\d+)$')


def command(data, tag=None):
    """A Float64MultiArray of `data`, its first layout dimension labelled `tag` (if given)."""
    msg = Float64MultiArray(data=list(data))
    if tag is not None:
        msg.layout.dim = [MultiArrayDimension(label=tag, size=2, stride=2)]
    return msg


def test_decode_command_gives_the_tag_and_the_data():
    """Reference: rclpy's serialization of the same message."""
    for msg, tag in ((command([0.5, -0.25], TAG), TAG), (command([1.0, 2.0]), ''),
                     (command([], 'x'), 'x')):
        assert decode_command(serialize_message(msg)) == (tag, tuple(msg.data))


@pytest.mark.parametrize('foreign', [None, '/controller#ffffffff.0', '/controller#0123abcd.1',
                                     '/teleop#1'])
def test_a_command_of_another_source_ends_the_trial_as_interfered(ros_nodes, ros_probe,
                                                                  paper_config, foreign):
    """A tagged command steps the plant; one untagged or of another tag ends the trial at once.

    Another generation of the same controller instance (a reset by another node) is another
    source too. Its end status says interfered, counts the command and names its sender.
    """
    probe = ros_probe
    plant, states, diagnostics, publisher, message = plant_started_alone(
        ros_nodes, probe, f'command_source:={TAG}')
    publisher.publish(command([0.05, -0.02], TAG))
    assert probe.spin_until(lambda: len(states) == 2), 'the tagged command was not answered'
    c = paper_config
    reference = Plant(c.robot, c.motor, c.plant, 0.0, c.controller.period_ns,
                      states_of(states)[0])
    reference.step((0.05, -0.02))
    assert states_of(states)[1] == reference.state
    publisher.publish(command([0.05, -0.02], foreign))
    assert probe.spin_until(lambda: plant_end(diagnostics, run_id_of(message)) is not None, 10)
    _, values = plant_end(diagnostics, run_id_of(message))
    assert values['end'] == 'interfered' and values['foreign_commands'] == '1', values
    assert f"not tagged '{TAG}'" in values['interference']
    named = {None: '/fjr_test_probe',  # the probe publishes them all
             '/controller#ffffffff.0': '/controller (another instance), /fjr_test_probe',
             '/controller#0123abcd.1': '/fjr_test_probe',  # the source itself, reset since
             '/teleop#1': '/fjr_test_probe, /teleop'}[foreign]
    assert values['foreign_publishers'] == named
    assert values['steps'] == '1' and values['rejected_commands'] == '0'
    probe.spin_for(0.2)
    assert len(states) == 2, 'a command of another source advanced the plant'
    assert plant.alive()


def test_the_controller_tags_its_commands_and_reports_the_tag_at_reset(ros_nodes, ros_probe,
                                                                       paper_config):
    """Every command carries /controller#<8 hex digits>.<generation>, its reset status's tag.

    Each reset counts a generation up; the status reports what the law was built with.
    """
    plant = ros_nodes.start('plant')
    ros_nodes.start('controller')
    probe = ros_probe
    _, commands = probe.collect(COMMAND_TOPIC, Float64MultiArray)
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    wait_for_plant_and_controller(probe)
    probe.trigger('/controller/reset')  # generation 1: the status at start-up may be lost
    assert probe.spin_until(lambda: any(v['generation'] == '1' for v in controller_statuses(
        diagnostics, 'reset')))
    generations = []
    for _ in range(2):
        seen = len(controller_statuses(diagnostics, 'reset'))
        assert probe.trigger('/controller/reset')[0]
        assert probe.spin_until(lambda n=seen: len(controller_statuses(diagnostics,
                                                                       'reset')) > n)
        values = controller_statuses(diagnostics, 'reset')[-1]
        match = TAG_PATTERN.match(values['tag'])
        assert match and values['generation'] == match.group(1), values
        generations.append(int(values['generation']))
    assert generations[1] == generations[0] + 1
    assert values['method'] == 'link_fl' and values['payload_kg'] == '0.0'
    assert values['gains'] == '[10000.0, 4000.0, 600.0, 40.0]'
    assert values['rotor_joints'] == '["joint1_rotor", "joint2_rotor"]'
    deadline = time.monotonic() + 30.0  # DDS matches the endpoints after it discovers them
    while not (int(values['state_publishers']) >= 1 and int(values['command_subscribers']) >= 1):
        assert time.monotonic() < deadline, f'the endpoints were never matched: {values}'
        seen = len(controller_statuses(diagnostics, 'reset'))
        assert probe.trigger('/controller/reset')[0]
        assert probe.spin_until(lambda n=seen: len(controller_statuses(diagnostics,
                                                                       'reset')) > n)
        values = controller_statuses(diagnostics, 'reset')[-1]
    tag = values['tag']
    assert probe.set_parameters('plant', {'command_source': tag})[0].successful
    assert probe.trigger('/plant/reset')[0]
    ok, message = probe.start_plant()
    assert ok, message
    assert probe.spin_until(lambda: plant_end(diagnostics, run_id_of(message)) is not None, 120)
    _, values = plant_end(diagnostics, run_id_of(message))
    assert values['steps'] == '5000' and values['foreign_commands'] == '0'
    assert probe.spin_until(lambda: len(commands) >= 5001)
    assert {(d.label, d.size, d.stride) for c in commands for d in c.layout.dim} == {(tag, 2, 2)}
    assert all(len(c.layout.dim) == 1 for c in commands)
    assert plant.alive()


def test_integers_where_floats_are_expected_are_taken_as_floats(ros_nodes, ros_probe, tmp_path):
    """`m1: 1`, `poles: [-10]`, `payload: 1` in the params file; an integer set at run time."""
    document = yaml.safe_load(PAPER_YAML.read_text())
    params = document['/**']['ros__parameters']
    params['robot']['m1'] = 1
    params['controller']['poles'] = [-10]
    params['payload'] = 1
    params['command_timeout'] = 10
    path = tmp_path / 'integers.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    plant = ros_nodes.start('plant', params_file=path)
    controller = ros_nodes.start('controller', params_file=path)
    assert plant.wait_for_output('plant ready: payload 1 kg', 30), plant.output()
    assert controller.wait_for_output('controller ready: link_fl, gains [10000.0, 4000.0, '
                                      '600.0, 40.0]', 30), controller.output()
    probe = ros_probe
    wait_for_plant_and_controller(probe)
    values = probe.get_parameters('plant', ['robot.m1', 'payload', 'command_timeout',
                                            'controller.poles'])
    assert values == {'robot.m1': 1.0, 'payload': 1.0, 'command_timeout': 10.0,
                      'controller.poles': [-10.0]}
    assert all(isinstance(v, float) for v in (values['robot.m1'], values['payload']))
    (result,) = probe.set_parameters('controller', {'payload': 2})
    assert result.successful, result.reason
    assert probe.get_parameters('controller', ['payload']) == {'payload': 2.0}
    assert probe.trigger('/controller/reset')[0]


def test_the_plant_survives_ends_of_trial_at_info_then_warning_level(ros_nodes, ros_probe):
    """Finished (logged at info), timed out and stopped (warning), finished again.

    rclpy refuses a logging call site whose severity changes; the plant's one call site for
    both killed it at its first warning-level end after an info-level one. The controller is
    told rotor names the plant does not publish, so that it sends nothing, to time a trial out
    or stop it mid-way; each end status says how the trial ended.
    """
    plant = ros_nodes.start('plant', 'path.duration:=0.05', 'command_timeout:=0.5')
    ros_nodes.start('controller', 'path.duration:=0.05')
    probe = ros_probe
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    wait_for_plant_and_controller(probe)
    ends = []
    published = ['joint1_rotor', 'joint2_rotor']
    for rotors, stop in ((published, False), (['a', 'b'], False), (['a', 'b'], True),
                         (published, False)):
        assert probe.set_parameters('controller', {'rotor_joints': rotors})[0].successful
        assert probe.trigger('/controller/reset')[0] and probe.trigger('/plant/reset')[0]
        ok, message = probe.start_plant()
        assert ok, message
        run = run_id_of(message)
        if stop:
            assert probe.trigger('/plant/stop') == (True, 'stopped')
        assert probe.spin_until(lambda run=run: plant_end(diagnostics, run) is not None)
        status, values = plant_end(diagnostics, run)
        ends.append((status.message, values['end']))
    assert ends == [('trial finished', 'finished'),
                    ('no valid command answered step 0 within 0.5 s', 'timeout'),
                    ('stopped by ~/stop', 'stopped'), ('trial finished', 'finished')]
    assert plant.alive(), plant.output()
    assert 'Logger severity cannot be changed' not in plant.output()


def test_the_controller_finds_rotors_under_the_names_rotor_joints_gives(ros_nodes, ros_probe,
                                                                       paper_config):
    """rotor_joints renames the motor joints on /joint_states; the command is the law's.

    Reference: the in-process law (fjr_controller.trial.Controller) at t = 0 for the same state,
    bit for bit (the same compiled Function); a wrong count is refused at ~/reset.
    """
    ros_nodes.start('controller', "rotor_joints:=['shoulder_motor', 'elbow_motor']")
    probe = ros_probe
    _, commands = probe.collect(COMMAND_TOPIC, Float64MultiArray)
    publisher = probe.publisher(STATE_TOPIC, JointState)
    assert probe.wait_for_graph(subscribers={STATE_TOPIC: {'controller'}},
                                publishers={COMMAND_TOPIC: {'controller'}})
    setup = setup_trial(paper_config, 0.0)
    x = setup.x0
    msg = JointState(name=['elbow_motor', 'joint2', 'shoulder_motor', 'joint1'],
                     position=[x[3], x[1], x[2], x[0]], velocity=[x[7], x[5], x[6], x[4]],
                     effort=[0.0] * 4)
    publisher.publish(msg)
    assert probe.spin_until(lambda: len(commands) == 1), 'the renamed rotors were not found'
    assert list(commands[0].data) == list(setup.law.torque(0.0, x))
    (result,) = probe.set_parameters('controller', {'rotor_joints': ['only_one']})
    assert not result.successful and 'rotor_joints names 1 joints; the arm has 2' in result.reason


def test_the_controller_refuses_repeated_names_and_keeps_eight_orders(ros_domain_id, monkeypatch,
                                                                     capfd, paper_config):
    """A JointState naming joint1 twice: a warning naming it, no command; 20,000 orders: 8 kept.

    The controller node runs in this process (its own ROS domain, nothing else in it) and gets
    the states through its callback (as CDR: its subscription is raw). Reference for the
    commands: the in-process law at t = 0, bit for bit. Before, the first joint1 was taken
    silently and every order was kept.
    """
    import rclpy

    from fjr_controller.node import ControllerNode
    from fjr_sim.state import ORDERS_KEPT

    monkeypatch.setenv('ROS_DOMAIN_ID', str(ros_domain_id))
    x = setup_trial(paper_config, 0.0).x0
    values = dict(zip(('joint1', 'joint2', 'joint1_rotor', 'joint2_rotor'), zip(x[:4], x[4:])))

    def state(names):
        position = [values.get(n, (0.5, 0.0))[0] for n in names]
        velocity = [values.get(n, (0.5, 0.0))[1] for n in names]
        return encode_joint_state(0, names, position, velocity, ())  # as the node takes it

    info = {'source_timestamp': 0, 'received_timestamp': 0}  # the middleware's (fjr_ros.loop)

    rclpy.init(domain_id=ros_domain_id)
    try:
        node = ControllerNode()
        sent = []
        monkeypatch.setattr(node._command_pub, 'publish', lambda m: sent.append(list(m.data)))
        try:
            with node._loop.lock:
                node._on_state(state(('joint1', 'joint2', 'joint1', 'joint1_rotor',
                                      'joint2_rotor')), info)
                assert sent == []
                for i in range(20_000):
                    node._on_state(state(('joint2_rotor', f'sensor{i}', 'joint1', 'joint2',
                                          'joint1_rotor')), info)
                assert len(node._indices) == ORDERS_KEPT
        finally:
            node.destroy_node()
    finally:
        rclpy.try_shutdown()
    assert 'joint state names joint1 more than once' in capfd.readouterr().err
    law = setup_trial(paper_config, 0.0).law
    assert len(sent) == 20_000 and sent[0] == list(law.torque(0.0, x))
