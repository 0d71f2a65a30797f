"""Fault injection into the real three-process study: what fjr does and what it keeps.

Each test runs `python -m fjr_dlcc.launch_study` (or the three executables without it) from the
colcon-built workspace on a short study (link_fl only, a 1 s path, 2 kg steps, 1 kg tolerance:
six trials of about 0.5 s), in a ROS domain of its own (claimed as the `ros_domain_id` fixture
claims one), and injects one fault into a process it started. Each asserts the exit code, the
wall time from the fault to the exit, that no process of the study is left, that every kept
recording opens with `rosbags`, and that no interrupted or interfered trial is counted: the study
writes no summary.json, or, rerun to completion, the summary of the uninterrupted in-process
study (fjr_dlcc.study.run_and_report, the reference test_ros_study checks the ROS study
against). Fault times are measured and printed; README "Faults and guarantees" quotes them.
"""

from contextlib import contextmanager
from dataclasses import dataclass, field
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import pytest
from ros_fixtures import (
    PAPER_YAML,
    Probe,
    claim_domain,
    group_exists,
    node_env,
    nodes_in_domain,
    report,
    start_in_own_group,
    stop_group,
)
from rosbags.rosbag2 import Reader
from test_fingerprint import heavier_link2
from test_folder_lock import holding
from test_ros_study import processes_running, same, without_recordings
import yaml

from fjr_dlcc.recorder import PARTIAL
from fjr_dlcc.resume import TRIAL_FOLDER
from fjr_dlcc.study import run_and_report
from fjr_ros.cdr import decode_command
from fjr_sim.params import load_config

COMMANDS = '/effort_controller/commands'
EXIT_S = 5.0  # the bound from a fault to the end of every process [s]
STUDY_S = 60.0  # bound of a whole short study over ROS [s]
SHORT = {'path': {'duration': 1.0},
         'study': {'name': 'fault', 'methods': ['link_fl'], 'payload_step': 2.0,
                   'tolerance': 1.0, 'probe_steps': 0, 'max_payload': 8.0}}
TRIALS = 6  # of the short study: 0, 2, 4, 6 (fails), 5, 1 kg
REPO = Path(__file__).resolve().parent.parent
DOMAIN_CHECK_S = 0.5


@pytest.fixture
def fault_domain():
    """A ROS_DOMAIN_ID for this test alone (an flock, as ros_domain_id, released after).

    Its graph is watched for other nodes for DOMAIN_CHECK_S, not the fixture's 1.5 s: the flock
    is what keeps other test runs out, and fifteen tests would pay a second each.
    """
    domain, lock = claim_domain(in_use=lambda d: nodes_in_domain(d, DOMAIN_CHECK_S))
    try:
        yield domain
    finally:
        lock.close()


def write_short_config(path, changes=None):
    """config/paper.yaml with SHORT (and `changes`, section -> fields) applied."""
    document = yaml.safe_load(PAPER_YAML.read_text())
    for section, values in (*SHORT.items(), *(changes or {}).items()):
        document['/**']['ros__parameters'][section].update(values)
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


