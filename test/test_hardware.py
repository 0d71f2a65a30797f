"""The hardware flow against fjr's emulated arm: approach, path, stop, verdict, bag, summary.

`python -m fjr_dlcc.launch_hardware --emulated` starts the plant node in mode free (a simulated
arm on the wall clock, speaking only the ros2_control topics), the controller and the hardware
supervisor, from the colcon-built workspace, in a ROS domain of this test's own. The task is
short: the paper's arm, rest to rest over 3 s along a 9th-order polynomial (0.3 of the paper
path's span; in process its link_fl DLCC is 0.75 kg), the arm starting at rest off the path's
start, at RATE_HZ: an eighth of the README demo's 1 kHz, so that a machine half as fast as
this one, and loaded, keeps up (a run whose loop did not is a fault, not a verdict).
References: the verdict recomputed here from the recording alone (rosbags; the tip by the
two-link forward kinematics and the band by eq. 9, both written out); the in-process study of
the same task for the guided search.
"""

import json
import math
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

from conftest import PAPER_YAML
import numpy as np
import pytest
from ros_fixtures import claim_domain, node_env, nodes_in_domain, start_in_own_group, stop_group
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
import yaml

from fjr_dlcc.study import study_method
from fjr_sim.params import load_config

SPAN = 0.3  # of the paper path's joint span
DURATION = 3.0  # [s]
RATE_HZ = 125.0  # the control rate of the emulated arm and the controller [Hz]
SMOOTHSTEP = {5: 126, 6: -420, 7: 540, 8: -315, 9: 70}  # s⁵ … s⁹ of the 9th-order rest-to-rest
Q0 = (0.051340167835932315, 1.468115991123032)  # the paper path's start (elbow up) [rad]
DQ = (0.3319423341329829, 0.1064303444609826)  # its end minus its start [rad]
REST = (Q0[0] + 0.02, Q0[1] - 0.02)  # where the emulated arm starts at rest [rad]
RUN_S = 120.0  # bound of one launcher run [s]
EXIT_S = 5.0


def task_overlay(path):
    """The short rest-to-rest task as an overlay of config/paper.yaml."""
    q = {f'joint{j + 1}': [Q0[j], 0.0, 0.0, 0.0, 0.0] + [
        SPAN * DQ[j] * a / DURATION ** k for k, a in SMOOTHSTEP.items()] for j in range(2)}
    document = {'/**': {'ros__parameters': {
        'path': {'type': 'joint', 'duration': DURATION, 'q': q},
        'controller': {'rate_hz': RATE_HZ},
        'study': {'name': 'hardware', 'methods': ['link_fl'], 'payload_step': 0.5,
                  'tolerance': 0.25, 'probe_steps': 0, 'max_payload': 4.0}}}}
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


@pytest.fixture
def hardware_domain():
    """A ROS_DOMAIN_ID of this test's own (as test_faults' fault_domain)."""
    domain, lock = claim_domain(in_use=lambda d: nodes_in_domain(d, 0.5))
    try:
        yield domain
    finally:
        lock.close()


class Launch:
    """One run of the hardware launcher in `root` (its output in files)."""

    def __init__(self, ros_workspace, domain, root, *options, stdin=None):
        self.root = root
        self.out, self.bags = root / 'out', root / 'bags'
        overlay = task_overlay(root / 'task.yaml')
        command = [sys.executable, '-m', 'fjr_dlcc.launch_hardware', '--config', str(PAPER_YAML),
                   '--config', str(overlay), '--emulated', '--rest-pose',
                   ','.join(map(repr, REST)), '--out', str(self.out), '--bags', str(self.bags),
                   *options]
        env = node_env(ros_workspace, domain, root / 'ros_log')
        self.stdout, self.stderr = root / 'launch.stdout', root / 'launch.stderr'
        if stdin is None:
            self.popen = start_in_own_group(command, env, root, self.stdout, self.stderr)
        else:
            with open(self.stdout, 'wb') as out, open(self.stderr, 'wb') as err:
                self.popen = subprocess.Popen(command, env=env, cwd=root, stdin=subprocess.PIPE,
                                              stdout=out, stderr=err, start_new_session=True)
            self.popen.stdin.write(stdin.encode())
            self.popen.stdin.close()

    def output(self):
        """Everything it wrote so far."""
        return self.stdout.read_text(errors='replace') + self.stderr.read_text(errors='replace')

    def wait_for(self, text, timeout=RUN_S):
        """Until `text` is in its output (the test fails if it ends first)."""
        deadline = time.monotonic() + timeout
        while text not in self.output():
            assert self.popen.poll() is None, f'ended before {text!r}:\n{self.output()[-3000:]}'
            assert time.monotonic() < deadline, f'no {text!r} within {timeout} s'
            time.sleep(0.01)

    def finish(self, timeout=RUN_S):
        """Its exit code (every process of it gone)."""
        try:
            return self.popen.wait(timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f'the launcher did not exit within {timeout} s:\n{self.output()[-3000:]}')
        finally:
            stop_group(self.popen)

    def summary(self):
        """Its summary.json."""
        return json.loads((self.out / 'summary.json').read_text())


