"""The DLCC supervisor node (`ros2 run fjr dlcc`): the study of fjr_dlcc.study over ROS.

For each trial it sets payload, method, gains and initial state on the controller and plant
nodes (SetParametersAtomically), resets the controller (its answer names the tag of its
commands) and the plant (told to integrate that tag only: its `command_source`), starts the
plant (std_srvs/Trigger), captures `/joint_states` (what the controller saw), the plant's true
state `/fjr/true_joint_states`, `/effort_controller/commands`, `/clock` and `/diagnostics` as they
flow, waits for the plant's end-of-trial diagnostic, evaluates the trial with the same engine as
the in-process study (the verdict on the true state), and records it as a rosbag2 folder under
`bags/<study>/`. Robust draws (`robust.draws`) run one after the other, each draw's true plant
and noise seed set on the plant. When every search is done it writes summary.json and the
report, then exits.

What it does when something goes wrong (README, "Faults and guarantees"):

* the graph: before the study exactly one plant, one controller and one supervisor, and no other
  publisher on `/joint_states` or the command topic (a second node of one of these names is
  waited for up to GHOST_S: a SIGKILLed node stays in the graph until its DDS lease ends), else
  it refuses, naming them; checked again before every trial;
* interference: commands of another publisher (counted by the plant, or captured here) make the
  trial `interfered`: recorded with that outcome and no verdict, never counted; the study ends;
* liveness: while a trial runs or a node is asked, no progress for `stall_timeout` seconds makes
  it ask both nodes (get_parameters, PING_S); one that does not answer ends the study, named
  with the trial, which is not recorded;
* SIGINT, SIGTERM, SIGHUP end the study at once (a recording being written is finished first);
* a rerun with the same configuration and bags folder reuses every complete recording
  (fjr_dlcc.resume); a different configuration is refused unless `fresh`.

Exit codes: 0 done, 1 a trial could not be run (node lost, interference, refusal), 2 bad
configuration or bags folder, 128 + n interrupted by signal n.
"""

from contextlib import contextmanager, nullcontext
from dataclasses import replace
import json
from pathlib import Path
import signal
import sys
import threading
import time
from typing import NamedTuple

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rcl_interfaces.srv import GetParameters, SetParametersAtomically
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
import yaml

from fjr_controller.node import tag_of
from fjr_controller.trial import setup_trial
from fjr_controller.verdict import VERDICT_FIELDS, summary
from fjr_dlcc.cdr import (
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
    decode_command,
    decode_diagnostic_array,
    encode_diagnostic_array,
    encode_marker_array,
    encode_point_stamped,
    encode_string,
)
from fjr_dlcc.recorder import BagWriter, QosProfile
from fjr_dlcc.resume import (
    RecordedTrials,
    StudyFolderError,
    TrialKey,
    evaluate_recorded,
    prepare_study_folder,
)
from fjr_dlcc.store import OutputFolderError
from fjr_dlcc.study import print_table, run_and_report
from fjr_dlcc.tf import encode_tf, frames, link_poses
from fjr_sim import __version__
from fjr_sim.markers import DESIRED_PATH, TIP
from fjr_sim.params import SECTIONS, UNCERTAIN, ConfigError
from fjr_sim.path import PathError
from fjr_sim.ros_common import (
    LARGEST,
    RELIABLE,
    UNNAMED,
    SubscriptionLoop,
    accept_integers_for_doubles,
    config_sections_from_parameters,
    declare,
    declare_config,
    ensure_localhost_discovery,
    fully_qualified,
    log_discovery_range,
    publisher_names,
)
from fjr_sim.topics import (
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    PATH_MARKERS_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    STATE_TOPIC,
    TF_TOPIC,
    TIP_MARKERS_TOPIC,
    TRUE_STATE_TOPIC,
)