@dataclass
class Study:
    """One launcher run of the short study in `root` (output in files), and its processes."""

    root: Path
    env: dict
    config: Path
    runs: list = field(default_factory=list)  # launcher Popens, newest last

    @property
    def bags(self):
        """The study's recordings folder."""
        return self.root / 'bags' / 'fault'

    def launch(self, *options, config=None, bags=None):
        """Start the launcher; returns its Popen (output in launch_<n>.stdout and .stderr)."""
        n = len(self.runs)
        command = [sys.executable, '-m', 'fjr_dlcc.launch_study', '--config',
                   str(config or self.config), '--out', str(self.root / 'out'), '--bags',
                   str(bags or self.root / 'bags'), '--no-progress', *options]
        log = self.root / f'launch_{n}'
        launcher = start_in_own_group(command, self.env, self.root, log.with_suffix('.stdout'),
                                      log.with_suffix('.stderr'))
        self.runs.append(launcher)
        return launcher

    def output(self):
        """Everything the last run wrote: stdout, then stderr."""
        log = self.root / f'launch_{len(self.runs) - 1}'
        return ''.join(log.with_suffix(suffix).read_text(errors='replace')
                       for suffix in ('.stdout', '.stderr'))

    def wait_for(self, text, timeout=STUDY_S):
        """Until the last run's output holds `text` (fails the test if it ends first)."""
        deadline = time.monotonic() + timeout
        while text not in self.output():
            assert self.runs[-1].poll() is None or text in self.output(), (
                f'the study ended before {text!r}:\n{self.output()[-3000:]}')
            assert time.monotonic() < deadline, f'no {text!r} within {timeout} s'
            time.sleep(0.005)

    def child(self, name):
        """Pid of the launcher's child running executable `name` (plant, controller, dlcc)."""
        pid = self.runs[-1].pid
        children = Path(f'/proc/{pid}/task/{pid}/children').read_text().split()
        for child in children:
            args = Path(f'/proc/{child}/cmdline').read_bytes().split(b'\0')
            if any(a.endswith(f'/lib/fjr/{name}'.encode()) for a in args):
                return int(child)
        raise AssertionError(f"no {name} process among the launcher's children {children}")

    def finish(self, since, timeout=STUDY_S):
        """(exit code, seconds from `since`) of the last run; its process group must be gone."""
        launcher = self.runs[-1]
        try:
            code = launcher.wait(timeout)
        except subprocess.TimeoutExpired:
            pytest.fail(f'the launcher did not exit within {timeout} s:\n{self.output()[-3000:]}')
        seconds = time.monotonic() - since
        deadline = time.monotonic() + 1.0  # the kernel reaps the group's last members
        while group_exists(launcher.pid) and time.monotonic() < deadline:
            time.sleep(0.01)
        assert not group_exists(launcher.pid), 'a process of the study remains'
        return code, seconds

    def stop(self):
        """Stop every run still going (its whole process group)."""
        for launcher in self.runs:
            stop_group(launcher)


@pytest.fixture
def study(ros_workspace, fault_domain, tmp_path):
    """A Study of the short config in tmp_path, its own domain; nothing of it remains after."""
    env = node_env(ros_workspace, fault_domain, tmp_path / 'ros_log')
    runs = Study(tmp_path, env, write_short_config(tmp_path / 'short.yaml'))
    try:
        yield runs
    finally:
        runs.stop()
    leftovers = processes_running(ros_workspace.prefix / 'lib' / 'fjr')
    assert leftovers == [], leftovers


def kept_recordings(bags):
    """{name: custom_data} of every recording folder in `bags`, each opened with rosbags."""
    kept = {}
    for folder in sorted(p for p in bags.iterdir() if p.is_dir()):
        if PARTIAL.match(folder.name):
            continue
        with Reader(folder) as reader:
            counts = {c.topic: c.msgcount for c in reader.connections}
            assert counts['/joint_states'] > 0, folder
            assert sum(1 for _ in reader.messages()) == reader.message_count, folder
        info = yaml.safe_load((folder / 'metadata.yaml').read_text())
        kept[folder.name] = info['rosbag2_bagfile_information']['custom_data']
    return kept


def partial_folders(bags):
    """Names of BagWriter's temporary folders in `bags`."""
    return sorted(p.name for p in bags.iterdir() if PARTIAL.match(p.name))


def assert_aborted_cleanly(study, interfered=0):
    """No summary (nothing counted); every kept recording a verdict, or `interfered` of them."""
    assert not (study.root / 'out' / 'summary.json').exists()
    outcomes = [c['outcome'] for c in kept_recordings(study.bags).values()]
    assert sorted(outcomes).count('interfered') == interfered, outcomes
    assert all(o in ('pass', 'fail', 'interfered') for o in outcomes), outcomes
    assert 'Traceback' not in study.output(), study.output()[-5000:]


def note(pytestconfig, case, code, seconds):
    """Print a measured fault figure (README: Faults and guarantees)."""
    report(pytestconfig, f'\nfault {case}: exit code {code}, {seconds:.2f} s from the fault to '
                         'the end of every process')


# -- a node killed mid-trial ---------------------------------------------------------------------

