"""The DLCC study over ROS 2 (plant, controller, supervisor as processes) equals the pure study.

`python -m fjr_dlcc.launch_study` runs once per configuration (module fixture `study_runs`) with
the colcon-built workspace: the paper's study (its four laws, on a coarse search), a study
whose every trial diverges (the early-end path of the lockstep), one whose law refuses (its
non-finite torque reported by the controller, the trial stopped by the supervisor), a short
robust study (the model without the payload, plant error, noise, quantization and delay, two
drawn plants). The same study runs in this process (fjr_dlcc.study.run_and_report) as the
reference. Exact equality is expected throughout: both
sides call the same functions at the same integer-nanosecond sample times.

Each recording is then checked on its own: it opens with the independent `rosbags` reader and
with `mcap` + mcap-ros2-support; replaying its commands through fjr_sim.plant.Plant reproduces
its states; and its metadata alone (custom_data) reruns the trial to the same states.
"""

from dataclasses import dataclass, field
import json
import math
from pathlib import Path
import subprocess
import sys
import time

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
import numpy as np
import pytest
from ros_fixtures import (
    PAPER_YAML,
    group_exists,
    node_env,
    report,
    start_in_own_group,
    stop_group,
)
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
import yaml

from fjr_controller.trial import run_trial
from fjr_dlcc.study import method_config, run_and_report, trial_entry
from fjr_sim.params import load_config
from fjr_sim.plant import Plant
from fjr_sim.reference import path_reference
from fjr_sim.state import joint_indices, state_names
from fjr_sim.topics import TRUE_STATE_TOPIC
from fjr_sim.truth import draw_config

LAUNCH_TIMEOUT_S = 900
COMMANDS = '/effort_controller/commands'
TOPIC_TYPES = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    '/tf': 'tf2_msgs/msg/TFMessage',
    '/fjr/markers/desired_path': 'visualization_msgs/msg/MarkerArray',
    '/fjr/markers/tip': 'visualization_msgs/msg/MarkerArray',
    '/robot_description': 'std_msgs/msg/String',
    COMMANDS: 'std_msgs/msg/Float64MultiArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
}
# Changes to config/paper.yaml per study (section -> fields).
STUDY_CHANGES = {
    # The paper's four laws on its arm and path, on a coarse search (1 kg steps, 0.5 kg):
    # every trial over ROS equals the in-process one; the full search of `bash run.sh study`
    # runs the same trials at more payloads (its search is checked in process, test_search).
    'paper': {'study': {'payload_step': 1.0, 'tolerance': 0.5, 'probe_steps': 0}},
    # Every trial ends as diverged (rotor speed over 0.05 rad/s near t = 2.26 s): 8 trials.
    'diverging': {'plant': {'runaway_speed': 0.05},
                  'study': {'payload_step': 0.5, 'tolerance': 0.25, 'probe_steps': 1,
                            'max_payload': 1.0}},
    # The law itself refuses (tau overflows: K = 1e-6 N·m/rad, gains of (s + 1e76)^4, an
    # unloaded start): the controller reports it, the supervisor stops the plant; 2 trials.
    'refusing': {'robot': {'K': 1e-6},
                 'controller': {'initial_state': 'rest', 'gains': [1e304, 4e228, 6e152, 4e76]},
                 'study': {'methods': ['link_fl'], 'payload_step': 0.5, 'tolerance': 0.25,
                           'probe_steps': 0, 'max_payload': 1.0}},
    # Truth against model over ROS: noise, quantization and delay applied by the plant node,
    # K and Jr drawn per draw (2 draws), the model without the payload; a 2 s path, one method.
    'robust': {'path': {'duration': 2.0},
               'controller': {'model_knows_payload': False, 'model_payload': 0.0},
               'plant_error': {'mass': [0.0, 0.05]},  # link 2's mass 5 % over the model's
               'sensing': {'delay_steps': 1, 'position_noise': 2e-6, 'velocity_noise': 2e-5,
                           'encoder_resolution': 5.99e-6, 'seed': 3},
               'robust': {'draws': 2, 'seed': 4, 'K': 0.1, 'Jr': 0.1},
               'study': {'name': 'robust', 'methods': ['link_fl'], 'payload_step': 0.5,
                         'tolerance': 0.1, 'probe_steps': 0}},
}
STUDIES = tuple(STUDY_CHANGES)


