"""The plant, controller and supervisor executables over ROS 2: wiring, refusals, parity.

Every test starts the executables colcon installed (resolved through the ament index, as
`ros2 run fjr <exe>` does) with config/paper.yaml and use_sim_time, in a ROS domain of its own
test run, and stops them at its end (fixture `ros_nodes`). A test-side node (`ros_probe`) talks
to them. References: the pure lockstep loop fjr_controller.trial.simulate, the pure law
`setup_trial(config, payload).law.torque`, and fjr_sim.plant.Plant, compared bit for bit
(same functions, same integer-nanosecond sample times).
"""

from dataclasses import replace
import fcntl
import math
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
import numpy as np
import pytest
from ros_fixtures import (
    DISCOVERY_RANGE,
    LOCALHOST,
    claim_domain,
    nodes_in_domain,
    plant_end,
    report,
    stamp_ns,
)
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from fjr_controller.trial import setup_trial, simulate
from fjr_ros.main import ensure_localhost_discovery
from fjr_sim.node import CLOCK_STEPS_DEFAULT
from fjr_sim.plant import Plant
from fjr_sim.state import joint_indices, joint_state_names, state_from_joints
from fjr_sim.topics import COMMAND_TOPIC

TRIAL_TIMEOUT_S = 120.0
DISCOVERY_LINE = f'{DISCOVERY_RANGE}={LOCALHOST}'
JOINTS = ('joint1', 'joint2')  # the planar arm of config/paper.yaml
JOINT_NAMES = joint_state_names(JOINTS)


def states_of(messages, joints=JOINTS):
    """The fjr state tuples of JointState messages (joints looked up by name)."""
    out = []
    for m in messages:
        indices = joint_indices(m.name, joints)
        out.append(state_from_joints(indices, m.position, m.velocity))
    return out


def run_id_of(message):
    """The run number in the plant's ~/start answer 'run <n>'."""
    return int(message.split()[-1])


def controller_statuses(diagnostics, event):
    """Values of the controller's `event` statuses (fjr_sim.protocol), in order."""
    out = []
    for array in diagnostics:
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name == 'fjr/controller' and values.get('event') == event:
                out.append(values)
    return out


def wait_for_plant_and_controller(probe):
    """Both nodes up and wired: their topics matched and their services answering."""
    assert probe.wait_for_graph(
        publishers={'/joint_states': {'plant'}, '/clock': {'plant'},
                    COMMAND_TOPIC: {'controller'}},
        subscribers={'/joint_states': {'controller'}, COMMAND_TOPIC: {'plant'}}), (
        'the plant and controller nodes did not appear')


def clock_stamps(last_step, every, period):
    """The /clock stamps [ns] of a trial: every `every` steps, and at its last step."""
    steps = list(range(0, last_step + 1, every))
    if steps[-1] != last_step:
        steps.append(last_step)
    return [k * period for k in steps]


def rows(array):
    """A numpy array's rows as tuples of floats (to compare with messages exactly)."""
    return [tuple(r) for r in np.asarray(array).tolist()]


def with_method(config, method):
    """`config` with controller.method switched."""
    return replace(config, controller=replace(config.controller, method=method))


# -- lockstep and free running -------------------------------------------------------------------