@pytest.mark.parametrize(('name', 'signum'), [
    ('plant', signal.SIGKILL), ('controller', signal.SIGKILL), ('dlcc', signal.SIGKILL),
    ('controller', signal.SIGSTOP)], ids=lambda v: getattr(v, 'name', v))
def test_a_node_killed_or_stopped_mid_trial_ends_the_study(study, name, signum, pytestconfig):
    """SIGKILL (or SIGSTOP) during the second trial: exit 1 within 5 s, the node named.

    The launcher names the node and how it ended; the supervisor, stopped by it, names the
    trial; the other node is never blamed. A stopped node counts after STOPPED_S (1 s).
    """
    study.launch()
    study.wait_for('run 2 started')  # trial 1: 1000 lockstep steps (about 0.5 s) follow
    pid = study.child(name)
    os.kill(pid, signum)
    code, seconds = study.finish(time.monotonic())
    note(pytestconfig, f'{signum.name} of {name} mid-trial', code, seconds)
    assert code == 1, study.output()[-3000:]
    assert seconds < EXIT_S
    output = study.output()
    ended = ('killed by SIGKILL' if signum == signal.SIGKILL
             else 'is stopped (SIGSTOP?) for 1 s')
    assert f'error: {name} {ended} (pid {pid}); the study is stopped' in output, output
    if name != 'dlcc':
        assert 'interrupted by SIGTERM during trial 1 of link_fl (2 kg)' in output, output
        other = {'plant': 'controller', 'controller': 'plant'}[name]
        assert f'error: {other}' not in output and f'the {other} (' not in output
    assert_aborted_cleanly(study)
    assert len(kept_recordings(study.bags)) == 1  # trial 0; trial 1 was interrupted


# -- signals to the launcher ---------------------------------------------------------------------

@pytest.mark.parametrize('signum', [signal.SIGINT, signal.SIGTERM, signal.SIGHUP],
                         ids=lambda s: s.name)
def test_a_signal_to_the_launcher_stops_every_process(study, signum, pytestconfig):
    """Exit 128 + signal within 5 s; the supervisor names the trial it interrupted."""
    launcher = study.launch()
    study.wait_for('run 2 started')
    launcher.send_signal(signum)
    code, seconds = study.finish(time.monotonic())
    note(pytestconfig, f'{signum.name} to the launcher', code, seconds)
    assert code == 128 + signum, study.output()[-3000:]
    assert seconds < EXIT_S
    output = study.output()
    assert f'interrupted by {signum.name}: stopping the study' in output
    assert f'interrupted by {signum.name} during trial 1 of link_fl (2 kg)' in output, output
    assert_aborted_cleanly(study)


# -- a node that stops answering, without the launcher ------------------------------------------

@pytest.mark.parametrize('name', ['plant', 'controller'])
def test_a_stopped_node_ends_the_study_run_without_the_launcher(ros_workspace, fault_domain,
                                                                tmp_path, name, pytestconfig):
    """SIGSTOP of one node (as under `ros2 launch`): the supervisor names it within 5 s, exit 1.

    No new state for stall_timeout (2 s), and no answer to the get_parameters sent 1.5 s before.
    """
    from ros_fixtures import NodeProcesses

    env = node_env(ros_workspace, fault_domain, tmp_path / 'ros_log')
    config = write_short_config(tmp_path / 'short.yaml')
    nodes = NodeProcesses(ros_workspace, env, tmp_path / 'nodes')
    started = {n: nodes.start(n, params_file=config) for n in ('plant', 'controller')}
    try:
        dlcc = nodes.start('dlcc', f'bags:={tmp_path / "bags"}', f'out:={tmp_path / "out"}',
                           'progress:=false', params_file=config)
        assert started['plant'].wait_for_output('run 2 started', STUDY_S), dlcc.output()
        os.kill(started[name].pid, signal.SIGSTOP)
        start = time.monotonic()
        code = dlcc.popen.wait(STUDY_S)
        seconds = time.monotonic() - start
    finally:
        os.kill(started[name].pid, signal.SIGCONT)
        remaining = nodes.stop_all()
    note(pytestconfig, f'SIGSTOP of {name}, no launcher', code, seconds)
    assert not remaining, remaining
    assert code == 1, dlcc.output()[-3000:]
    assert seconds < EXIT_S
    other = {'plant': 'controller', 'controller': 'plant'}[name]
    assert (f'the {name} (/{name}) stopped answering during trial 1 of link_fl (2 kg)'
            in dlcc.output()), dlcc.output()
    assert f'the {other} (' not in dlcc.output()
    assert not (tmp_path / 'out' / 'summary.json').exists()
    assert list(kept_recordings(tmp_path / 'bags' / 'fault')) == ['link_fl_000_0.000000kg']