PLANT_SECTIONS = ('robot', 'motor', 'path', 'controller', 'plant', 'plant_error', 'sensing')
QOS = QosProfile(depth=RELIABLE.depth)  # as the nodes offer them: reliable, volatile
CONTROLLER_SECTIONS = ('robot', 'path', 'controller')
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
}
# As the plant offers /robot_description (robot_state_publisher's QoS): the last one kept.
LATCHED_QOS = QosProfile(depth=1, durability='transient_local')
LATCHED_TOPICS = (ROBOT_DESCRIPTION_TOPIC, PATH_MARKERS_TOPIC)
SERVICE_TIMEOUT_S = 10.0  # longest wait for a service answer from a node that answers pings
PING_S = 1.5  # wait for a node's get_parameters answer before it counts as not answering [s]
WATCH_S = 0.05  # how often a running trial's progress is looked at [s]
GHOST_S = 25.0  # wait for a second node of our names to leave the graph [s] (Fast DDS: 20 s)
UNNAMED_S = 5.0  # wait, between trials, for the graph to name a new publisher's node [s]
NODES_S = 30.0  # wait for the plant and controller to appear before the study [s]
MESSAGES_S = 5.0  # wait for a trial's last messages after the plant reported its end [s]


class TrialError(RuntimeError):
    """The nodes did not run a trial (a service refused or timed out)."""


class NodeLostError(TrialError):
    """The plant or the controller stopped answering."""


class InterferedError(TrialError):
    """Another node publishes on the study's topics, or its commands reached the plant."""


class Interrupted(BaseException):
    """SIGINT, SIGTERM or SIGHUP ends the study; raised in the main thread."""

    def __init__(self, signum):
        super().__init__(signal.Signals(signum).name)
        self.signum = signum


class Interruption:
    """Turns SIGINT, SIGTERM and SIGHUP into Interrupted (the first one's) in the main thread.

    Raised by the handler, again by `check()` (in case a __del__ swallowed it) and by each
    later signal, until `hold()` (the shutdown has begun). Inside `deferred()` (a recording
    being written) it is raised when the block ends.
    """

    SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)

    def __init__(self):
        self.signum = None
        self._depth = 0
        self._held = False

    def install(self):
        """Handle the signals from now on (call from the main thread)."""
        for signum in self.SIGNALS:
            signal.signal(signum, self._handle)

    def hold(self):
        """From now on only note signals."""
        self._held = True

    def check(self):
        """Raise Interrupted if a signal came (outside `deferred()`, before `hold()`)."""
        if not self._depth:
            self._raise()

    @contextmanager
    def deferred(self):
        """A block that a signal does not interrupt; it is raised as the block ends."""
        self._depth += 1
        try:
            yield
        finally:
            self._depth -= 1
        self._raise()

    def _handle(self, signum, frame):
        if self.signum is None:
            self.signum = signum
        if not self._depth:
            self._raise()

    def _raise(self):
        if self.signum is not None and not self._held:
            raise Interrupted(self.signum)


def section_parameters(config, sections):
    """Rclpy Parameters `section.field` of a Config's sections, typed as the nodes declare them.

    path.q goes as `path.q.<joint>` (as ROS flattens the params file's mapping); an optional
    field without a value (a URDF robot's planar keys) is not sent: the nodes, started with the
    same params file, have it unset too.
    """
    out = []
    for section in sections:
        values = getattr(config, section)
        for name in SECTIONS[section].__dataclass_fields__:
            value = getattr(values, name)
            full = f'{section}.{name}'
            if section == 'path' and name == 'q':
                out += [Parameter(f'{full}.{joint}', Parameter.Type.DOUBLE_ARRAY, list(c))
                        for joint, c in value]
            elif value is None:
                continue
            elif isinstance(value, tuple):
                kind = (Parameter.Type.STRING_ARRAY if value and isinstance(value[0], str)
                        else Parameter.Type.DOUBLE_ARRAY)
                out.append(Parameter(full, kind, list(value)))
            else:
                out.append(Parameter(full, value=value))
    return out


def _text(value):
    """A custom_data string: booleans as true/false, floats by repr, the rest by str."""
    if isinstance(value, bool):
        return str(value).lower()
    return repr(value) if isinstance(value, float) else str(value)


def config_yaml(config):
    """The Config as a ROS 2 parameters file (floats exact), for a recording's metadata."""
    return yaml.safe_dump({'/**': {'ros__parameters': config.to_dict()}}, sort_keys=False)