def test_lockstep_trial_over_ros_equals_the_pure_loop(ros_nodes, ros_probe, paper_config,
                                                      pytestconfig):
    """One trial, plant and controller as processes: every state and command bit for bit.

    The plant starts from the trial's design initial state (parameter initial_state); the
    reference is fjr_controller.trial.simulate of the same setup in this process.
    """
    plant = ros_nodes.start('plant')
    controller = ros_nodes.start('controller')
    probe = ros_probe
    _, states = probe.collect('/joint_states', JointState)
    _, clock = probe.collect('/clock', Clock)
    _, commands = probe.collect(COMMAND_TOPIC, Float64MultiArray)
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    wait_for_plant_and_controller(probe)
    setup = setup_trial(paper_config, 0.0)
    (result,) = probe.set_parameters('plant', {'initial_state': list(setup.x0)})
    assert result.successful, result.reason
    assert probe.trigger('/controller/reset')[0]
    assert probe.trigger('/plant/reset')[0]

    start = time.monotonic()
    ok, message = probe.start_plant()
    assert ok, message
    n = setup.steps + 1
    assert probe.spin_until(lambda: plant_end(diagnostics, run_id_of(message)) is not None,
                            TRIAL_TIMEOUT_S), 'the trial did not end'
    wall = time.monotonic() - start
    period = setup.period_ns
    clocks = clock_stamps(setup.steps, CLOCK_STEPS_DEFAULT, period)
    assert probe.spin_until(
        lambda: len(states) >= n and len(commands) >= n and len(clock) >= len(clocks))
    status, values = plant_end(diagnostics, run_id_of(message))
    assert status.level == DiagnosticStatus.OK and status.message == 'trial finished'
    assert values['steps'] == str(setup.steps) and values['rejected_commands'] == '0'

    sim_states, sim_commands, reason, _ = simulate(setup)
    assert reason == '' and len(sim_states) == n
    assert len(states) == n and len(commands) == n
    assert all(list(m.name) == list(JOINT_NAMES) for m in states)
    assert [stamp_ns(m.header.stamp) for m in states] == [k * period for k in range(n)]
    assert [stamp_ns(c.clock) for c in clock] == clocks
    assert states_of(states) == rows(sim_states)
    assert [tuple(c.data) for c in commands] == rows(sim_commands)
    # Efforts: link = spring torque K·(θ − q), rotor = the torque applied over the last period.
    c = paper_config
    replay = Plant(c.robot, c.motor, c.plant, 0.0, period, setup.x0)
    K = c.robot.K
    for k in range(1, n):
        applied = replay.step(sim_commands[k - 1].tolist())
        m, s = states[k], sim_states[k].tolist()
        assert tuple(m.effort) == (K * (s[2] - s[0]), K * (s[3] - s[1]), *applied)
    assert plant.alive() and controller.alive()
    report(pytestconfig, f'\nlockstep trial over ROS: {setup.steps} steps in {wall:.2f} s '
                         f'({setup.steps / wall:.0f} steps/s), identical to the pure loop')


def test_a_trial_that_starts_past_the_runaway_limits_ends_at_once(ros_nodes, ros_probe,
                                                                  paper_config):
    """plant.runaway_angle below the path's start (q2 ≈ 1.47 rad): the pure loop stops at k = 0."""
    ros_nodes.start('plant', 'plant.runaway_angle:=1.0')
    ros_nodes.start('controller')
    probe = ros_probe
    _, states = probe.collect('/joint_states', JointState)
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    wait_for_plant_and_controller(probe)
    config = replace(paper_config, plant=replace(paper_config.plant, runaway_angle=1.0))
    setup = setup_trial(config, 0.0)
    (result,) = probe.set_parameters('plant', {'initial_state': list(setup.x0)})
    assert result.successful, result.reason
    assert probe.trigger('/controller/reset')[0] and probe.trigger('/plant/reset')[0]
    ok, message = probe.start_plant()
    assert ok, message
    assert probe.spin_until(lambda: plant_end(diagnostics, run_id_of(message)) is not None, 30)
    probe.spin_for(0.5)
    status, values = plant_end(diagnostics, run_id_of(message))
    sim_states, _, reason, _ = simulate(setup)
    assert status.level == DiagnosticStatus.ERROR and status.message == reason
    assert values['steps'] == str(len(sim_states) - 1)
    assert states_of(states) == rows(sim_states)


