"""One trial's recording over ROS: a rosbag2 folder of what the supervisor captured (pure).

The bag holds the messages as they flowed (serialized), what the supervisor derived from the
evaluated trial (the tip, the desired tip, /tf of every true state, the markers of the path,
the tip and the payload body), the URDF, the plant's end-of-trial status and the supervisor's
verdict status, and in custom_data what reproduces the trial (fjr_dlcc.recorder writes it
crash-safely).
"""

import json
from typing import NamedTuple

from fjr_controller.verdict import VERDICT_FIELDS, summary
from fjr_dlcc.recorder import BagWriter, QosProfile
from fjr_dlcc.tf import encode_tf, frames, link_poses
from fjr_ros.cdr import (
    CLOCK,
    DIAGNOSTIC_ARRAY,
    ERROR,
    FLOAT64_MULTI_ARRAY,
    JOINT_STATE,
    MARKER_ARRAY,
    OK,
    POINT_STAMPED,
    STRING,
    TF_MESSAGE,
    DiagnosticStatus,
    decode_clock,
    encode_diagnostic_array,
    encode_marker_array,
    encode_point_stamped,
    encode_string,
)
from fjr_sim import __version__, protocol
from fjr_sim.markers import DESIRED_PATH, TIP, payload_markers
from fjr_sim.params import UNCERTAIN
from fjr_sim.params_yaml import dump_yaml
from fjr_sim.state import link_angles
from fjr_sim.topics import (
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    PATH_MARKERS_TOPIC,
    PAYLOAD_MARKERS_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    STATE_TOPIC,
    TF_TOPIC,
    TIP_MARKERS_TOPIC,
    TRUE_STATE_TOPIC,
)

QOS = QosProfile(depth=10000)  # as the nodes offer them: reliable, volatile
TOPICS = {
    STATE_TOPIC: JOINT_STATE,
    TRUE_STATE_TOPIC: JOINT_STATE,
    COMMAND_TOPIC: FLOAT64_MULTI_ARRAY,
    CLOCK_TOPIC: CLOCK,
    DIAGNOSTICS_TOPIC: DIAGNOSTIC_ARRAY,
    '/fjr/tip': POINT_STAMPED,
    '/fjr/tip_desired': POINT_STAMPED,
    TF_TOPIC: TF_MESSAGE,  # the link poses of each recorded (true) state, fjr_dlcc.tf
    ROBOT_DESCRIPTION_TOPIC: STRING,  # the URDF, once, at t = 0
    PATH_MARKERS_TOPIC: MARKER_ARRAY,  # the desired tip path, once, at t = 0
    TIP_MARKERS_TOPIC: MARKER_ARRAY,  # the true tip at each recorded /clock, as the plant's
    PAYLOAD_MARKERS_TOPIC: MARKER_ARRAY,  # the payload body in the tip frame, once, at t = 0
}
# As the plant offers /robot_description (robot_state_publisher's QoS): the last one kept.
LATCHED_QOS = QosProfile(depth=1, durability='transient_local')
LATCHED_TOPICS = (ROBOT_DESCRIPTION_TOPIC, PATH_MARKERS_TOPIC, PAYLOAD_MARKERS_TOPIC)


class Recorded(NamedTuple):
    """What a trial's recording holds: serialized messages and the evaluated Trial."""

    setup: object  # fjr_controller.trial.TrialSetup
    states: list  # serialized JointStates the controller saw, k = 0 … n − 1
    true_states: list  # serialized true JointStates, k = 0 … n − 1
    commands: list  # the controller's serialized commands the plant applied
    clock: list
    diagnostics: list  # the plant's end-of-trial DiagnosticArray
    trial: object  # fjr_controller.trial.Trial


def config_yaml(config):
    """The Config as a ROS 2 parameters file (floats exact), for a recording's metadata."""
    return dump_yaml({'/**': {'ros__parameters': config.to_dict()}}, sort_keys=False)


def verdict_data(record):
    """(custom_data outcome and verdict, the supervisor's verdict status) of a study record."""
    v = record.verdict
    described = summary(record.trial, v)
    verdict = {'outcome': 'pass' if v.passed else 'fail',
               **{key: protocol.text(described[key]) for key in VERDICT_FIELDS}}
    status = DiagnosticStatus(
        OK if v.passed else ERROR, 'fjr/dlcc: trial verdict',
        'pass' if v.passed else f'fail: {v.binding.name}', 'fjr_dlcc',
        tuple((k, value) for k, value in verdict.items() if k != 'outcome'))
    return verdict, status