# -- a foreign publisher -------------------------------------------------------------------------

@contextmanager
def intruder_node(domain):
    """A node named /intruder in `domain` (this process, its own context), closed after."""
    node = Probe(domain, name='intruder')
    try:
        yield node
    finally:
        node.close()


def test_a_foreign_command_publisher_mid_study_ends_it_as_interfered(study, fault_domain,
                                                                     pytestconfig, monkeypatch):
    """[0, 0] at 100 Hz from another node: never integrated, the study ends naming the node.

    Depending on when DDS matches the new publisher, its commands reach a trial, or the check
    at a trial's end sees it in the graph (that trial is recorded as interfered, without a
    verdict), or the check before the next trial does.
    """
    from std_msgs.msg import Float64MultiArray

    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    study.launch()
    study.wait_for('run 1: trial finished')
    with intruder_node(fault_domain) as intruder:
        publisher = intruder.publisher(COMMANDS, Float64MultiArray)
        start = time.monotonic()
        while study.runs[-1].poll() is None and time.monotonic() - start < 3.0:
            publisher.publish(Float64MultiArray(data=[0.0, 0.0]))
            intruder.spin_for(0.01)
        code, seconds = study.finish(start)
    note(pytestconfig, 'a foreign command publisher', code, seconds)
    assert code == 1, study.output()[-3000:]
    assert seconds < EXIT_S
    interfered = check_interference(study, COMMANDS, pytestconfig)
    if interfered:  # its commands reached the plant, or it was in the graph as the trial ended
        reached = (int(interfered['foreign_commands']) > 0
                   and 'not from the controller' in interfered['interference'])
        seen = f'{COMMANDS} is also published by /intruder' in interfered['interference']
        assert reached or seen, interfered


def check_interference(study, topic, pytestconfig):
    """The study ended naming /intruder: before a trial, or a trial recorded as interfered.

    Returns the custom_data of the interfered recording (None if none): no verdict, and none
    but the controller's commands in it.
    """
    output = study.output()
    interfered = {n: c for n, c in kept_recordings(study.bags).items()
                  if c['outcome'] == 'interfered'}
    assert_aborted_cleanly(study, interfered=len(interfered))
    if not interfered:
        assert f'{topic} is also published by /intruder' in output, output
        report(pytestconfig, '  (seen in the graph before a trial: refused)')
        return None
    ((name, custom),) = interfered.items()
    assert custom['foreign_publishers'] == '/intruder' and 'passed' not in custom
    assert 'another node (/intruder) interfered during trial' in output, output
    with Reader(study.bags / name) as reader:
        wanted = [c for c in reader.connections if c.topic == COMMANDS]
        tags = {decode_command(raw)[0] for _, _, raw in reader.messages(connections=wanted)}
    # The trial may end before the controller's first command (the intruder's came first).
    assert len(tags) <= 1 and all(t.startswith('/controller#') for t in tags), tags
    report(pytestconfig, f'  (trial {name} recorded as interfered: {custom["interference"]})')
    return custom


def prepared(intruder, kind, name):
    """The intruder's client of service `name`, matched (so that a call lands at once)."""
    client = intruder._clients[name] = intruder.node.create_client(kind, name)
    assert intruder.spin_until(client.service_is_ready, STUDY_S), f'no service {name}'


def set_parameter(node, name, value):
    """An intruder action: SetParameters `name` = `value` on `node`; its result."""
    def act(intruder):
        (result,) = intruder.set_parameters(node, {name: value})
        return result.successful, result.reason
    return act