def test_mode_free_runs_an_emulated_arm_on_the_wall_clock(ros_nodes, ros_probe, pytestconfig):
    """Mode free: at rest at rest_pose, states on the period grid, commands held, then none.

    The last command is held for command_timeout, then zero torque; no /clock. Every second it
    says how late its states went out since the first command (a `timing` status of fjr/plant).

    Reference: the rest state written out (the paper arm has no gravity: the springs are
    unloaded and the holding torque is 0); the applied torque is the rotor effort of each state.
    """
    ros_nodes.start('plant', 'mode:=free', 'rest_pose:=[0.2, 1.2]', 'command_timeout:=0.2',
                    'use_sim_time:=false')
    probe = ros_probe
    _, states = probe.collect('/joint_states', JointState)
    _, clock = probe.collect('/clock', Clock)
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    publisher = probe.publisher(COMMAND_TOPIC, Float64MultiArray)
    assert probe.spin_until(lambda: len(states) >= 300, 60), f'{len(states)} states'
    period = 1_000_000
    stamps = [stamp_ns(m.header.stamp) for m in states]
    assert set(np.diff(stamps).tolist()) == {period}
    assert all(tuple(m.position) == (0.2, 1.2, 0.2, 1.2) and not any(m.velocity)
               for m in states), 'the arm at rest moved'
    assert probe.spin_until(lambda: publisher.get_subscription_count() >= 1, 30)
    seen = len(states)
    publisher.publish(Float64MultiArray(data=[0.05, 0.0]))
    assert probe.spin_until(lambda: any(m.effort[2] == 0.05 for m in states[seen:]), 10)
    pushed = next(k for k in range(seen, len(states)) if states[k].effort[2] == 0.05)
    assert probe.spin_until(lambda: len(states) > pushed and states[-1].effort[2] == 0.0
                            and states[-1].velocity[2] > 0.0, 10), 'no zero torque after 0.2 s'
    stopped = next(k for k in range(pushed, len(states)) if states[k].effort[2] == 0.0)
    held_ns = stamps_of(states)[stopped] - stamps_of(states)[pushed]
    # Periods at the command: at least the timeout's (the wait starts at the first state sent
    # after the command came, and no period after it begins before that state's due time); at
    # most one more and the time the states took to go out (late under load: a burst).
    assert 200_000_000 <= held_ns <= 250_000_000, held_ns
    held = held_ns / 1e9
    assert clock == []

    def punctuality():
        return [{kv.key: kv.value for kv in status.values} for array in diagnostics
                for status in array.status if status.name == 'fjr/plant'
                and any(kv.key == 'event' and kv.value == 'timing' for kv in status.values)]

    assert probe.spin_until(lambda: any(int(v['states_sent']) >= 100 for v in punctuality()), 10)
    sent = next(v for v in punctuality() if int(v['states_sent']) >= 100)
    p50, p99, largest = (float(sent[f'sent_late_{k}_ms']) for k in ('p50', 'p99', 'max'))
    assert 0.0 <= p50 <= p99 <= largest and 0.0 <= float(sent['sent_after_period_share']) <= 1
    report(pytestconfig, f'\nmode free: the command held {held:.3f} s, then zero torque; '
           f'its states went out p50 {p50:.3f} ms, p99 {p99:.3f} ms late')


def test_a_controller_on_a_real_arm_reports_its_timing_when_no_state_comes(ros_nodes,
                                                                            ros_probe):
    """Hardware mode, no arm: a `timing` status every second all the same, of no states.

    While states come the loop's thread publishes it after a command (test_hardware's runs);
    with none, the node's timer does. Reference: the node's contract, one status per TIMING_S
    (1 s, by the statuses' wall-clock stamps: at least 0.9 s apart), the figures of a run
    that saw nothing.
    """
    ros_nodes.start('controller', 'hardware:=true', 'use_sim_time:=false')
    _, diagnostics = ros_probe.collect('/diagnostics', DiagnosticArray)

    def timings():
        return [(stamp_ns(array.header.stamp), {kv.key: kv.value for kv in status.values})
                for array in diagnostics for status in array.status
                if status.name == 'fjr/controller'
                and any(kv.key == 'event' and kv.value == 'timing' for kv in status.values)]

    assert ros_probe.spin_until(lambda: len(timings()) >= 3, 30), timings()
    (first, a), (second, b), (third, _) = timings()[:3]
    assert a['states'] == b['states'] == '0' and a['final'] == b['final'] == 'false'
    assert a['unanswered_share'] == '0.0' and a['tag'] == b['tag']
    assert second - first >= 900_000_000 and third - second >= 900_000_000, (first, second)


def stamps_of(messages):
    """Integer-nanosecond stamps of messages with a header."""
    return [stamp_ns(m.header.stamp) for m in messages]