def interference_data(why, count, shown):
    """(custom_data, status) of a trial another node interfered with: no verdict."""
    status = DiagnosticStatus(ERROR, 'fjr/dlcc: trial interfered', f'interfered: {shown}',
                              'fjr_dlcc', (('interference', why),
                                           ('foreign_commands', str(count)),
                                           ('foreign_publishers', shown)))
    return {'outcome': 'interfered', 'interference': why, 'foreign_commands': str(count),
            'foreign_publishers': shown}, status


def reproduction_data(setup, trial, key, purpose):
    """custom_data that reproduces trial `key` (fjr_dlcc.resume.TrialKey) of a study."""
    config = setup.config
    return {
        'fjr_version': __version__, 'study': config.study.name, 'method': trial.method,
        'trial_index': str(key.index), 'purpose': purpose,
        'draw': '' if key.draw is None else str(key.draw),
        'robust_seed': str(config.robust.seed), 'sensing_seed': str(config.sensing.seed),
        'plant_error': json.dumps({n: getattr(config.plant_error, n) for n in UNCERTAIN}),
        'payload_kg': repr(setup.payload), 'model_payload_kg': repr(setup.model_payload),
        'gains': json.dumps(list(setup.gains)),
        'initial_state': json.dumps([float(x) for x in setup.x0]),
        'period_ns': str(setup.period_ns), 'steps': str(setup.steps),
        'config': config_yaml(config),
        'rerun': (f'python -m fjr_controller.trial --config <config as a file> --method '
                  f'{trial.method} --payload {setup.payload!r}'),
    }


def write_trial(path, recorded, custom, outcome, status, deferred):
    """The rosbag2 folder `path` of a trial; `outcome` and `status` say what it was.

    `custom` is its reproduction data; the write runs inside `deferred()` (signals wait).
    """
    setup, trial = recorded.setup, recorded.trial
    config = setup.config
    period = setup.period_ns
    end_ns = (len(trial.t) - 1) * period
    # The true state is recorded as it was published: only when the sensing is not exact.
    truth = not config.sensing.exact
    with deferred(), BagWriter(path, custom) as bag:
        for topic, kind in TOPICS.items():
            if truth or topic != TRUE_STATE_TOPIC:
                bag.add_topic(topic, kind, LATCHED_QOS if topic in LATCHED_TOPICS else QOS)
        base = setup.chain.base_link
        bag.write(ROBOT_DESCRIPTION_TOPIC, encode_string(setup.chain.text), 0)
        bag.write(PATH_MARKERS_TOPIC, encode_marker_array(
            0, base, [(DESIRED_PATH, (0.0, 0.0, 0.0), setup.reference.tips.tolist())]), 0)
        bag.write(PAYLOAD_MARKERS_TOPIC, encode_marker_array(
            0, setup.chain.tip_frame, [(style, com, ()) for style, com in
                                       payload_markers(config.robot)]), 0)
        for k, raw in enumerate(recorded.states):
            bag.write(STATE_TOPIC, raw, k * period)
        for k, raw in enumerate(recorded.true_states if truth else ()):
            bag.write(TRUE_STATE_TOPIC, raw, k * period)
        for raw in recorded.clock:
            ns = decode_clock(raw)
            bag.write(CLOCK_TOPIC, raw, ns)
            tip = tuple(trial.tip[min(ns // period, len(trial.t) - 1)].tolist())
            bag.write(TIP_MARKERS_TOPIC, encode_marker_array(ns, base, [(TIP, tip, ())]), ns)
        for k, raw in enumerate(recorded.commands):  # those the plant applied
            bag.write(COMMAND_TOPIC, raw, k * period)
        for k in range(len(trial.t)):
            ns = k * period
            bag.write('/fjr/tip', encode_point_stamped(ns, *trial.tip[k], base), ns)
            bag.write('/fjr/tip_desired', encode_point_stamped(ns, *trial.tip_d[k], base), ns)
        base, names = frames(config.robot)  # base: the chain's root link, as above
        poses = link_poses(config.robot, link_angles(trial.state))
        for k, frame_poses in enumerate(poses):
            ns = k * period
            bag.write(TF_TOPIC, encode_tf(ns, base, names, frame_poses), ns)
        for raw in recorded.diagnostics:
            bag.write(DIAGNOSTICS_TOPIC, raw, end_ns)
        bag.write(DIAGNOSTICS_TOPIC, encode_diagnostic_array(end_ns, [status]), end_ns)
        bag.update_custom_data(outcome)