def trigger(service):
    """An intruder action: call std_srvs/Trigger `service`; (success, message)."""
    return lambda intruder: intruder.trigger(service)


# What another node does to a running trial, and the service it does it through.
FOREIGN_ACTIONS = {
    'plant payload 0': (set_parameter('plant', 'payload', 0.0), '/plant/set_parameters'),
    'controller rotor_joints': (set_parameter('controller', 'rotor_joints', ['a', 'b']),
                                '/controller/set_parameters'),
    'plant reset': (trigger('/plant/reset'), '/plant/reset'),
    'plant start': (trigger('/plant/start'), '/plant/start'),
    'plant stop': (trigger('/plant/stop'), '/plant/stop'),
    'controller reset': (trigger('/controller/reset'), '/controller/reset'),
}


MISSED = (True, 'no trial was running')  # the plant's ~/stop between two trials: nothing to stop


def act_mid_trial(study, intruder, act):
    """Act once run 2 started; again at the next run's start while the act missed its trial.

    A ~/stop that came once the trial had ended (a trial is about 0.7 s) stopped nothing, and
    the study rightly goes on: that run's action did not land mid-trial. Returns when the
    action that counts was taken (monotonic [s]).
    """
    run = 2
    while True:
        study.wait_for(f'run {run} started')
        start = time.monotonic()
        if act(intruder) != MISSED:
            return start
        run += 1


@pytest.mark.parametrize('case', FOREIGN_ACTIONS)
def test_a_foreign_node_acting_on_a_trial_ends_it_as_interfered(study, fault_domain, case,
                                                                monkeypatch, pytestconfig):
    """A parameter change, a reset, start or stop by another node mid-trial: never a verdict.

    The trial it lands in (or, on a slow machine, the next one, which hears of it) ends as
    interfered, recorded without a verdict; the study exits 1 within 5 s, naming /intruder
    (its client of the service it called is in the graph).
    """
    from rcl_interfaces.srv import SetParameters
    from std_srvs.srv import Trigger

    act, service = FOREIGN_ACTIONS[case]
    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with intruder_node(fault_domain) as intruder:
        study.launch()
        prepared(intruder, SetParameters if service.endswith('parameters') else Trigger,
                 service)
        start = act_mid_trial(study, intruder, act)
        code, seconds = study.finish(start)
    note(pytestconfig, f'another node: {case}, mid-trial', code, seconds)
    output = study.output()
    assert code == 1, output[-3000:]
    assert seconds < EXIT_S, output[-3000:]
    assert 'another node (/intruder) interfered during trial' in output, output[-3000:]
    interfered = {n: c for n, c in kept_recordings(study.bags).items()
                  if c['outcome'] == 'interfered'}
    assert len(interfered) == 1, interfered
    assert_aborted_cleanly(study, interfered=1)
    report(pytestconfig, f'  ({next(iter(interfered.values()))["interference"]})')


def test_a_foreign_clock_ends_the_study_naming_its_publisher(study, fault_domain, monkeypatch,
                                                            pytestconfig):
    """Another node publishing /clock mid-study: the study ends, exit 1, /intruder named."""
    from rosgraph_msgs.msg import Clock

    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    study.launch()
    study.wait_for('run 2 started')
    with intruder_node(fault_domain) as intruder:
        publisher = intruder.publisher('/clock', Clock)
        start = time.monotonic()
        while study.runs[-1].poll() is None and time.monotonic() - start < EXIT_S:
            publisher.publish(Clock())
            intruder.spin_for(0.01)
        code, seconds = study.finish(start)
    note(pytestconfig, 'a foreign /clock publisher', code, seconds)
    assert code == 1, study.output()[-3000:]
    assert seconds < EXIT_S
    check_interference(study, '/clock', pytestconfig)