# -- refusals ------------------------------------------------------------------------------------

MALFORMED = ([1.0], [1.0, 2.0, 3.0], [math.nan, 0.0], [0.0, math.inf], [])


def plant_started_alone(ros_nodes, probe, *parameters):
    """A plant (`parameters`) in a trial at its first state, the probe its command publisher.

    Returns (plant, states, diagnostics, command publisher, the ~/start answer).
    """
    plant = ros_nodes.start('plant', *parameters)
    subscription, states = probe.collect('/joint_states', JointState)
    _, diagnostics = probe.collect('/diagnostics', DiagnosticArray)
    publisher = probe.publisher(COMMAND_TOPIC, Float64MultiArray)
    assert probe.spin_until(lambda: publisher.get_subscription_count() >= 1
                            and subscription.get_publisher_count() >= 1, 30)
    probe.spin_for(0.5)
    ok, message = probe.start_plant()
    assert ok, message
    assert probe.spin_until(lambda: len(states) == 1)
    return plant, states, diagnostics, publisher, message


def test_malformed_commands_are_rejected_and_the_plant_keeps_running(ros_nodes, ros_probe,
                                                                    paper_config):
    """Wrong length or non-finite commands: logged, not stepped; a valid one still is."""
    probe = ros_probe
    plant, states, diagnostics, publisher, message = plant_started_alone(ros_nodes, probe)

    for data in MALFORMED:
        publisher.publish(Float64MultiArray(data=data))
    assert plant.wait_for_output('rejected command', 10), plant.output()
    probe.spin_for(1.0)
    assert len(states) == 1, 'a malformed command advanced the plant'

    valid = (0.05, -0.02)
    publisher.publish(Float64MultiArray(data=list(valid)))
    assert probe.spin_until(lambda: len(states) == 2), 'a valid command was not answered'
    x0 = states_of(states)[0]
    c = paper_config
    reference = Plant(c.robot, c.motor, c.plant, 0.0, c.controller.period_ns, x0)
    reference.step(valid)
    assert stamp_ns(states[1].header.stamp) == c.controller.period_ns
    assert states_of(states)[1] == reference.state

    assert probe.trigger('/plant/stop') == (True, 'stopped')
    assert probe.spin_until(lambda: plant_end(diagnostics, run_id_of(message)) is not None)
    _, values = plant_end(diagnostics, run_id_of(message))
    assert values['rejected_commands'] == repr(len(MALFORMED))
    assert values['steps'] == '1'
    assert plant.alive()


PLANT_REFUSALS = [
    ('robot.K', -1.0, 'robot.K'),  # per joint (dynamically typed): the set-parameters callback
    ('robot.K', 0.0, 'robot.K'),  # K > 0
    ('payload', -1.0, 'payload'),
    ('mode', 'bogus', 'mode'),
    ('initial_state', [0.0, 1.0], 'initial_state'),
    ('controller.rate_hz', 0.0, 'controller.rate_hz'),
    ('clock_steps', 0, 'clock_steps'),
]
CONTROLLER_REFUSALS = [
    ('controller.method', 'bogus', 'controller.method'),
    ('controller.poles', [1.0], 'controller.poles'),
    ('payload', -1.0, 'payload'),
    ('robot.K', [1.0], 'robot.K'),  # one value per joint, or one for all: not 1 for 2
]


def test_out_of_range_parameters_are_refused_with_a_reason(ros_nodes, ros_probe):
    """rcl_interfaces SetParameters with a bad value: refused, reason given, node unchanged."""
    plant = ros_nodes.start('plant')
    controller = ros_nodes.start('controller')
    probe = ros_probe
    wait_for_plant_and_controller(probe)
    for node, refusals in (('plant', PLANT_REFUSALS), ('controller', CONTROLLER_REFUSALS)):
        before = probe.get_parameters(node, [name for name, _, _ in refusals])
        for name, value, mention in refusals:
            (result,) = probe.set_parameters(node, {name: value})
            assert not result.successful, f'/{node} accepted {name} = {value!r}'
            assert result.reason, f'/{node} refused {name} = {value!r} without a reason'
            assert mention in result.reason or name in result.reason, result.reason
        assert probe.get_parameters(node, before) == before
    # Both still answer, and still take a valid change.
    ok, message = probe.trigger('/controller/reset')
    assert ok and message.startswith('link_fl, gains')
    (result,) = probe.set_parameters('plant', {'payload': 0.5})
    assert result.successful, result.reason
    assert probe.trigger('/plant/reset') == (True, 'reset: payload 0.5 kg')
    assert plant.alive() and controller.alive()


