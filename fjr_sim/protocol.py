"""What the plant and the controller report on /diagnostics, as key-values (no rclpy).

A supervisor learns what a node did from these structured statuses, never from log text:

`fjr/plant` (hardware_id fjr_sim), key `event`:
  * `start`: a trial began. `run` (its id), what the plant applied: `payload_kg`,
    `initial_state` (JSON list), `mode`, `command_source`, `settings` (settings_digest of its
    configuration sections), `resets` (calls of ~/reset since the previous start) and
    `request` (its `request` parameter: the supervisor's id of the trial).
  * `end`: it ended. `run`, `end` (one of ENDS), `steps`, `sim_time_s`, `rejected_commands`,
    `foreign_commands`, `foreign_publishers`, `interference` (what another node did, or ''),
    `payload_kg`, `command_source`.
  * `timing` (mode free, the emulated arm, every second): how late its states went out since
    the current command tag's first command, fjr_sim.free_run's punctuality (`states_sent`,
    `sent_late_p50_ms`, `sent_late_p99_ms`, `sent_late_max_ms`, `sent_after_period_share`).
`fjr/controller` (hardware_id fjr_controller), key `event`:
  * `reset`: the law was (re)built. `tag` (the label its commands carry from now on),
    `generation` (resets since the node started), `request` (its `request` parameter: the
    supervisor's id of the reset), `method`, `gains` (JSON), `payload_kg`,
    `rotor_joints` (JSON), `settings`, and the endpoints matched so far: `state_publishers`
    (of its /joint_states subscription) and `command_subscribers` (of its command publisher).
  * `refused`: the law gave no command for a state: `tag`, `stamp_ns`, `reason`, `torque`
    (JSON, the non-finite torques, or null).
  * `joint_names`: a JointState it cannot read: `tag`, `reason`.
  * `timing` (on a real arm, every second and as a reset ends a run, `final` true): the run's
    figures of fjr_controller.timing (`states`, `rate_hz`, `latency_p50_ms`, `latency_p99_ms`,
    `latency_max_ms`, `unanswered_within_period`, `late_states`, …) and `clamped_commands`.

Values are text (diagnostic_msgs/KeyValue): floats by repr, lists as JSON, so that a reader
gets back exactly what was applied.
"""

from dataclasses import asdict
import hashlib
import json

PLANT_STATUS = 'fjr/plant'
CONTROLLER_STATUS = 'fjr/controller'
START, END, RESET, REFUSED, JOINT_NAMES = 'start', 'end', 'reset', 'refused', 'joint_names'
TIMING = 'timing'
# How a plant trial ended: carried out (a verdict follows) or not (a fault, never a verdict).
FINISHED, DIVERGED = 'finished', 'diverged'  # carried out
TIMEOUT, STOPPED, INTERFERED = 'timeout', 'stopped', 'interfered'  # not carried out
ENDS = (FINISHED, DIVERGED, TIMEOUT, STOPPED, INTERFERED)


def text(value):
    """A KeyValue's text: floats by repr, lists and tuples as JSON, the rest by str."""
    if isinstance(value, bool):
        return str(value).lower()
    if isinstance(value, float):
        return repr(value)
    if isinstance(value, (list, tuple)):
        return json.dumps(list(value))
    return str(value)


def settings_digest(sections):
    """sha256 (hex) of configuration sections {name: dataclass}, independent of their order.

    path.q and path.waypoints are taken as mappings (their order does not matter); floats are
    exact (JSON repr).
    The plant and the controller report it for what they applied; the supervisor computes it
    for what it asked for.
    """
    plain = {}
    for name, section in sections.items():
        values = asdict(section)
        if name == 'path':
            values['q'] = {joint: list(c) for joint, c in section.q}
            values['waypoints'] = {k: list(v) for k, v in section.waypoints}
        plain[name] = values
    return hashlib.sha256(json.dumps(plain, sort_keys=True).encode()).hexdigest()