def test_a_controller_that_hears_no_state_ends_the_study_with_its_cause(
        ros_workspace, fault_domain, tmp_path, pytestconfig):
    """A controller whose /joint_states goes elsewhere sends nothing: exit 1, never a verdict.

    The handshake waits match_timeout (here 2 s) for its subscription to match the plant's
    publisher, then names the cause; no trial is recorded, no summary written.
    """
    from ros_fixtures import NodeProcesses

    env = node_env(ros_workspace, fault_domain, tmp_path / 'ros_log')
    config = write_short_config(tmp_path / 'short.yaml')
    nodes = NodeProcesses(ros_workspace, env, tmp_path / 'nodes')
    nodes.start('plant', params_file=config)
    nodes.start('controller', params_file=config, ros_args=('-r', '/joint_states:=/elsewhere'))
    try:
        dlcc = nodes.start('dlcc', f'bags:={tmp_path / "bags"}', f'out:={tmp_path / "out"}',
                           'progress:=false', 'match_timeout:=2.0', params_file=config)
        start = time.monotonic()
        code = dlcc.popen.wait(STUDY_S)
        seconds = time.monotonic() - start
    finally:
        remaining = nodes.stop_all()
    note(pytestconfig, 'a controller that hears no state (the whole run)', code, seconds)
    assert not remaining, remaining
    output = dlcc.output()
    assert code == 1, output[-3000:]
    assert ("the controller's endpoints were not matched within 2 s during trial 0 of link_fl "
            '(0 kg): 0 /joint_states publisher(s)') in output, output[-3000:]
    assert not (tmp_path / 'out' / 'summary.json').exists()
    assert list(kept_recordings(tmp_path / 'bags' / 'fault')) == []