# -- discovery range -----------------------------------------------------------------------------

def test_entry_points_default_to_localhost_discovery(ros_nodes, tmp_path):
    """With ROS_AUTOMATIC_DISCOVERY_RANGE unset, each entry point sets LOCALHOST and logs it.

    ROS_LOCALHOST_ONLY=1 keeps DDS on this host even if an entry point failed to set the range;
    the log line shows the variable the node itself sees.
    """
    safety = {'ROS_LOCALHOST_ONLY': '1'}
    started = [
        ros_nodes.start('plant', env=safety, unset=[DISCOVERY_RANGE]),
        ros_nodes.start('controller', env=safety, unset=[DISCOVERY_RANGE]),
        ros_nodes.start('dlcc', 'plant:=absent_plant', 'controller:=absent_controller',
                        f'out:={tmp_path / "out"}', f'bags:={tmp_path / "bags"}',
                        env=safety, unset=[DISCOVERY_RANGE]),
    ]
    for process in started:
        assert DISCOVERY_RANGE not in process.popen.args  # not passed on the command line
        assert process.wait_for_output(DISCOVERY_LINE, 30), (
            f'{process.name} did not log {DISCOVERY_LINE}:\n{process.output()}')


def test_a_users_discovery_range_is_kept(ros_nodes, monkeypatch):
    """An explicit value is kept: LOCALHOST by a started node; 'OFF' checked in this process."""
    plant = ros_nodes.start('plant', env={DISCOVERY_RANGE: LOCALHOST})
    assert plant.wait_for_output(DISCOVERY_LINE, 30), plant.output()
    monkeypatch.setenv(DISCOVERY_RANGE, 'OFF')  # no rclpy.init here: nothing runs DDS with it
    assert ensure_localhost_discovery() == 'OFF'
    monkeypatch.delenv(DISCOVERY_RANGE)
    assert ensure_localhost_discovery() == LOCALHOST


# -- the controller ------------------------------------------------------------------------------

OFFSETS_NS = (0, 1_000_000, 2_500_000, 7_000_000, 1_234_567_891)  # from the first stamp
REORDERED = ('joint2_rotor', 'gripper', 'joint1', 'joint2', 'joint1_rotor')


def joint_state(stamp, state, names=REORDERED):
    """A JointState with state tuple `state` under `names` ('gripper': 0.5 rad, 0 rad/s)."""
    position = dict(zip(JOINT_NAMES, state[:4]), gripper=0.5)
    velocity = dict(zip(JOINT_NAMES, state[4:]), gripper=0.0)
    m = JointState(name=list(names), position=[position[n] for n in names],
                   velocity=[velocity[n] for n in names], effort=[])
    m.header.stamp.sec, m.header.stamp.nanosec = divmod(stamp, 1_000_000_000)
    return m


def near(x0, rng, count):
    """`count` states scattered around `x0` (seeded)."""
    return [tuple((np.asarray(x0) + rng.normal(0.0, 1e-3, len(x0))).tolist())
            for _ in range(count)]


