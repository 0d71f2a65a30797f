"""One run on a real arm: what was measured, its verdict, its summary and its recording (pure).

The supervisor (fjr_dlcc.node_hardware) captures, as they arrive, the arm's /joint_states (the
driver's stamps), the commands, the law's own torques (/fjr/controller/commanded: the stamp of
the state each answers) and the controller's timing. Only the path part of the plan is judged
(fjr_controller.plan: plan time τ = stamp − t0, t0 the stamp of the first state the controller
answered after the plan began; path time t = τ − Ta): each answered state of the path, its tip
(the forward kinematics of the measured link angles) against the desired tip at its own time,
its law torque against the band at its measured rotor speed (fjr_controller.trial
.evaluate_stamped). States the controller did not answer are counted in the timing, not judged;
a state it answered that the capture lacks makes the run a fault (capture_fault), never a
verdict of fewer samples.
"""

import json
from typing import NamedTuple

import numpy as np

from fjr_controller.trial import evaluate_stamped
from fjr_controller.verdict import VERDICT_FIELDS, evaluate, summary
from fjr_dlcc.recorder import BagWriter
from fjr_dlcc.tf import encode_tf, frames, link_poses
from fjr_dlcc.trial_bag import LATCHED_QOS, QOS, config_yaml
from fjr_ros.cdr import (
    DIAGNOSTIC_ARRAY,
    FLOAT64_MULTI_ARRAY,
    JOINT_STATE,
    POINT_STAMPED,
    STRING,
    TF_MESSAGE,
    decode_joint_state,
    encode_point_stamped,
    encode_string,
)
from fjr_sim import __version__
from fjr_sim.state import joint_indices, link_angles, state_from_joints
from fjr_sim.topics import (
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    STATE_TOPIC,
    TF_TOPIC,
)

COMMANDED_TOPIC = '/fjr/controller/commanded'  # fjr_controller.node's law torques (hardware)
RUN_TOPICS = {STATE_TOPIC: JOINT_STATE, COMMAND_TOPIC: FLOAT64_MULTI_ARRAY,
              COMMANDED_TOPIC: JOINT_STATE, DIAGNOSTICS_TOPIC: DIAGNOSTIC_ARRAY,
              '/fjr/tip': POINT_STAMPED, '/fjr/tip_desired': POINT_STAMPED,
              TF_TOPIC: TF_MESSAGE, ROBOT_DESCRIPTION_TOPIC: STRING}


class Captured(NamedTuple):
    """A run's messages as they arrived: (arrival [ns], serialized message) per topic."""

    states: list  # /joint_states
    commands: list  # the command topic
    commanded: list  # the law's torques of the plan's generation
    diagnostics: list  # the controller's statuses


def measured_states(raw_states, joints, rotors):
    """(stamps [ns] (k), states (k × 4n)) of serialized JointStates, joints looked up by name."""
    stamps, states = [], []
    for raw in raw_states:
        stamp, names, position, velocity, _ = decode_joint_state(raw)
        stamps.append(stamp)
        states.append(state_from_joints(joint_indices(names, joints, rotors), position,
                                        velocity))
    return (np.array(stamps, dtype=np.int64),
            np.array(states, dtype=float).reshape(len(stamps), 4 * len(joints)))


def path_samples(setup, plan, t0_ns, captured, joints, rotors):
    """(stamps, path times, states, law torques) of the answered states of the path part.

    A state is answered when a law torque carries its stamp; the path part is plan time in
    [Ta, Ta + T] (to within half a period).
    """
    stamps, states = measured_states([raw for _, raw in captured.states], joints, rotors)
    law = {}
    for _, raw in captured.commanded:
        stamp, _, _, _, effort = decode_joint_state(raw)
        law.setdefault(stamp, effort)
    half = setup.period_ns // 2
    start_ns = t0_ns + round(plan.Ta * 1e9)
    end_ns = start_ns + round(plan.T * 1e9)
    keep = np.array([start_ns - half <= s <= end_ns + half and s in law
                     for s in stamps.tolist()], dtype=bool)
    times = np.clip((stamps[keep] - start_ns) / 1e9, 0.0, plan.T)
    torques = np.array([law[s] for s in stamps[keep].tolist()], dtype=float)
    return stamps[keep], times, states[keep], torques.reshape(len(times), len(joints))


def stamps_of(raw_messages):
    """The header stamps [ns] of serialized JointStates (states or law torques), in order."""
    return [decode_joint_state(raw)[0] for raw in raw_messages]


def capture_fault(timing, law_stamps, state_stamps):
    """Why a run's capture is not whole, or '' (`timing`: the controller's figures of the run).

    The controller counts the law torques it published for the plan (`answered`, in the
    `final` timing its next reset sends). Each must be in the capture, and so must the state
    each answers: a missing one would leave a sample of the path unjudged, and the verdict
    could pass a payload that failed there.
    """
    if not timing.get('final'):
        return ("the controller's final timing of the run did not come: nothing shows that "
                'the capture holds every state it answered')
    answered = timing['answered']
    unmatched = len(set(law_stamps) - set(state_stamps))
    if len(law_stamps) != answered or unmatched:
        return (f'the capture is not whole: {len(law_stamps)} law torques of the '
                f'{answered} the controller published, {unmatched} of them without their '
                'state; a verdict would judge part of the run (a supervisor too loaded to '
                'take every message: free the machine)')
    return ''