def recorded(folder, topics):
    """{topic: [(log time, message)]} of a recording, decoded by rosbags."""
    store = get_typestore(Stores.ROS2_JAZZY)
    out = {t: [] for t in topics}
    with Reader(folder) as reader:
        wanted = [c for c in reader.connections if c.topic in out]
        for connection, stamp, raw in reader.messages(connections=wanted):
            out[connection.topic].append((stamp, store.deserialize_cdr(raw, connection.msgtype)))
    return out


def independent_verdict(summary, folder, config):
    """(max tip error [m], max utilization) of the recorded path part, computed here.

    The tip by the planar two-link forward kinematics written out here, the desired tip by the
    overlay's polynomial at each state's time, the band by eq. 9 at the recorded rotor speed for
    the law's torque answering that state.
    """
    def forward_kinematics(l1, l2, q1, q2):
        return (l1 * math.cos(q1) + l2 * math.cos(q1 + q2),
                l1 * math.sin(q1) + l2 * math.sin(q1 + q2))

    messages = recorded(folder, ['/joint_states', '/fjr/controller/commanded'])
    law = {m.header.stamp.sec * 10**9 + m.header.stamp.nanosec: m.effort
           for _, m in messages['/fjr/controller/commanded']}
    # Plan time 0 is the first state the controller answered in the plan; the path begins
    # approach_s later (not necessarily on a state: its stamps are on the period grid).
    path_start = min(law) + round(summary['plan']['approach_s'] * 1e9)
    start, end = summary['path_start_stamp_ns'], summary['path_end_stamp_ns']
    r = config.robot
    errors, utilizations = [], []
    for _, m in messages['/joint_states']:
        stamp = m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
        if not start <= stamp <= end or stamp not in law:
            continue
        q = dict(zip(m.name, m.position))
        dq = dict(zip(m.name, m.velocity))
        t = min(max((stamp - path_start) / 1e9, 0.0), DURATION)
        s = t / DURATION
        desired = [Q0[j] + SPAN * DQ[j] * sum(a * s ** k for k, a in SMOOTHSTEP.items())
                   for j in range(2)]
        tip = forward_kinematics(r.l1, r.l2, q['joint1'], q['joint2'])
        goal = forward_kinematics(r.l1, r.l2, *desired)
        errors.append(math.dist(tip, goal))
        for i, name in enumerate(('joint1_rotor', 'joint2_rotor')):
            tau, speed = law[stamp][i], dq[name]
            top, bottom = 0.424 - 0.424 * speed, -0.424 - 0.424 * speed
            utilizations.append(tau / top if tau >= 0 else tau / bottom)
    return max(errors), max(utilizations)


@pytest.fixture
def cpu_hogs(request):
    """With `hog`, a busy loop on every core for the test (stopped by pid after it)."""
    hogs = [subprocess.Popen([sys.executable, '-c', 'while True: pass'])
            for _ in range(os.cpu_count() if request.param else 0)]
    try:
        yield len(hogs)
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


@pytest.mark.parametrize(('payload', 'passes', 'cpu_hogs'),
                         [(0.5, True, False), (1.0, False, False), (0.5, True, True)],
                         indirect=['cpu_hogs'], ids=['0.5 kg', '1.0 kg', '0.5 kg, CPU hog'])