def test_controller_looks_joints_up_by_name(ros_nodes, ros_probe, paper_config):
    """Joints in another order (and an extra one): commands equal the pure law's, bit for bit."""
    controller = ros_nodes.start('controller')
    probe = ros_probe
    subscription, commands = probe.collect(COMMAND_TOPIC, Float64MultiArray)
    publisher = probe.publisher('/joint_states', JointState)
    assert probe.spin_until(lambda: publisher.get_subscription_count() >= 1
                            and subscription.get_publisher_count() >= 1, 30)
    probe.spin_for(0.5)
    rng = np.random.default_rng(20240605)

    # A state without the rotor joints is refused by name, and sets no time origin.
    x0 = setup_trial(paper_config, 0.0).x0
    publisher.publish(joint_state(0, x0, names=('joint1', 'joint2')))
    assert controller.wait_for_output('joint state lacks joint1_rotor, joint2_rotor', 10)

    for config, payload, origin in ((paper_config, 0.0, 7_000_000_000),
                                    (with_method(paper_config, 'joint_fl'), 0.75, 0)):
        method = config.controller.method
        if method != paper_config.controller.method:
            (a, b) = probe.set_parameters('controller', {'controller.method': method,
                                                         'payload': payload})
            assert a.successful and b.successful, (a.reason, b.reason)
            assert probe.trigger('/controller/reset')[0]
        setup = setup_trial(config, payload)
        sent = list(zip(OFFSETS_NS, near(setup.x0, rng, len(OFFSETS_NS))))
        commands.clear()
        for offset, state in sent:
            publisher.publish(joint_state(origin + offset, state))
        assert probe.spin_until(lambda: len(commands) == len(OFFSETS_NS)), (
            f'{len(commands)} of {len(sent)} commands; controller log:\n{controller.output()}')
        for (offset, state), command in zip(sent, commands):
            t = ((origin + offset) - origin) / 1e9  # as the node: stamp minus the first stamp
            assert tuple(command.data) == setup.law.torque(t, state), (method, t)
    assert controller.alive()


# -- process handling ----------------------------------------------------------------------------

def test_nodes_exit_cleanly_on_sigint(ros_nodes, ros_probe):
    """Ctrl-C (SIGINT), as under `ros2 run`: each node exits 0, without a traceback."""
    started = [ros_nodes.start('plant'), ros_nodes.start('controller')]
    probe = ros_probe
    wait_for_plant_and_controller(probe)
    assert {'plant', 'controller'} <= set(probe.node.get_node_names())
    for process in started:
        code = ros_nodes.stop(process)
        assert process.stopped_by == signal.SIGINT, f'{process.name} needed {process.stopped_by}'
        assert code == 0, f'{process.name} exited {code}:\n{process.output()}'
        assert 'Traceback' not in process.output(), process.output()


@pytest.mark.parametrize('name', ['plant', 'controller'])
def test_each_node_logs_that_it_is_ready(ros_nodes, name):
    """The startup line of each node: what it runs with (read from the packaged defaults)."""
    process = ros_nodes.start(name)
    ready = {'plant': 'plant ready: payload 0 kg, lockstep, period 1000000 ns, 5000 steps',
             'controller': 'controller ready: link_fl, gains [10000.0, 4000.0, 600.0, 40.0]'}
    assert process.wait_for_output(ready[name], 30), process.output()


# -- the domain fixture --------------------------------------------------------------------------

def test_a_domain_held_by_another_test_run_is_skipped(tmp_path):
    """claim_domain takes the first id whose lock file no other process holds (flock)."""
    pattern = str(tmp_path / 'domain_{}.lock')
    with open(pattern.format(41), 'a') as other_run:
        fcntl.flock(other_run, fcntl.LOCK_EX | fcntl.LOCK_NB)
        domain, lock = claim_domain(range(41, 43), pattern, in_use=lambda d: [])
        try:
            assert domain == 42
        finally:
            lock.close()
    domain, lock = claim_domain(range(41, 43), pattern, in_use=lambda d: [])
    lock.close()
    assert domain == 41  # released with its holder


def test_a_domain_where_nodes_run_is_skipped(ros_nodes, ros_domain_id, tmp_path):
    """A domain whose graph has nodes (here a plant of this test) is not claimed."""
    plant = ros_nodes.start('plant')
    assert plant.wait_for_output('plant ready', 30), plant.output()
    pattern = str(tmp_path / 'domain_{}.lock')
    with pytest.raises(pytest.fail.Exception, match=r"nodes seen: \{\d+: \['plant'\]\}"):
        # (discovery can take seconds on a loaded machine; the check ends once it sees a node)
        claim_domain(range(ros_domain_id, ros_domain_id + 1), pattern,
                     in_use=lambda d: nodes_in_domain(d, 30.0))