def run_verdict(setup, plan, t0_ns, captured, joints, rotors, r_p):
    """(Trial, Verdict, path start stamp, path end stamp) of a run's path part.

    All None if no state of the path was answered.
    """
    stamps, times, states, torques = path_samples(setup, plan, t0_ns, captured, joints, rotors)
    if not len(stamps):
        return None, None, None, None
    trial = evaluate_stamped(setup, times, states, torques)
    return trial, evaluate(trial, r_p), int(stamps[0]), int(stamps[-1])


def timing_fault(timing, period_ns, unanswered_max, p99_max_periods):
    """Why the run's loop timing makes it no verdict, or '' (`timing`: the controller's figures).

    A state answered later than its period gets its command a period late or more: beyond
    `unanswered_max` of the states, or a latency p99 beyond `p99_max_periods` periods, the run
    measured the computer the loop ran on more than the arm (a machine too loaded or too slow
    for the rate). So is a state rate off controller.rate_hz by more than that share: a driver
    that skips states (joint_state_broadcaster's real-time publisher drops one while the last
    is still going out) or runs at another update_rate. No timing status at all is a fault
    too: nothing shows the loop kept up.
    """
    if not timing.get('states'):
        return 'the controller reported no timing for the run: nothing shows it kept up'
    rate, nominal = timing['rate_hz'], 1e9 / period_ns
    if abs(rate - nominal) > unanswered_max * nominal:
        return (f'{STATE_TOPIC} came at {rate:.4g} Hz, not at controller.rate_hz '
                f'{nominal:.4g} Hz (at most {unanswered_max:.1%} off): the driver skipped '
                'states, or it runs at another rate (its update_rate); a verdict would judge '
                'another loop than the one configured')
    share, p99_ms = timing['unanswered_share'], timing['latency_p99_ms']
    period_ms = period_ns / 1e6
    if share > unanswered_max or p99_ms > p99_max_periods * period_ms:
        return (f'the control loop did not keep up: {share:.1%} of the states were not answered '
                f'within their period (at most {unanswered_max:.1%}), latency p99 '
                f'{p99_ms:.3g} ms (at most {p99_max_periods:g} periods, '
                f'{p99_max_periods * period_ms:.3g} ms); a verdict would judge this computer, '
                'not the arm: free the machine or lower controller.rate_hz')
    return ''


def verdict_fields(trial, verdict):
    """The verdict's fields as the study's trials have them (fjr_controller.verdict.summary)."""
    described = summary(trial, verdict)
    return {key: described[key] for key in ('method', 'payload_kg', 'samples', *VERDICT_FIELDS)}


def write_run(path, setup, captured, trial, joints, rotors, custom):
    """The rosbag2 folder of a run: its messages, the URDF, /tf of every state, the tip.

    `trial` (the path part's, or None if the run ended before it) gives /fjr/tip and
    /fjr/tip_desired at the stamps of its samples (`custom['path_start_stamp_ns']` + t).
    """
    with BagWriter(path, custom) as bag:
        for topic, kind in RUN_TOPICS.items():
            bag.add_topic(topic, kind,
                          LATCHED_QOS if topic == ROBOT_DESCRIPTION_TOPIC else QOS)
        first = min((t for t, _ in captured.states), default=0)
        bag.write(ROBOT_DESCRIPTION_TOPIC, encode_string(setup.chain.text), first)
        for topic, messages in ((STATE_TOPIC, captured.states),
                                (COMMAND_TOPIC, captured.commands),
                                (COMMANDED_TOPIC, captured.commanded),
                                (DIAGNOSTICS_TOPIC, captured.diagnostics)):
            for arrival, raw in messages:
                bag.write(topic, raw, arrival)
        stamps, states = measured_states([raw for _, raw in captured.states], joints, rotors)
        base, names = frames(setup.config.robot)
        for stamp, frame_poses in zip(stamps.tolist(), link_poses(
                setup.config.robot, link_angles(states))):
            bag.write(TF_TOPIC, encode_tf(stamp, base, names, frame_poses), stamp)
        if trial is None or not len(trial.t):
            return
        start = int(custom['path_start_stamp_ns'])
        for k, t in enumerate(trial.t.tolist()):
            stamp = start + round(t * 1e9)
            bag.write('/fjr/tip', encode_point_stamped(stamp, *trial.tip[k], base), stamp)
            bag.write('/fjr/tip_desired', encode_point_stamped(stamp, *trial.tip_d[k], base),
                      stamp)


def run_custom(setup, plan, outcome):
    """custom_data of a run's recording: what reproduces it and how it ended (texts)."""
    return {'fjr_version': __version__, 'method': setup.config.controller.method,
            'payload_kg': repr(setup.payload), 'config': config_yaml(setup.config),
            'plan': json.dumps({'approach_s': plan.Ta, 'stop_s': plan.Ts,
                                'q_start': plan.approach.start[0].tolist()}) if plan else '',
            **{k: v if isinstance(v, str) else json.dumps(v) for k, v in outcome.items()}}