@dataclass
class StudyRuns:
    """One study over ROS (the launcher) and in this process, and what each left behind."""

    name: str
    config_path: Path
    config: object  # fjr_sim.params.Config
    root: Path
    ros_out: Path
    bags: Path
    wall_s: float  # the launcher's wall time
    returncode: int
    stdout: str
    stderr: str
    leftovers: list  # `ps` lines of processes running the workspace's executables afterwards
    group_left: bool  # whether any process of the launcher's process group remained
    ros_summary: dict
    summary: dict  # the in-process study's summary
    records: dict = field(default_factory=dict)  # (method, draw, index) -> in-process record

    @property
    def trials(self):
        """(method, summary.json trial entry) of every trial of the ROS study."""
        return [(method, entry) for method, c in self.ros_summary['controllers'].items()
                for entry in c['search']['trials']]


def write_config(path, changes):
    """config/paper.yaml with `changes` (section -> fields) applied, written to `path`."""
    document = yaml.safe_load(PAPER_YAML.read_text())
    for section, values in changes.items():
        document['/**']['ros__parameters'].setdefault(section, {}).update(values)
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


def processes_running(directory):
    """`ps` lines of processes whose command line names a file in `directory`."""
    listing = subprocess.run(['ps', '-eo', 'pid=,args='], capture_output=True, text=True,
                             check=True).stdout
    return [line.strip() for line in listing.splitlines() if f'{directory}/' in line]