class Capture:
    """Serialized messages of one trial as they arrive (the node's threads append)."""

    def __init__(self):
        self.states, self.commands, self.clock, self.diagnostics = [], [], [], []
        self.true_states = []
        self.done = threading.Event()
        self.end = None  # the plant's end-of-trial DiagnosticStatus
        self.run_id = None


class Recorded(NamedTuple):
    """What a trial's recording holds: serialized messages and the evaluated Trial."""

    setup: object  # fjr_controller.trial.TrialSetup
    states: list  # serialized JointStates the controller saw, k = 0 … n − 1
    true_states: list  # serialized true JointStates, k = 0 … n − 1
    commands: list  # the controller's serialized commands the plant applied
    clock: list
    diagnostics: list  # the plant's end-of-trial DiagnosticArray
    trial: object  # fjr_controller.trial.Trial


class SupervisorNode(Node):
    """Runs the DLCC study over the plant and controller nodes."""

    def __init__(self, interruption=None):
        super().__init__('dlcc')
        log_discovery_range(self)
        self._defaults = declare_config(self, tuple(SECTIONS))
        declare(self, 'out', '', ParameterDescriptor(
            description='folder of summary.json and the report; empty: results/<study.name>'))
        declare(self, 'bags', 'bags', ParameterDescriptor(
            description='folder of the recordings: <bags>/<study.name>/<trial>/; its parent '
                        'must exist'))
        declare(self, 'fresh', False, ParameterDescriptor(
            description="start over: remove this study's recordings in <bags>/<study.name>/ "
                        'first (otherwise a rerun reuses every complete one)'))
        declare(self, 'plant', 'plant', ParameterDescriptor(
            description='name of the plant node'))
        declare(self, 'controller', 'controller', ParameterDescriptor(
            description='name of the controller node'))
        declare(self, 'trial_timeout', 120.0, ParameterDescriptor(
            description='wall time one trial may take [s]'))
        declare(self, 'stall_timeout', 2.0, ParameterDescriptor(
            description='wall time without progress (a new state or command during a trial, '
                        'an answer to a request) before the supervisor checks that the plant '
                        'and controller still answer [s], range (0, inf)',
            floating_point_range=[FloatingPointRange(from_value=1e-3, to_value=LARGEST)]))
        declare(self, 'progress', True, ParameterDescriptor(
            description='show a progress bar of the trials'))
        accept_integers_for_doubles(self)
        self._deferred = interruption.deferred if interruption else nullcontext
        self._check_signals = interruption.check if interruption else lambda: None
        self.activity = 'while starting'  # what an interruption or a lost node interrupts
        self._capture = None
        self._loop = SubscriptionLoop(self)
        for topic, kind, callback in (
                (STATE_TOPIC, JointState, self._on_state),
                (TRUE_STATE_TOPIC, JointState, self._on_true_state),
                (COMMAND_TOPIC, Float64MultiArray, self._on_command),
                (CLOCK_TOPIC, ClockMsg, self._on_clock)):
            self._loop.subscribe(kind, topic, callback, RELIABLE, raw=True)
        self.create_subscription(
            DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics, RELIABLE, raw=True)
        self._names = {role: f'/{self.get_parameter(role).value}'
                       for role in ('plant', 'controller')}
        self._ping = {role: self.create_client(GetParameters, f'{name}/get_parameters')
                      for role, name in self._names.items()}
        self._role = {}  # client -> 'plant' | 'controller'

        def client(kind, role, service):
            made = self.create_client(kind, f'{self._names[role]}/{service}')
            self._role[made] = role
            return made

        self._plant_params = client(SetParametersAtomically, 'plant', 'set_parameters_atomically')
        self._controller_params = client(SetParametersAtomically, 'controller',
                                         'set_parameters_atomically')
        self._plant_reset = client(Trigger, 'plant', 'reset')
        self._plant_start = client(Trigger, 'plant', 'start')
        self._plant_stop = client(Trigger, 'plant', 'stop')
        self._controller_reset = client(Trigger, 'controller', 'reset')
        self._folder = None  # bags/<study>/ once run_study has prepared it
        self._trials = None  # its RecordedTrials, once run_study has prepared it
        self._last = None  # Recorded of the last trial run
        self._loop.start()

    def destroy_node(self):
        """Stop the subscription thread, then destroy the node."""
        self._loop.stop()
        super().destroy_node()

    # Capture (subscription thread; /diagnostics: executor thread) -------------------------

    def _on_state(self, raw):
        capture = self._capture  # once: the main thread may end the trial meanwhile
        if capture is not None:
            capture.states.append(raw)

    def _on_true_state(self, raw):
        capture = self._capture  # once: the main thread may end the trial meanwhile
        if capture is not None:
            capture.true_states.append(raw)

    def _on_command(self, raw):
        capture = self._capture  # once: the main thread may end the trial meanwhile
        if capture is not None:
            capture.commands.append(raw)

    def _on_clock(self, raw):
        capture = self._capture  # once: the main thread may end the trial meanwhile
        if capture is not None:
            capture.clock.append(raw)

    def _on_diagnostics(self, raw):
        capture = self._capture
        if capture is None:
            return
        for status in decode_diagnostic_array(raw)[1]:
            values = dict(status.values)
            if status.name == 'fjr/plant' and values.get('run') == repr(capture.run_id):
                capture.diagnostics.append(raw)
                capture.end = (status, values)
                capture.done.set()

    # Calls and liveness (main thread) ------------------------------------------------------

    def _stall_s(self):
        return self.get_parameter('stall_timeout').value

    def _silent(self, roles):
        """The roles whose node does not answer get_parameters within PING_S."""
        futures = {role: self._ping[role].call_async(GetParameters.Request(
            names=['use_sim_time'])) for role in roles}
        deadline = time.monotonic() + PING_S
        while time.monotonic() < deadline and not all(f.done() for f in futures.values()):
            time.sleep(0.01)
        silent = [role for role, future in futures.items() if not future.done()]
        for role in silent:
            self._ping[role].remove_pending_request(futures[role])
        return silent

    def _check_alive(self, roles, waited):
        """Raise NodeLostError naming the nodes of `roles` that do not answer (after `waited`)."""
        silent = self._silent(roles)
        if silent:
            who = ' and the '.join(f'{role} ({self._names[role]})' for role in silent)
            raise NodeLostError(
                f'the {who} stopped answering {self.activity}: {waited}, and no answer to '
                f'get_parameters within {PING_S:g} s; the trial is not recorded')

    def _wait(self, future, what, role):
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        start = time.monotonic()
        while not done.wait(self._stall_s()):
            self._check_signals()
            waited = time.monotonic() - start
            self._check_alive((role,), f'{what}: no answer for {waited:.1f} s')
            if waited >= SERVICE_TIMEOUT_S:
                raise TrialError(f'{what}: no answer within {SERVICE_TIMEOUT_S:g} s '
                                 f'{self.activity}')
        return future.result()

    def _trigger(self, client, what):
        response = self._wait(client.call_async(Trigger.Request()), what, self._role[client])
        if not response.success:
            raise TrialError(f'{what} refused: {response.message}')
        return response.message

    def _set(self, client, parameters, what):
        request = SetParametersAtomically.Request(
            parameters=[p.to_parameter_msg() for p in parameters])
        result = self._wait(client.call_async(request), what, self._role[client]).result
        if not result.successful:
            raise TrialError(f'{what} refused: {result.reason}')

    # The graph -----------------------------------------------------------------------------

    def _graph(self):
        """(other nodes on the study's topics, what may be transient), as text.

        Transient: a second node of one of our names (a killed node stays in the graph until
        its DDS lease ends) or a publisher whose node the graph does not name yet.
        """
        names = [fully_qualified(ns, n) for n, ns in self.get_node_names_and_namespaces()]
        ours = (*self._names.values(), self.get_fully_qualified_name())
        transient = [f'{names.count(n)} nodes named {n}' for n in ours if names.count(n) > 1]
        foreign = []
        for topic, owner in ((STATE_TOPIC, self._names['plant']),
                             (COMMAND_TOPIC, self._names['controller'])):
            others = sorted({n for n in publisher_names(self, topic) if n != owner})
            if UNNAMED in others:
                others.remove(UNNAMED)
                transient.append(f'{topic} has a publisher whose node is not named yet')
            if others:
                foreign.append(f'{topic} is also published by {", ".join(others)}')
        return foreign, transient

    def _settled_graph(self, grace):
        """_graph() once nothing transient is left, another node is seen, or `grace` [s] ends."""
        deadline = time.monotonic() + grace
        foreign, transient = self._graph()
        while transient and not foreign and time.monotonic() < deadline:
            self.get_logger().warning(
                f'{"; ".join(transient)}: waiting up to {grace:g} s for the graph to settle '
                '(a killed node stays in it until its DDS lease ends)',
                throttle_duration_sec=5.0)
            time.sleep(0.1)
            foreign, transient = self._graph()
        return foreign, transient

    def _check_graph(self, refusing, grace):
        """InterferedError (`refusing`: why) unless only our nodes are on the study's topics.

        What may be transient is waited for up to `grace` [s] first.
        """
        foreign, transient = self._settled_graph(grace)
        if foreign or transient:
            raise InterferedError(f'{refusing}: {"; ".join(foreign + transient)}')

    def wait_for_nodes(self):
        """Block until plant and controller are matched and alone on the study's topics.

        InterferedError if another node publishes on /joint_states or the command topic, or
        if a second node of our names is still in the graph after GHOST_S.
        """
        deadline = time.monotonic() + NODES_S
        clients = (*self._role, *self._ping.values())
        while time.monotonic() < deadline:
            ready = all(c.service_is_ready() for c in clients)
            ready = ready and self.count_subscribers(STATE_TOPIC) >= 2
            ready = ready and self.count_subscribers(COMMAND_TOPIC) >= 2
            ready = ready and self.count_publishers(COMMAND_TOPIC) >= 1
            if ready:
                break
            time.sleep(0.05)
        else:
            raise TrialError(
                f'the plant and controller nodes did not appear within {NODES_S:g} s')
        time.sleep(0.5)  # let DDS finish matching the endpoints it has discovered
        self._check_graph('refusing to start the study', GHOST_S)

    # One trial -----------------------------------------------------------------------------

    def run_trial(self, config, payload):
        """The trial of `config.controller` at `payload` [kg], run over the ROS nodes.

        `config` carries the trial's truth (a robust draw's plant_error and sensing seed); the
        study asked the recordings (RecordedTrials.load) for this trial just before.
        """
        key = self._trials.current
        index, method = key.index, key.method
        drawn = '' if key.draw is None else f' draw {key.draw}'
        self.activity = f'during trial {index} of {method}{drawn} ({payload:g} kg)'
        setup = setup_trial(config, payload)
        self._check_graph(f'refusing to run trial {index} of {method}{drawn}', UNNAMED_S)
        self._set(self._controller_params, [
            *section_parameters(config, CONTROLLER_SECTIONS),
            Parameter('payload', value=payload)], 'controller parameters')
        tag = tag_of(self._trigger(self._controller_reset, 'controller reset'))
        if not tag:
            raise TrialError('the controller did not name the tag of its commands in its '
                             '~/reset answer (not an fjr controller?)')
        self._set(self._plant_params, [
            *section_parameters(config, PLANT_SECTIONS), Parameter('payload', value=payload),
            Parameter('initial_state', Parameter.Type.DOUBLE_ARRAY, list(setup.x0)),
            Parameter('mode', value='lockstep'), Parameter('command_source', value=tag)],
            'plant parameters')
        self._trigger(self._plant_reset, 'plant reset')
        capture = Capture()
        self._capture = capture
        try:
            message = self._trigger(self._plant_start, 'plant start')
            capture.run_id = int(message.split()[-1])
            self._watch(capture)
            status, values = capture.end if capture.end else (None, {})
            steps = int(values.get('steps', len(capture.states) - 1))
            finished = status is not None and status.level == OK
            self._wait_for_messages(capture, steps + 1, steps + 1 if finished else steps,
                                    steps * setup.period_ns, not config.sensing.exact)
        finally:
            self._capture = None
        commands, tags = [], []
        for raw in capture.commands:
            command_tag = decode_command(raw)[0]
            if command_tag == tag:
                commands.append(raw)
            else:
                tags.append(command_tag)
        states = capture.states[:steps + 1]
        # Exact sensing: the plant publishes no second copy; /joint_states is the truth.
        true_states = states if config.sensing.exact else capture.true_states[:steps + 1]
        # A trial that ended early has no command at its last state (as in the pure loop), even
        # if the controller's answer to it arrived: the plant never applied it.
        answered = len(states) if finished else max(len(states) - 1, 0)
        reason = '' if finished else (status.message if status else 'the plant did not report')
        trial = evaluate_recorded(setup, states, commands[:answered], reason, true_states)
        recorded = Recorded(setup, states, true_states, commands[:answered], capture.clock,
                            capture.diagnostics, trial)
        self._check_interference(recorded, key, values, tags,
                                 (len(capture.states), len(commands)))
        self._last = recorded
        return trial

    def _check_interference(self, recorded, key, values, tags, received):
        """Record the trial as interfered (InterferedError) if another node could have acted.

        Commands of another tag (the plant's count, or captured here: `tags`); more states than
        the plant's, or more commands of the controller than states (it answered another node's
        states): `received` = (states, the controller's commands) captured; another publisher
        on either topic as the trial ends (it was matched while the trial ran).
        """
        controller = self._names['controller']
        count = max(int(values.get('foreign_commands', '0')), len(tags))
        names = {n for n in values.get('foreign_publishers', '').split(', ') if n}
        names.update(t.partition('#')[0] for t in tags if t and not t.startswith(controller))
        reasons = []
        if count:
            reasons.append(f'{count} command(s) on {COMMAND_TOPIC} not from the controller '
                           'reached the plant (it integrated none of them)')
        states, commands = received
        expected = len(recorded.trial.t)  # the plant's, all delivered (reliable): any more are not
        if states != expected:
            reasons.append(f'{states} states arrived on /joint_states for {expected} of the '
                           'plant')
        if commands > expected:
            reasons.append(f'the controller sent {commands} commands for {expected} states (it '
                           'answered states of another node)')
        foreign, transient = self._settled_graph(UNNAMED_S)  # a new node named, if it can be
        reasons += foreign + transient
        if not reasons:
            return
        unnamed = False
        for topic, owner in ((STATE_TOPIC, self._names['plant']), (COMMAND_TOPIC, controller)):
            others = [n for n in publisher_names(self, topic) if n != owner]
            unnamed = unnamed or UNNAMED in others
            names.update(n for n in others if n != UNNAMED)
        gone = 'a node no longer in the graph'
        shown = ', '.join(sorted(names)) or (UNNAMED if unnamed else gone)
        path = self._trials.path(key)
        why = '; '.join(reasons)
        status = DiagnosticStatus(ERROR, 'fjr/dlcc: trial interfered', f'interfered: {shown}',
                                  'fjr_dlcc', (('interference', why),
                                               ('foreign_commands', str(count)),
                                               ('foreign_publishers', shown)))
        self._write(path, recorded, key, '', {
            'outcome': 'interfered', 'interference': why, 'foreign_commands': str(count),
            'foreign_publishers': shown}, status)
        raise InterferedError(
            f'another node ({shown}) interfered {self.activity}: {why}; the trial is recorded '
            f'as interfered in {path}, without a verdict, and not counted')

    def _watch(self, capture):
        """Until the plant reports the trial's end; a node that stops answering ends the study."""
        start = last_progress = time.monotonic()
        seen = -1
        timeout = self.get_parameter('trial_timeout').value
        while not capture.done.wait(WATCH_S):
            self._check_signals()
            now = time.monotonic()
            count = len(capture.states) + len(capture.commands)
            if count != seen:
                seen, last_progress = count, now
            elif now - last_progress >= self._stall_s():
                self._check_alive(('plant', 'controller'),
                                  f'no new state or command for {now - last_progress:.1f} s')
                # Both answer (e.g. a law without a command): the plant's command_timeout ends it.
                last_progress = time.monotonic()
            if now - start > timeout:
                self._trigger(self._plant_stop, 'plant stop')
                capture.done.wait(5.0)
                return

    def _wait_for_messages(self, capture, states, commands, end_ns, true_states):
        """Until the states, true states, commands and /clock of the trial's end have arrived.

        `states` states (and as many true ones if `true_states`), `commands` commands, and the
        /clock of `end_ns`.
        """
        deadline = time.monotonic() + MESSAGES_S
        true_wanted = states if true_states else 0
        while time.monotonic() < deadline:
            if (len(capture.states) >= states and len(capture.true_states) >= true_wanted
                    and len(capture.commands) >= commands and capture.clock
                    and decode_clock(capture.clock[-1]) == end_ns):
                return
            time.sleep(0.001)
        raise TrialError(
            f'the recording is incomplete: {len(capture.states)}/{states} states, '
            f'{len(capture.true_states)}/{true_wanted} true states, '
            f'{len(capture.commands)}/{commands} commands and the /clock at the end '
            f'({end_ns} ns) arrived')

    # Recording -----------------------------------------------------------------------------

    def recordings(self, folder):
        """The trials keeper of the recordings in `folder` (fjr_dlcc.resume.RecordedTrials).

        run_trial runs the trial its `load` was last asked for; its `save` records it.
        """
        self._trials = RecordedTrials(folder, self.record, self._stale)
        return self._trials

    def _stale(self, path):
        self.get_logger().warning(f'{path} is not a complete trial with a verdict (an '
                                  'interfered trial?): it is run again and replaced')

    def record(self, record, path):
        """Write the last trial's rosbag2 recording `path`, its verdict and reproduction data."""
        self.activity = (f'after trial {record.index} of {record.trial.method} (setting up the '
                         'next trial, or writing the summary and report)')
        v = record.verdict
        described = summary(record.trial, v)
        verdict = {'outcome': 'pass' if v.passed else 'fail',
                   **{key: _text(described[key]) for key in VERDICT_FIELDS}}
        status = DiagnosticStatus(
            OK if v.passed else ERROR, 'fjr/dlcc: trial verdict',
            'pass' if v.passed else f'fail: {v.binding.name}', 'fjr_dlcc',
            tuple((k, value) for k, value in verdict.items() if k != 'outcome'))
        key = TrialKey(record.trial.method, record.index, record.payload, record.draw)
        self._write(path, self._last, key, record.purpose, verdict, status)

    def _write(self, path, recorded, key, purpose, outcome, status):
        """The rosbag2 folder `path` of trial `key`; `outcome` and `status` say what it was."""
        setup, trial = recorded.setup, recorded.trial
        config = setup.config
        period = setup.period_ns
        custom = {
            'fjr_version': __version__, 'study': config.study.name, 'method': trial.method,
            'trial_index': str(key.index), 'purpose': purpose,
            'draw': '' if key.draw is None else str(key.draw),
            'robust_seed': str(config.robust.seed), 'sensing_seed': str(config.sensing.seed),
            'plant_error': json.dumps({n: getattr(config.plant_error, n) for n in UNCERTAIN}),
            'payload_kg': repr(setup.payload), 'model_payload_kg': repr(setup.model_payload),
            'gains': json.dumps(list(setup.gains)),
            'initial_state': json.dumps([float(x) for x in setup.x0]),
            'period_ns': str(period), 'steps': str(setup.steps),
            'config': config_yaml(config),
            'rerun': (f'python -m fjr_controller.trial --config <config as a file> --method '
                      f'{trial.method} --payload {setup.payload!r}'),
        }
        end_ns = (len(trial.t) - 1) * period
        # The true state is recorded as it was published: only when the sensing is not exact.
        truth = not config.sensing.exact
        with self._deferred(), BagWriter(path, custom) as bag:
            for topic, kind in TOPICS.items():
                if truth or topic != TRUE_STATE_TOPIC:
                    bag.add_topic(topic, kind,
                                  LATCHED_QOS if topic in LATCHED_TOPICS else QOS)
            base = setup.chain.base_link
            bag.write(ROBOT_DESCRIPTION_TOPIC, encode_string(setup.chain.text), 0)
            bag.write(PATH_MARKERS_TOPIC, encode_marker_array(
                0, base, [(DESIRED_PATH, (0.0, 0.0, 0.0), setup.reference.tips.tolist())]), 0)
            for k, raw in enumerate(recorded.states):
                bag.write(STATE_TOPIC, raw, k * period)
            for k, raw in enumerate(recorded.true_states if truth else ()):
                bag.write(TRUE_STATE_TOPIC, raw, k * period)
            for raw in recorded.clock:
                ns = decode_clock(raw)
                bag.write(CLOCK_TOPIC, raw, ns)
                tip = tuple(trial.tip[ns // period].tolist())
                bag.write(TIP_MARKERS_TOPIC, encode_marker_array(ns, base, [(TIP, tip, ())]), ns)
            for k, raw in enumerate(recorded.commands):  # those the plant applied
                bag.write(COMMAND_TOPIC, raw, k * period)
            for k in range(len(trial.t)):
                ns = k * period
                bag.write('/fjr/tip', encode_point_stamped(ns, *trial.tip[k], base), ns)
                bag.write('/fjr/tip_desired', encode_point_stamped(ns, *trial.tip_d[k], base), ns)
            base, names = frames(config.robot)  # base: the chain's root link, as above
            poses = link_poses(config.robot, trial.state[:, :setup.chain.n])
            for k, frame_poses in enumerate(poses):
                ns = k * period
                bag.write(TF_TOPIC, encode_tf(ns, base, names, frame_poses), ns)
            for raw in recorded.diagnostics:
                bag.write(DIAGNOSTICS_TOPIC, raw, end_ns)
            bag.write(DIAGNOSTICS_TOPIC, encode_diagnostic_array(end_ns, [status]), end_ns)
            bag.update_custom_data(outcome)

    # The study -----------------------------------------------------------------------------

    def run_study(self):
        """The whole study; returns the summary dict."""
        sections = config_sections_from_parameters(self, tuple(SECTIONS), self._defaults)
        config = replace(self._defaults, **sections)
        out = self.get_parameter('out').value or f'results/{config.study.name}'
        self._folder, removed, lock = prepare_study_folder(
            self.get_parameter('bags').value, config, self.get_parameter('fresh').value)
        with lock:  # no other study writes into the folder while this one runs
            for path in removed:
                self.get_logger().info(f'removed {path}')
            self.activity = 'while waiting for the plant and controller'
            self.wait_for_nodes()
            self.get_logger().info(
                f'study {config.study.name}: {", ".join(config.study.methods)}')
            summary = run_and_report(config, out, runner=self.run_trial,
                                     trials=self.recordings(self._folder),
                                     show_progress=self.get_parameter('progress').value,
                                     fresh=self.get_parameter('fresh').value)
            print_table(summary)
            if self._trials.reused:
                self.get_logger().info(
                    f'{self._trials.reused} trial(s) reused from {self._folder}')
            print(f'recordings: {self._folder}/   report: {Path(out) / "report.md"}')
            return summary


def main(args=None):
    """`ros2 run fjr dlcc`: run the study over the plant and controller nodes, then exit."""
    ensure_localhost_discovery()
    interruption = Interruption()
    interruption.install()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = spinner = None
    executor = SingleThreadedExecutor()
    code = 0
    try:
        node = SupervisorNode(interruption)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, name='dlcc-executor')
        spinner.start()
        node.run_study()
    except Interrupted as stop:
        interruption.hold()
        what = node.activity if node is not None else 'while starting'
        resume = ('; rerun the same command to resume'
                  if node is not None and node._folder is not None else '')
        rclpy.logging.get_logger('dlcc').error(
            f'interrupted by {stop} {what}: an unfinished trial is not recorded{resume}')
        code = 128 + stop.signum
    except (ConfigError, PathError, InvalidParameterTypeException,
            InvalidParameterValueException) as error:
        rclpy.logging.get_logger('dlcc').fatal(f'bad configuration: {error}')
        code = 2
    except (StudyFolderError, OutputFolderError) as error:
        rclpy.logging.get_logger('dlcc').fatal(str(error))
        code = 2
    except (TrialError, OSError) as error:
        rclpy.logging.get_logger('dlcc').error(str(error))
        code = 1
    finally:
        interruption.hold()
        executor.shutdown()
        if spinner is not None:
            spinner.join()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == '__main__':
    main()