def test_a_run_on_the_emulated_arm_is_carried_out_and_judged(ros_workspace, hardware_domain,
                                                             tmp_path, payload, passes,
                                                             cpu_hogs, pytestconfig):
    """Approach from rest off the path, the path, the stop: exit 0, a verdict, a bag.

    0.5 kg passes, 1.0 kg (a third over the DLCC) fails on the actuator; the summary's verdict
    equals the one computed here from the recording alone, to 1e-12. 0.5 kg passes too with a
    busy loop on every core (the controller and the emulated arm are real-time, where allowed).
    """
    run = Launch(ros_workspace, hardware_domain, tmp_path, '--payload', repr(payload))
    code = run.finish()
    output = run.output()
    assert code == 0, output[-3000:]
    summary = run.summary()
    assert summary['aborted'] == '' and summary['passed'] is passes, summary
    verdict = summary['verdict']
    assert verdict['binding'] == ('actuator' if not passes else verdict['binding'])
    assert summary['plan']['approach_s'] > 0 and np.allclose(summary['plan']['q_start'], REST,
                                                             atol=1e-3)
    assert summary['path_end_stamp_ns'] - summary['path_start_stamp_ns'] >= (
        DURATION - 0.01) * 1e9
    timing = summary['timing']
    assert timing['states'] > DURATION * RATE_HZ and timing['latency_p50_ms'] > 0.0
    if passes:  # the model is exact: link_fl tracks within micrometres (0.004 mm measured); a
        # plan time off by the reset's round trip (first law torques lost) showed as 2.3 mm
        assert verdict['max_tip_error_m'] < 5e-4, verdict
    config = load_config(PAPER_YAML, tmp_path / 'task.yaml')
    error, utilization = independent_verdict(summary, summary['recording'], config)
    assert error == pytest.approx(verdict['max_tip_error_m'], abs=1e-12)
    assert utilization == pytest.approx(verdict['max_utilization'], rel=1e-12)
    topics = recorded(summary['recording'], ['/tf', '/robot_description',
                                             '/fjr/controller/commanded'])
    assert topics['/tf'] and topics['/robot_description']
    # the capture is whole (capture_fault): every law torque the controller counted is recorded
    assert timing['final'] is True
    assert len(topics['/fjr/controller/commanded']) == timing['answered']
    pytestconfig.pluginmanager.get_plugin('terminalreporter').write_line(
        f'\nemulated arm, {payload} kg, {cpu_hogs} CPU hogs: passed {summary["passed"]}, max '
        f'utilization {verdict["max_utilization"]:.3f}, tip error '
        f'{verdict["max_tip_error_m"] * 1e3:.3f} '
        f'mm, latency p50/p99 {timing["latency_p50_ms"]:.3f}/{timing["latency_p99_ms"]:.3f} '
        f'ms, unanswered within the period {timing["unanswered_share"]:.1%}')


def test_a_driver_that_stops_mid_path_aborts_naming_joint_states(ros_workspace,
                                                                 hardware_domain, tmp_path):
    """SIGSTOP of the emulated arm on the path: exit 1 within 5 s, /joint_states named.

    The summary says why with passed false; the recording so far opens with rosbags. The run
    keeps the cores awake (--keep-cores-awake): while it lasts, the launcher has one idle
    spinner (fjr_sim.cores_awake) per core of its own.
    """
    run = Launch(ros_workspace, hardware_domain, tmp_path, '--payload', '0.5',
                 '--keep-cores-awake')
    run.wait_for('on the path')
    children = Path(f'/proc/{run.popen.pid}/task/{run.popen.pid}/children').read_text().split()
    commands = {int(p): Path(f'/proc/{p}/cmdline').read_bytes().split(b'\0') for p in children}
    arm = next(p for p, command in commands.items()
               if any(a.endswith(b'/lib/fjr/plant') for a in command))
    spinners = [p for p, command in commands.items() if any(b'SCHED_IDLE' in a for a in command)]
    assert len(spinners) == len(os.sched_getaffinity(run.popen.pid)), commands
    assert 'keeping the cores awake' in run.output()
    os.kill(arm, signal.SIGSTOP)
    start = time.monotonic()
    try:
        code = run.finish()
    finally:
        try:
            os.kill(arm, signal.SIGCONT)
        except ProcessLookupError:
            pass
    seconds = time.monotonic() - start
    assert code == 1, run.output()[-3000:]
    assert seconds < EXIT_S
    summary = run.summary()
    assert summary['passed'] is False and 'no state on /joint_states' in summary['aborted']
    assert recorded(summary['recording'], ['/joint_states'])['/joint_states']


def test_the_guided_search_through_stdin_finds_the_simulated_dlcc(ros_workspace,
                                                                  hardware_domain, tmp_path):
    """--search, every proposed mass mounted (Enter): the DLCC of the in-process study ±0.25 kg.

    The emulated arm has no sensing delay; its one period of actuation delay (the controller
    answers each state within the period, the arm applies it from the next) is what differs.
    """
    run = Launch(ros_workspace, hardware_domain, tmp_path, '--search', stdin='\n' * 20)
    code = run.finish(timeout=6 * RUN_S)
    assert code == 0, run.output()[-3000:]
    summary = run.summary()
    simulated = study_method(load_config(PAPER_YAML, tmp_path / 'task.yaml'), 'link_fl')
    assert abs(summary['dlcc_kg'] - simulated.search.dlcc) <= 0.25, summary
    assert summary['simulated_dlcc_kg'] == simulated.search.dlcc
    assert [r['payload_kg'] for r in summary['runs']][:2] == [0.0, 0.5]
    assert 'mount 0.5 kg, then press Enter (or type the mass you mounted)' in run.output()