def test_a_study_does_not_run_beside_a_foreign_state_publisher(study, fault_domain, monkeypatch,
                                                               pytestconfig):
    """A node publishing on /joint_states before the study starts: refused, named.

    The graph check before the first trial refuses, or, as a node that runs already can stay
    unseen by new nodes for one DDS announcement period (3 s), the check before a later trial,
    or the one as a trial ends (that trial is then recorded as interfered).
    """
    from sensor_msgs.msg import JointState

    monkeypatch.setenv('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    with intruder_node(fault_domain) as intruder:
        intruder.publisher('/joint_states', JointState)
        start = time.monotonic()
        study.launch()
        code, seconds = study.finish(start)
    note(pytestconfig, 'a foreign state publisher before the study (whole run)', code, seconds)
    assert code == 1, study.output()[-3000:]
    assert seconds < STUDY_S
    interfered = check_interference(study, '/joint_states', pytestconfig)
    if interfered:
        assert '/joint_states is also published by /intruder' in interfered['interference']


# -- recordings: a kill while one is written, then the rerun ------------------------------------

def test_a_kill_during_a_bag_write_then_a_rerun_completes_the_same_study(study, pytestconfig):
    """SIGKILL of the supervisor while it writes a bag; the rerun reuses the finished trials.

    The supervisor is stopped (SIGSTOP) as soon as a temporary recording folder appears and
    killed if the folder is still there, i.e. mid-write (else it continues; bounded attempts).
    The rerun removes the temporary folder, runs only the missing trials, and its summary is
    the uninterrupted in-process study's.
    """
    launcher = study.launch()
    study.wait_for('study fault: link_fl')
    dlcc = study.child('dlcc')
    killed = None
    deadline = time.monotonic() + STUDY_S
    while killed is None and launcher.poll() is None and time.monotonic() < deadline:
        names = [p.name for p in study.bags.iterdir()]
        partial = [n for n in names if PARTIAL.match(n)]
        if partial and any(TRIAL_FOLDER.match(n) for n in names):  # a trial is kept already
            os.kill(dlcc, signal.SIGSTOP)
            if (study.bags / partial[0]).exists():
                os.kill(dlcc, signal.SIGKILL)
                killed = time.monotonic()
            else:
                os.kill(dlcc, signal.SIGCONT)
        time.sleep(0.0002)
    assert killed is not None, 'no recording was caught while being written'
    code, seconds = study.finish(killed)
    note(pytestconfig, 'SIGKILL of dlcc during a bag write', code, seconds)
    assert code == 1 and seconds < EXIT_S
    assert f'error: dlcc killed by SIGKILL (pid {dlcc})' in study.output()
    finished = kept_recordings(study.bags)
    assert finished and all(c['outcome'] in ('pass', 'fail') for c in finished.values())
    assert not (study.root / 'out' / 'summary.json').exists()
    (partial,) = partial_folders(study.bags)

    start = time.monotonic()
    study.launch()
    code, seconds = study.finish(start)
    report(pytestconfig, f'  rerun: {TRIALS - len(finished)} trials run, {len(finished)} '
                         f'reused, {seconds:.1f} s')
    assert code == 0, study.output()[-3000:]
    output = study.output()
    assert f'removed {study.bags / partial}' in output
    assert partial_folders(study.bags) == []
    assert f'{len(finished)} trial(s) reused from {study.bags}' in output
    assert output.count('trial finished after') == TRIALS - len(finished)
    kept = kept_recordings(study.bags)
    assert len(kept) == TRIALS and all(c['outcome'] in ('pass', 'fail') for c in kept.values())
    for name, custom in finished.items():
        assert kept[name] == custom  # reused as it was
    ros = yaml.safe_load((study.root / 'out' / 'summary.json').read_text())
    pure = run_and_report(load_config(study.config), study.root / 'in_process',
                          show_progress=False)
    assert same(without_recordings(ros['controllers']), without_recordings(pure['controllers']))
    assert [t['recording'] for t in ros['controllers']['link_fl']['search']['trials']] == [
        str(study.bags / name) for name in kept]  # names sort in trial order

    changed = write_short_config(study.root / 'changed.yaml', {'study': {'max_payload': 9.0}})
    start = time.monotonic()
    study.launch(config=changed)
    code, seconds = study.finish(start)
    note(pytestconfig, 'a rerun with another configuration (the whole run)', code, seconds)
    assert code == 2 and seconds < EXIT_S
    assert (f'{study.bags} holds another study (config.study.max_payload: 8.0 → 9.0); rerun '
            'with --fresh (launcher) or fresh:=true (dlcc node)') in study.output()
    assert 'starting ' not in study.output()


# -- a study folder claimed by another study -----------------------------------------------------

def test_an_edited_urdf_is_refused_before_any_node_starts(ros_workspace, fault_domain, tmp_path,
                                                          pytestconfig):
    """Link 2's mass edited between two runs of the same command: the second exits 2 at once.

    It names the URDF's content (reference: the fingerprint of the unedited file) and starts
    no node; the old arm's recordings are kept.
    """
    env = node_env(ros_workspace, fault_domain, tmp_path / 'ros_log')
    shutil.copy(REPO / 'config' / 'paper_arm.urdf', tmp_path / 'paper_arm.urdf')
    document = yaml.safe_load((REPO / 'config' / 'paper_urdf.yaml').read_text())
    for section, values in SHORT.items():
        document['/**']['ros__parameters'][section].update(values)
    config = tmp_path / 'short_urdf.yaml'
    config.write_text(yaml.safe_dump(document, sort_keys=False))
    runs = Study(tmp_path, env, config)
    try:
        start = time.monotonic()
        runs.launch()
        code, seconds = runs.finish(start)
        assert code == 0, runs.output()[-3000:]
        report(pytestconfig, f'\nURDF study over ROS ({TRIALS} trials): {seconds:.1f} s')
        heavier_link2(tmp_path / 'paper_arm.urdf')
        start = time.monotonic()
        runs.launch()
        code, seconds = runs.finish(start)
    finally:
        runs.stop()
    note(pytestconfig, 'a rerun after the URDF was edited (the whole run)', code, seconds)
    output = runs.output()
    assert code == 2 and seconds < EXIT_S, output
    assert (f'error: {runs.bags} holds another study (robot.urdf content '
            f'({tmp_path}/paper_arm.urdf): sha256 ') in output, output
    assert 'starting ' not in output
    assert len(kept_recordings(runs.bags)) == TRIALS  # the old arm's, untouched


def test_a_folder_another_study_holds_is_refused_fresh_or_not(ros_workspace, fault_domain,
                                                              tmp_path, pytestconfig):
    """A bags folder whose lock another process holds (a child here) is refused at once.

    By the launcher, with and without --fresh, and by the supervisor alone with fresh:=true,
    each naming the holder's pid; nothing is removed.
    """
    from ros_fixtures import NodeProcesses

    env = node_env(ros_workspace, fault_domain, tmp_path / 'ros_log')
    runs = Study(tmp_path, env, write_short_config(tmp_path / 'short.yaml'))
    runs.bags.mkdir(parents=True)
    (runs.bags / 'notes.txt').write_text('kept')
    nodes = NodeProcesses(ros_workspace, env, tmp_path / 'nodes')
    with holding(runs.bags) as pid:
        refused = f'{runs.bags} is in use by another study (pid {pid}, which holds'
        try:
            for options in ([], ['--fresh']):
                start = time.monotonic()
                runs.launch(*options)
                code, seconds = runs.finish(start)
                note(pytestconfig, f'a held bags folder {" ".join(options)} (the whole run)',
                     code, seconds)
                assert code == 2 and seconds < EXIT_S, runs.output()
                assert refused in runs.output() and 'starting ' not in runs.output()
            dlcc = nodes.start('dlcc', f'bags:={runs.root / "bags"}', 'fresh:=true',
                               f'out:={tmp_path / "out"}', params_file=runs.config)
            code = dlcc.popen.wait(STUDY_S)
        finally:
            runs.stop()
            remaining = nodes.stop_all()
    assert not remaining
    assert code == 2, dlcc.output()
    assert refused in dlcc.output() and 'waiting' not in dlcc.output()
    assert sorted(p.name for p in runs.bags.iterdir()) == ['notes.txt', 'study.lock']


# -- bad input before any work -------------------------------------------------------------------

def unwritable_folder(tmp_path):
    """A folder this process cannot create files in (root: sysfs, which refuses files)."""
    if os.geteuid() == 0:
        return Path('/sys')
    folder = tmp_path / 'read_only'
    folder.mkdir()
    folder.chmod(0o555)
    return folder


@pytest.mark.parametrize('case', ['unwritable', 'missing parent'])
def test_a_bad_bags_folder_fails_before_any_process_starts(ros_env, tmp_path, case,
                                                          pytestconfig):
    """The launcher checks the bags folder first: exit 2 in well under 5 s, the path named.

    No node starts (the launcher has not loaded rclpy yet), so no domain of its own is needed.
    """
    parent = unwritable_folder(tmp_path) if case == 'unwritable' else tmp_path / 'missing'
    bags = parent / 'fjr_bags'
    study = Study(tmp_path, ros_env, write_short_config(tmp_path / 'short.yaml'))
    try:
        start = time.monotonic()
        study.launch(bags=bags)
        code, seconds = study.finish(start)
    finally:
        study.stop()
    note(pytestconfig, f'bags folder {case} (the whole run)', code, seconds)
    output = study.output()
    assert code == 2 and seconds < EXIT_S, output
    expected = (f'bags folder {parent} is not writable' if case == 'unwritable'
                else f'bags folder {bags}: its parent {parent} does not exist')
    assert expected in output, output
    assert 'starting ' not in output
    assert not bags.exists()


def test_the_supervisor_alone_refuses_a_bad_bags_folder_without_waiting_for_nodes(
        ros_workspace, fault_domain, tmp_path):
    """`ros2 run fjr dlcc` with an unwritable bags folder: exit 2 at once (no plant needed)."""
    from ros_fixtures import NodeProcesses

    env = node_env(ros_workspace, fault_domain, tmp_path / 'ros_log')
    nodes = NodeProcesses(ros_workspace, env, tmp_path / 'nodes')
    parent = unwritable_folder(tmp_path)
    try:
        dlcc = nodes.start('dlcc', f'bags:={parent / "fjr_bags"}', f'out:={tmp_path / "out"}',
                           params_file=write_short_config(tmp_path / 'short.yaml'))
        code = dlcc.popen.wait(STUDY_S)
    finally:
        remaining = nodes.stop_all()
    assert not remaining
    assert code == 2, dlcc.output()
    assert f'bags folder {parent} is not writable' in dlcc.output()
    assert 'waiting' not in dlcc.output()