@pytest.fixture(scope='module', params=STUDIES)
def study_runs(request, ros_workspace, ros_domain_id, tmp_path_factory, pytestconfig):
    """The launcher's study over ROS and, meanwhile, the same study in this process."""
    name = request.param
    root = tmp_path_factory.mktemp(f'study_{name}')
    changes = STUDY_CHANGES[name]
    config_path = write_config(root / f'{name}.yaml', changes) if changes else PAPER_YAML
    config = load_config(config_path)
    ros_out, bags = root / 'ros_out', root / 'bags'
    env = node_env(ros_workspace, ros_domain_id, root / 'ros_log')
    command = [sys.executable, '-m', 'fjr_dlcc.launch_study', '--config', str(config_path),
               '--out', str(ros_out), '--bags', str(bags), '--no-progress']
    stdout_path, stderr_path = root / 'launch.stdout', root / 'launch.stderr'
    start = time.monotonic()
    launcher = start_in_own_group(command, env, root, stdout_path, stderr_path)
    try:
        records = {}

        def keep(record):
            records[(record.trial.method, record.draw, record.index)] = record

        summary = run_and_report(config, root / 'in_process', on_trial=keep,
                                 show_progress=False)
        try:
            returncode = launcher.wait(LAUNCH_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            pytest.fail(f'the {name} study over ROS took longer than {LAUNCH_TIMEOUT_S} s:\n'
                        + stderr_path.read_text(errors='replace')[-5000:])
        wall = time.monotonic() - start
        group_left = group_exists(launcher.pid)
        leftovers = processes_running(ros_workspace.prefix / 'lib' / 'fjr')
    finally:
        stop_group(launcher)
    stdout, stderr = stdout_path.read_text(), stderr_path.read_text()
    summary_path = ros_out / 'summary.json'
    ros_summary = json.loads(summary_path.read_text()) if summary_path.exists() else {}
    runs = StudyRuns(name, config_path, config, root, ros_out, bags, wall, returncode, stdout,
                     stderr, leftovers, group_left, ros_summary, summary, records)
    n = len(runs.trials)
    report(pytestconfig, f'\n{name} study over ROS ({", ".join(config.study.methods)}): {n} '
                         f'trials in {wall:.0f} s ({wall / max(n, 1):.1f} s per trial), '
                         f'exit code {returncode}')
    return runs


# -- reading a recording -------------------------------------------------------------------------

@dataclass
class Recorded:
    """What one recording holds, read with rosbags (the states and commands as arrays)."""

    path: Path
    info: dict  # rosbag2_bagfile_information
    custom: dict  # custom_data
    topics: dict  # topic -> message type
    counts: dict  # topic -> message count (the reader's connections)
    state_times: list  # log times of /joint_states [ns]
    state_stamps: list  # header stamps of /joint_states [ns]
    states: np.ndarray  # (n, 8) true states (/fjr/true_joint_states), fjr_sim.state layout
    measured: np.ndarray  # (n, 8) what the controller saw (/joint_states)
    commands: np.ndarray  # (m, 2)


_STORE = get_typestore(Stores.ROS2_JAZZY)


def state_of(msg):
    """[q1, q2, th1, th2, dq1, dq2, dth1, dth2] of a decoded JointState (joints by name)."""
    indices = joint_indices(list(msg.name), ('joint1', 'joint2'))  # config/paper.yaml's arm
    return [float(msg.position[i]) for i in indices] + [float(msg.velocity[i]) for i in indices]


def read_with_rosbags(path):
    """The Recorded of rosbag2 folder `path`, via rosbags.rosbag2.Reader."""
    info = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    states, measured, times, stamps, commands = [], [], [], [], []
    with Reader(path) as reader:
        connections = {c.topic: c for c in reader.connections}
        topics = {t: c.msgtype for t, c in connections.items()}
        counts = {t: c.msgcount for t, c in connections.items()}
        wanted = [connections[t] for t in ('/joint_states', TRUE_STATE_TOPIC, COMMANDS)
                  if t in connections]  # the true state only when the sensing is not exact
        for connection, log_ns, raw in reader.messages(connections=wanted):
            msg = _STORE.deserialize_cdr(raw, connection.msgtype)
            if connection.topic == COMMANDS:
                commands.append(msg.data.tolist())
            elif connection.topic == TRUE_STATE_TOPIC:
                states.append(state_of(msg))
            else:
                measured.append(state_of(msg))
                times.append(log_ns)
                stamps.append(msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec)
    shape = (-1, len(state_names(2)))
    measured = np.array(measured, dtype=float).reshape(shape)
    return Recorded(path, info, dict(info.get('custom_data') or {}), topics, counts, times,
                    stamps, np.array(states, dtype=float).reshape(shape) if states else measured,
                    measured,
                    np.array(commands, dtype=float).reshape(-1, 2))


def key_of(custom):
    """(method, draw, index) of a recording's custom_data (draw None outside robust draws)."""
    return (custom['method'], int(custom['draw']) if custom['draw'] else None,
            int(custom['trial_index']))


@pytest.fixture(scope='module')
def recordings(study_runs):
    """(method, draw, index) -> Recorded, for every trial recorded in the study's bags folder.

    The nominal ones are also those summary.json names.
    """
    folder = study_runs.bags / study_runs.config.study.name
    found = {}
    for path in sorted(p for p in folder.iterdir() if p.is_dir()):
        recorded = read_with_rosbags(path)
        found[key_of(recorded.custom)] = recorded
    named = {(method, None, e['index']): Path(e['recording']) for method, e in study_runs.trials}
    assert {k: r.path for k, r in found.items() if k[1] is None} == named
    return found


def summary_entry(runs, key):
    """The summary.json entry of a nominal trial, None for a robust draw's."""
    method, draw, index = key
    return None if draw is not None else runs.ros_summary['controllers'][method]['search'][
        'trials'][index]


def without_recordings(controllers):
    """The summary's controllers with the (different) recording paths left out."""
    out = json.loads(json.dumps(controllers))
    for c in out.values():
        for entry in c['search']['trials']:
            entry.pop('recording')
    return out


def same(a, b):
    """Deep equality in which NaN equals NaN (floats otherwise exactly)."""
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(same(a[k], b[k]) for k in a)
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(same(x, y) for x, y in zip(a, b))
    return type(a) is type(b) and a == b


def config_of(recorded, directory):
    """The Config in a recording's custom_data['config'], through a file as a user would."""
    path = directory / f'{recorded.path.name}.yaml'
    path.write_text(recorded.custom['config'])
    return load_config(path)


# -- the launcher --------------------------------------------------------------------------------

def test_launcher_runs_the_study_and_leaves_nothing_behind(study_runs, ros_workspace,
                                                           ros_domain_id):
    """Exit code 0, the executables it started (from the ament index) all gone, paths printed."""
    runs = study_runs
    assert runs.returncode == 0, f'{runs.stdout[-3000:]}\n{runs.stderr[-5000:]}'
    assert not runs.group_left, 'a process of the launcher remained after it exited'
    assert runs.leftovers == [], runs.leftovers
    executables = ', '.join(str(ros_workspace.executable(n)) for n in ('plant', 'controller',
                                                                        'dlcc'))
    assert (f'starting {executables} (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, '
            f'ROS_DOMAIN_ID={ros_domain_id})') in runs.stdout
    study = runs.config.study.name
    assert f'recordings: {runs.bags / study}/' in runs.stdout
    assert f'report: {runs.ros_out / "report.md"}' in runs.stdout
    assert (runs.ros_out / 'report.md').is_file()
    assert 'Traceback' not in runs.stderr, runs.stderr[-5000:]


# -- parity with the in-process study ------------------------------------------------------------

def test_dlcc_and_trial_lists_equal_the_in_process_study(study_runs, request):
    """Same DLCC, binding constraint, joint and time per method, and the same trials."""
    ros, pure = study_runs.ros_summary, study_runs.summary
    assert ros['config'] == pure['config'] and ros['fjr_version'] == pure['fjr_version']
    assert list(ros['controllers']) == list(study_runs.config.study.methods)
    for method, c in ros['controllers'].items():
        p = pure['controllers'][method]
        for key in ('dlcc_kg', 'binding', 'joint', 'time_s', 'failing_payload_kg', 'margin'):
            assert same(c['search'][key], p['search'][key]), (method, key)
        assert same(c['coefficient'], p['coefficient']), method
        assert c['gains'] == p['gains'], method

        def trial_list(s):
            return [(t['payload_kg'], t['passed'], t['max_utilization'], t['max_tip_error_m'],
                     t['samples'], t['reason']) for t in s['search']['trials']]

        assert same(trial_list(c), trial_list(p)), method
    assert same(without_recordings(ros['controllers']), without_recordings(pure['controllers']))


def test_recorded_states_equal_the_in_process_trials(study_runs, recordings):
    """Each bag's true and measured states are the in-process trial's, sample for sample."""
    assert recordings.keys() == study_runs.records.keys()
    for key, recorded in recordings.items():
        trial = study_runs.records[key].trial
        assert np.array_equal(recorded.states, trial.state), key
        assert np.array_equal(recorded.measured, trial.measured), key
        if not study_runs.config.sensing.exact:
            assert not np.array_equal(recorded.measured, recorded.states), key


def test_recorded_commands_equal_the_in_process_trials(study_runs, recordings, request,
                                                       pytestconfig):
    """Each bag's /effort_controller/commands are the in-process trial's tau_cmd.

    A diverged trial has NaN at its runaway sample in the pure loop (no command asked for), so
    its recording holds one command fewer than states.
    """
    diverged = [k for k, r in study_runs.records.items() if r.trial.diverged]
    extra = [k for k in diverged if len(recordings[k].commands) == len(recordings[k].states)]
    if diverged:
        report(pytestconfig, f'\n{study_runs.name}: {len(extra)} of {len(diverged)} diverged '
                             "trials recorded (and evaluated) the controller's answer to the "
                             'runaway state')
    assert recordings.keys() == study_runs.records.keys()
    for key, recorded in recordings.items():
        trial = study_runs.records[key].trial
        n = len(trial.t) - 1 if trial.diverged else len(trial.t)
        assert len(recorded.commands) == n, key
        assert np.array_equal(recorded.commands, trial.tau_cmd[:n]), key
        assert (~np.isfinite(trial.tau_cmd[n:])).any(axis=1).all(), key


# -- each recording on its own -------------------------------------------------------------------

def test_recordings_open_with_rosbags_and_mcap(study_runs, recordings):
    """rosbag2 layout, profile ros2, ros2msg schemas, cdr; one state per control step."""
    decoder = DecoderFactory()
    complete = 0
    for key, recorded in recordings.items():
        info = recorded.info
        trial = study_runs.records[key].trial
        period, steps = int(recorded.custom['period_ns']), int(recorded.custom['steps'])
        n = len(trial.t)
        assert info['storage_identifier'] == 'mcap'
        assert recorded.topics.items() >= TOPIC_TYPES.items()
        exact = study_runs.config.sensing.exact
        assert (TRUE_STATE_TOPIC in recorded.topics) == (not exact), key
        assert recorded.counts['/joint_states'] == n == len(recorded.states)
        assert recorded.state_times == recorded.state_stamps == [k * period for k in range(n)]
        if trial.reason == '':
            assert n == steps + 1
            complete += 1
        (mcap_name,) = info['relative_file_paths']
        with open(recorded.path / mcap_name, 'rb') as stream:
            reader = make_reader(stream, decoder_factories=[decoder])
            assert reader.get_header().profile == 'ros2'
            summary = reader.get_summary()
            assert {s.encoding for s in summary.schemas.values()} == {'ros2msg'}
            assert {c.message_encoding for c in summary.channels.values()} == {'cdr'}
            channel_types = {c.topic: summary.schemas[c.schema_id].name
                             for c in summary.channels.values()}
            assert channel_types == recorded.topics
            counts = summary.statistics.channel_message_counts
            assert {c.topic: counts[i] for i, c in summary.channels.items()} == recorded.counts
            decoded = [state_of(m) for _, _, _, m in
                       reader.iter_decoded_messages(topics=['/joint_states'])]
        assert np.array_equal(np.array(decoded), recorded.measured), key
    assert complete == sum(1 for r in study_runs.records.values() if r.trial.reason == '')


def test_recordings_carry_the_urdf_and_link_poses_for_foxglove(study_runs, recordings):
    """/robot_description: the URDF text, once; /tf: a TFMessage per sample, read by rosbags.

    Each TFMessage holds link1, link2 and the tip frame in base_link (world poses: a tree of
    depth one). Reference: the tip position of the independent forward kinematics
    fjr_sim.arm.NumericArm.tip at the recorded link angles, to 1e-12 m, and the link 2 angle
    about z, q1 + q2, from its quaternion, to 1e-12 rad (the planar arm of config/paper.yaml).
    """
    from fjr_sim import robot as robots

    key, recorded = next(iter(recordings.items()))
    robot = study_runs.config.robot
    chain = robots.robot_chain(robot)
    tfs, descriptions = [], []
    with Reader(recorded.path) as reader:
        wanted = [c for c in reader.connections if c.topic in ('/tf', '/robot_description')]
        for connection, _, raw in reader.messages(connections=wanted):
            msg = _STORE.deserialize_cdr(raw, connection.msgtype)
            (tfs if connection.topic == '/tf' else descriptions).append(msg)
    assert [d.data for d in descriptions] == [chain.text]
    assert len(tfs) == len(recorded.states)
    for k in (0, len(tfs) // 2, len(tfs) - 1):
        transforms = tfs[k].transforms
        assert [t.child_frame_id for t in transforms] == ['link1', 'link2', 'tip']
        assert {t.header.frame_id for t in transforms} == {chain.base_link}
        q = recorded.states[k][:2]
        tip = transforms[-1].transform.translation
        assert np.allclose([tip.x, tip.y, tip.z], robots.numeric(robot).tip(q), atol=1e-12, rtol=0)
        r = transforms[1].transform.rotation
        angle = 2.0 * math.atan2(r.z, r.w)
        assert abs(math.remainder(angle - (q[0] + q[1]), 2 * math.pi)) < 1e-12, key


def test_recordings_carry_the_path_and_tip_markers(study_runs, recordings):
    """The desired path's LINE_STRIP once at t = 0; the true tip's SPHERE at every /clock stamp.

    References: the path's points are fjr_sim.reference.path_reference's desired tips at
    every control sample, exactly; the tip is the independent forward kinematics
    fjr_sim.arm.NumericArm.tip at the recorded true link angles of its stamp, to 1e-12 m.
    """
    from fjr_sim import robot as robots

    config = study_runs.config
    fk = robots.numeric(config.robot).tip
    base = robots.robot_chain(config.robot).base_link
    for key, recorded in recordings.items():
        period = int(recorded.custom['period_ns'])
        topics = ('/fjr/markers/desired_path', '/fjr/markers/tip', '/clock')
        got = {topic: [] for topic in topics}
        with Reader(recorded.path) as reader:
            wanted = [c for c in reader.connections if c.topic in topics]
            for connection, log_ns, raw in reader.messages(connections=wanted):
                got[connection.topic].append(
                    (log_ns, _STORE.deserialize_cdr(raw, connection.msgtype)))
        ((log_ns, path),) = got['/fjr/markers/desired_path']
        (line,) = path.markers
        tips = path_reference(config.path, config.robot, period).tips
        assert log_ns == 0 and line.type == 4 and line.header.frame_id == base  # LINE_STRIP
        assert [(p.x, p.y, p.z) for p in line.points] == [tuple(t) for t in tips.tolist()], key
        clock = [c.clock.sec * 10**9 + c.clock.nanosec for _, c in got['/clock']]
        assert [log_ns for log_ns, _ in got['/fjr/markers/tip']] == clock, key
        for log_ns, array in got['/fjr/markers/tip']:
            (sphere,) = array.markers
            assert sphere.type == 2 and sphere.header.frame_id == base  # SPHERE
            p = sphere.pose.position
            q = recorded.states[log_ns // period][:2]
            assert np.allclose([p.x, p.y, p.z], fk(q), atol=1e-12, rtol=0), key


def test_replaying_recorded_commands_reproduces_the_recorded_states(study_runs, recordings,
                                                                    tmp_path):
    """fjr_sim.plant.Plant with the recorded payload and initial state, fed the commands."""
    for key, recorded in recordings.items():
        custom = recorded.custom
        config = config_of(recorded, tmp_path)
        x0 = json.loads(custom['initial_state'])
        assert x0 == recorded.states[0].tolist(), key
        plant = Plant(config.robot, config.motor, config.plant, float(custom['payload_kg']),
                      int(custom['period_ns']), x0, plant_error=config.plant_error)
        replayed = [plant.state]
        for tau in recorded.commands[:len(recorded.states) - 1]:
            plant.step(tau.tolist())  # the plant clips to the motor band
            replayed.append(plant.state)
        assert np.array_equal(np.array(replayed), recorded.states), key


def test_recording_metadata_alone_reruns_the_trial(study_runs, recordings, tmp_path):
    """custom_data: full parameters YAML, payload, method, gains, initial state, verdict."""
    for key, recorded in recordings.items():
        method, draw, index = key
        custom = recorded.custom
        entry = summary_entry(study_runs, key) or trial_entry(study_runs.records[key])
        assert custom['method'] == method and int(custom['trial_index']) == index
        assert custom['study'] == study_runs.config.study.name
        config = method_config(config_of(recorded, tmp_path), custom['method'])
        assert config.controller.method == method
        payload = float(custom['payload_kg'])
        assert payload == entry['payload_kg']
        rerun = run_trial(config, payload)
        assert np.array_equal(rerun.state, recorded.states), key
        assert np.array_equal(rerun.measured, recorded.measured), key
        if draw is not None:  # the draw's truth: its plant errors and noise seed
            drawn = draw_config(study_runs.config, draw)
            assert (config.plant_error, config.sensing) == (drawn.plant_error, drawn.sensing)
            assert json.loads(custom['plant_error']) == json.loads(json.dumps({
                n: getattr(drawn.plant_error, n) for n in json.loads(custom['plant_error'])}))
            assert custom['sensing_seed'] == str(drawn.sensing.seed)
            assert custom['robust_seed'] == str(study_runs.config.robust.seed)
        assert json.loads(custom['gains']) == list(rerun.gains)
        assert json.loads(custom['initial_state']) == rerun.state[0].tolist()
        assert custom['passed'] == str(entry['passed']).lower()
        assert custom['binding'] == entry['binding']
        if entry['max_utilization'] is not None:
            assert float(custom['max_utilization']) == entry['max_utilization']
        if entry['max_tip_error_m'] is not None:
            assert float(custom['max_tip_error_m']) == entry['max_tip_error_m']

