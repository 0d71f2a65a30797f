"""The DLCC supervisor on a real arm (`ros2 run fjr dlcc_hardware`): one run, or a guided search.

A real arm behind ros2_control gives /joint_states and takes the command topic, nothing else
(docs/hardware.md). The supervisor talks to fjr's controller only, through its parameters and
`~/reset` (checked by its structured statuses, fjr_sim.protocol), and watches the arm:

1. waits for /joint_states (none within `state_wait`: exit 2, naming the topic) and checks the
   URDF's joints and their rotors are in them;
2. has the controller hold the arm where it is, and waits until it is at rest;
3. plans the run from there (fjr_controller.plan: the approach, the path, the stop) with the
   declared payload, and has the controller follow it;
4. watches the run; aborts (the controller then holds where the arm is) when no state comes
   for `state_timeout`, another node publishes commands, the tip strays from the plan by more
   than `abort_tip_error`, or on SIGINT, SIGTERM or SIGHUP;
5. after the stop, holds, evaluates the path part from the measured states and their stamps
   (fjr_dlcc.hardware_run), records the run as a rosbag2 folder, and writes summary.json;
6. a run whose control loop did not keep up (the controller's timing: more than
   `timing_unanswered_max` of its states unanswered within their period, a state rate off the
   configured one by more than that share, or a latency p99 over `timing_p99_max_periods`
   periods) is a fault, not a verdict (exit 1), and so is one whose
   capture lacks a law torque the controller counted or a state one answers (capture_fault).

With `search:=true` it is the guided DLCC (fjr_dlcc.guided_search): it prints "mount X kg, then
press Enter (or type the mass you mounted)", reads stdin, runs, and ends with the experimental
DLCC and its trials, beside the simulated DLCC of the same configuration.

`emulated:=true` is for fjr's own emulated arm (the plant node in mode free) only: "mounting" a
payload sets the emulated arm's `payload` and resets it at rest where it is, as a person would.

Exit codes: 0 every run was carried out (whatever its verdict), 1 a run was aborted, 2 bad
input (configuration, no /joint_states, joints missing), 128 + n interrupted by signal n.
"""

from dataclasses import replace
import json
from pathlib import Path
import secrets
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import ParameterDescriptor, ParameterType
import rclpy
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.signals import SignalHandlerOptions
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray

from fjr_controller.plan import Plan
from fjr_controller.trial import setup_trial
from fjr_dlcc.guards import TrialError
from fjr_dlcc.guided_search import GuidedSearch
from fjr_dlcc.hardware_run import (
    COMMANDED_TOPIC,
    Captured,
    capture_fault,
    measured_states,
    run_custom,
    run_verdict,
    stamps_of,
    timing_fault,
    verdict_fields,
    write_run,
)
from fjr_dlcc.signals import Interrupted, Interruption
from fjr_dlcc.store import OutputFolderError, check_writable, session_folder
from fjr_dlcc.study import study_method
from fjr_ros.calls import CallError, NodeCalls
from fjr_ros.cdr import (
    DecodeError,
    decode_diagnostic_array,
    decode_frame_id,
    decode_joint_state,
)
from fjr_ros.graph import UNNAMED, publisher_names
from fjr_ros.loop import SubscriptionLoop
from fjr_ros.main import ensure_localhost_discovery, log_discovery_range
from fjr_ros.parameters import (
    config_sections_from_parameters,
    declare,
    declare_config,
    parameter_value,
    section_parameters,
)
from fjr_ros.qos import RELIABLE
from fjr_sim import files, protocol
from fjr_sim import robot as robots
from fjr_sim.params import SECTIONS, ConfigError
from fjr_sim.path import PathError
from fjr_sim.state import JointNameError, link_angles, link_speeds, rotor_names, rotor_speeds
from fjr_sim.topics import COMMAND_TOPIC, DIAGNOSTICS_TOPIC, STATE_TOPIC

CONTROLLER_SECTIONS = ('robot', 'motor', 'path', 'controller')
WATCH_S = 0.01  # how often a run is looked at [s]
STATUS_S = 10.0  # wait for the controller's status after a reset [s]
SETTLE_S = 0.5  # the arm after the stop, still recorded, before the hold [s]
REST_S = 0.2  # the arm counts as at rest when it stays so this long [s]
NAMED_S = 5.0  # wait for the graph to name a publisher's node [s]
CAPTURE_S = 2.0  # wait for the run's last messages to be captured [s]


class InputError(ValueError):
    """Bad input found before any run: exit 2."""


class AbortedError(RuntimeError):
    """A run was aborted (the controller holds the arm): its cause.

    `safety`: the arm could not follow the plan (its tip strayed beyond abort_tip_error), which
    the payload decides: in a search that payload fails. Otherwise a fault.
    """

    def __init__(self, message, safety=False):
        super().__init__(message)
        self.safety = safety


def _tag(raw):
    """The generation tag of a serialized law-torque message ('' if it is not one)."""
    try:
        return decode_frame_id(raw)
    except DecodeError:
        return ''


class HardwareSupervisor(Node):
    """Runs the path on a real arm through fjr's controller node, and judges it."""

    def __init__(self, interruption):
        super().__init__('dlcc_hardware')
        log_discovery_range(self)
        self._defaults = declare_config(self, tuple(SECTIONS))
        for name, default, what in (
                ('payload', 0.0, 'the payload mounted (declared to the controller) [kg]'),
                ('out', 'results/hardware', 'folder of summary.json'),
                ('bags', 'bags/hardware', 'folder of the recordings: each invocation records '
                 'its runs in a session_<UTC time> folder of its own'),
                ('controller', 'controller', 'name of the controller node'),
                ('state_wait', 10.0, 'wait for the first /joint_states [s]'),
                ('state_timeout', 0.25, 'no state this long aborts a run [s]'),
                ('settle_timeout', 30.0, 'wait for the arm to come to rest [s]'),
                ('rest_speed', 1e-3, 'largest link and rotor speed at rest [rad/s]'),
                ('abort_tip_error', 0.05, "the tip this far from the plan's aborts [m]"),
                ('timing_unanswered_max', 0.1, 'a larger share of states not answered within '
                 'their period makes a run a fault, not a verdict [-]'),
                ('timing_p99_max_periods', 3.0, 'a state → command latency p99 over this '
                 'many periods makes a run a fault, not a verdict [-]'),
                ('search', False, 'the guided DLCC search (stdin: the masses mounted)'),
                ('emulated', False, "the arm is fjr's emulated one (the plant in mode free): "
                                    'mounting sets its payload')):
            declare(self, name, default, ParameterDescriptor(description=what))
        declare(self, 'rotor_joints', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING_ARRAY,
            description='the rotor (motor-side) joints on /joint_states, one per URDF joint; '
                        'empty: <joint>_rotor'))
        self._interruption = interruption
        self._check_signals = interruption.check
        self.activity = 'while starting'
        self._lock = threading.Lock()
        self._capture = None  # Captured of the run being watched
        self._session = None  # bags/session_<time>: this invocation's recordings
        self._plan_tag = ''  # the controller's tag of the plan's generation
        self._last_state = None  # (arrival [ns], serialized) of the newest state
        self._statuses = []  # the controller's statuses (event, values), in order
        self._loop = SubscriptionLoop(self)
        self._loop.subscribe(JointState, STATE_TOPIC, self._on_state, RELIABLE, raw=True)
        self._loop.subscribe(Float64MultiArray, COMMAND_TOPIC,
                             lambda raw: self._keep('commands', raw), RELIABLE, raw=True)
        self._loop.subscribe(JointState, COMMANDED_TOPIC, self._on_commanded, RELIABLE,
                             raw=True)
        self.create_subscription(DiagnosticArray, DIAGNOSTICS_TOPIC, self._on_diagnostics,
                                 RELIABLE, raw=True)
        self._controller = f'/{self.get_parameter("controller").value}'
        roles = {'controller': self._controller}
        if self.get_parameter('emulated').value:
            roles['plant'] = '/plant'
        self.calls = NodeCalls(self, roles, lambda: 2.0, self._check_signals,
                               lambda: self.activity)
        self._loop.start()

    def destroy_node(self):
        """Stop the subscription thread, then destroy the node."""
        self._loop.stop()
        super().destroy_node()

    def value(self, name):
        """A parameter's value (() for an unset list)."""
        return parameter_value(self, name)

    # Messages (subscription thread; /diagnostics: executor) ---------------------------------

    def _on_state(self, raw):
        entry = (time.time_ns(), raw)
        with self._lock:
            self._last_state = entry
            if self._capture is not None:
                self._capture.states.append(entry)

    def _keep(self, field, raw):
        with self._lock:
            if self._capture is not None:
                getattr(self._capture, field).append((time.time_ns(), raw))

    def _on_commanded(self, raw):
        self._keep('commanded', raw)  # (the plan's generation is kept once its tag is known)

    def _on_diagnostics(self, raw):
        kept = False
        for status in decode_diagnostic_array(raw)[1]:
            if status.name == protocol.CONTROLLER_STATUS:
                values = dict(status.values)
                with self._lock:
                    self._statuses.append((values.get('event', ''), values))
                kept = True
        if kept:
            self._keep('diagnostics', raw)

    # The controller -------------------------------------------------------------------------

    def _controller_status(self, event, request, timeout=STATUS_S):
        """The controller's `event` status of `request` (values), waited for."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            with self._lock:
                found = [v for e, v in self._statuses
                         if e == event and v.get('request') == request]
            if found:
                return found[-1]
            self._check_signals()
            time.sleep(WATCH_S)
        raise TrialError(f'the controller reported no {event} status within {timeout:g} s '
                         f'{self.activity} (not an fjr controller?)')

    def follow(self, config, payload, reference, **extra):
        """Have the controller follow `reference`; returns its reset status (values)."""
        request = secrets.token_hex(6)
        joints = robots.robot_chain(config.robot).joints
        rotors = list(self.value('rotor_joints') or rotor_names(joints))
        parameters = [*section_parameters(config, CONTROLLER_SECTIONS),
                      Parameter('payload', value=payload),
                      Parameter('rotor_joints', Parameter.Type.STRING_ARRAY, rotors),
                      Parameter('hardware', value=True), Parameter('reference', value=reference),
                      Parameter('request', value=request)]
        for name in ('hold_pose', 'plan_start', 'plan_durations'):
            parameters.append(Parameter(name, Parameter.Type.DOUBLE_ARRAY,
                                        [float(v) for v in extra.get(name, ())]))
        self.calls.set_atomically('controller', parameters, 'controller parameters')
        ok, message = self.calls.trigger('controller', 'reset', 'controller reset')
        if not ok:
            raise TrialError(f'controller reset refused {self.activity}: {message}')
        return self._controller_status(protocol.RESET, request)

    def hold(self, config, payload):
        """The controller holds the arm where it is (failing that, the error is logged)."""
        try:
            self.follow(config, payload, 'hold')
        except (TrialError, CallError) as error:
            self.get_logger().error(f'could not make the controller hold the arm: {error}')

    # The arm --------------------------------------------------------------------------------

    def wait_for_states(self, joints, rotors):
        """The first state; InputError if none comes within state_wait or names are missing."""
        deadline = time.monotonic() + self.value('state_wait')
        while self._last_state is None:
            if time.monotonic() > deadline:
                raise InputError(f'no message on {STATE_TOPIC} within '
                                 f'{self.value("state_wait"):g} s: is the arm (its '
                                 'joint_state_broadcaster) running?')
            self._check_signals()
            time.sleep(WATCH_S)
        try:
            measured_states([self._last_state[1]], joints, rotors)
        except JointNameError as error:
            raise InputError(f'{STATE_TOPIC}: {error} (set rotor_joints to the motor-side '
                             'joints it publishes)') from None

    def at_rest(self, joints, rotors):
        """The link angles where the arm comes to rest; AbortedError if it does not in time."""
        deadline = time.monotonic() + self.value('settle_timeout')
        since = None
        while True:
            state = measured_states([self._last_state[1]], joints, rotors)[1][0]
            now = time.monotonic()
            speed = max(*abs(link_speeds(state)), *abs(rotor_speeds(state)))
            if speed <= self.value('rest_speed'):
                since = since or now
                if now - since >= REST_S:
                    return link_angles(state)
            else:
                since = None
            if now > deadline:
                raise AbortedError(f'the arm did not come to rest within '
                              f'{self.value("settle_timeout"):g} s (speeds up to '
                              f'{speed:.3g} rad/s)')
            self._check_signals()
            time.sleep(WATCH_S)

    def _foreign_commands(self, grace=0.0):
        """Other publishers of the command topic (a new one's node waited for `grace` [s])."""
        deadline = time.monotonic() + grace
        while True:
            others = [n for n in publisher_names(self, COMMAND_TOPIC) if n != self._controller]
            if UNNAMED not in others or time.monotonic() >= deadline:
                return others
            time.sleep(WATCH_S)  # a node the graph does not name yet: ours, just started?

    # One run ----------------------------------------------------------------------------------

    def run(self, config, payload, index=0):
        """One run with `payload` [kg] declared; (summary dict, exit code 0 or 1)."""
        self.activity = f'during run {index} ({payload:g} kg)'
        setup = setup_trial(config, payload)
        joints = setup.chain.joints
        rotors = tuple(self.value('rotor_joints') or rotor_names(joints))
        self.wait_for_states(joints, rotors)
        foreign = self._foreign_commands(grace=NAMED_S)
        if foreign:
            raise InputError(f'{COMMAND_TOPIC} is also published by {", ".join(foreign)}: '
                             'stop it before a run')
        plan, captured, aborted, safety = None, Captured([], [], [], []), '', False
        self._plan_tag = ''
        try:
            self.follow(config, payload, 'hold')
            q_start = self.at_rest(joints, rotors)
            plan = Plan(config, payload, q_start)
            self.get_logger().info(
                f'{self.activity}: approach {plan.Ta:g} s from {q_start.tolist()}, path '
                f'{plan.T:g} s, stop {plan.Ts:g} s')
            with self._lock:
                self._capture = captured
            status = self.follow(config, payload, 'plan', plan_start=q_start,
                                 plan_durations=(plan.Ta, plan.Ts))
            self._plan_tag = status['tag']
            self._watch(config, plan, captured, joints, rotors)
            self.follow(config, payload, 'hold')
            self._await_capture(captured)
        except Interrupted as stop:
            self._interruption.hold()  # from now on a signal is only noted: hold the arm
            aborted = f'interrupted by {stop}'
            self.hold(config, payload)
        except (AbortedError, TrialError, CallError) as error:
            aborted, safety = str(error), getattr(error, 'safety', False)
            self.hold(config, payload)
        finally:
            self._stop_capture()
        # The law's torques of the plan's generation only: its first ones may come before the
        # reset's status names its tag, and plan time 0 is the first of them.
        captured = captured._replace(commanded=[
            entry for entry in captured.commanded if _tag(entry[1]) == self._plan_tag])
        if aborted:
            self.get_logger().error(f'run {index} aborted: {aborted}')
        summary = self._finish_run(setup, plan, captured, aborted, joints, rotors, index)
        aborted = summary['aborted']  # (or the loop's timing made it no verdict)
        summary['abort_kind'] = ('safety' if safety else 'fault') if aborted else ''
        return summary, 1 if aborted else 0

    def _stop_capture(self):
        with self._lock:
            self._capture = None

    def _await_capture(self, captured):
        """Until the capture holds the plan's law torques and the newest one's state, or CAPTURE_S.

        As many law torques as the controller counted; capture_fault judges what then lacks.
        When the hold's reset status has come, the final timing of the plan has (one
        publisher, in order); law torques and states come on readers of their own, and the
        last of them may still be on their way.
        """
        timing = self._timing()
        if not timing.get('final'):
            return
        deadline = time.monotonic() + CAPTURE_S
        while time.monotonic() < deadline:
            with self._lock:
                law = [raw for _, raw in captured.commanded if _tag(raw) == self._plan_tag]
                newest = captured.states[-1][1] if captured.states else None
            if (law and newest and len(law) >= timing['answered']
                    and stamps_of([law[-1]])[0] <= stamps_of([newest])[0]):
                return
            self._check_signals()
            time.sleep(WATCH_S)

    def _first_answer(self, captured):
        """The stamp [ns] of the first state the controller answered in the plan, or None."""
        if not captured.commanded:
            return None
        return decode_joint_state(captured.commanded[0][1])[0]

    def _watch(self, config, plan, captured, joints, rotors):
        """Until the plan and SETTLE_S are over; AbortedError on a fault."""
        numeric = robots.numeric(config.robot)
        n = len(joints)
        timeout_ns = round(self.value('state_timeout') * 1e9)
        abort_tip = self.value('abort_tip_error')
        t0 = None
        last_graph = 0.0
        began = time.monotonic()
        on_path = False
        while True:
            self._check_signals()
            time.sleep(WATCH_S)
            now = time.time_ns()
            with self._lock:
                last = self._last_state
            if t0 is None:
                t0 = self._first_answer(captured)
                if t0 is None:
                    if time.monotonic() - began > STATUS_S:
                        raise AbortedError(f'the controller answered no state of the plan within '
                                      f'{STATUS_S:g} s')
                    continue
            if now - last[0] > timeout_ns:
                raise AbortedError(f'no state on {STATE_TOPIC} for '
                              f'{(now - last[0]) / 1e9:.3f} s (state_timeout '
                              f'{timeout_ns / 1e9:g} s)')
            stamp, state = measured_states([last[1]], joints, rotors)
            tau = (int(stamp[0]) - t0) / 1e9
            desired = numeric.tip(plan.column(tau)[:n])
            error = float(((numeric.tip(link_angles(state[0])) - desired) ** 2).sum()
                          ** 0.5)
            if error > abort_tip:
                raise AbortedError(f'the tip is {error * 1e3:.1f} mm from the plan at '
                                   f'τ = {tau:.3f} s (abort_tip_error {abort_tip * 1e3:g} mm)',
                                   safety=True)
            if time.monotonic() - last_graph > 0.5:
                last_graph = time.monotonic()
                foreign = self._foreign_commands()
                if foreign:
                    raise AbortedError(f'{COMMAND_TOPIC} is also published by '
                                       f'{", ".join(foreign)}')
            if not on_path and tau >= plan.Ta:
                on_path = True
                self.get_logger().info(f'{self.activity}: on the path')
            if tau > plan.duration + SETTLE_S:
                return

    def _finish_run(self, setup, plan, captured, aborted, joints, rotors, index):
        """Evaluate (the path part, if any was run), record and summarize a run.

        A run carried out whose loop did not keep up becomes aborted (timing_fault).
        """
        config = setup.config
        summary = {'payload_kg': setup.payload, 'method': config.controller.method,
                   'passed': False, 'aborted': aborted}
        t0 = self._first_answer(captured)
        trial = None
        if plan is not None:
            summary['plan'] = {'approach_s': plan.Ta, 'path_s': plan.T, 'stop_s': plan.Ts,
                               'q_start': plan.approach.start[0].tolist()}
        if plan is not None and t0 is not None:
            trial, verdict, first, last = run_verdict(setup, plan, t0, captured, joints,
                                                      rotors, config.study.r_p)
            if trial is not None:
                summary['verdict'] = verdict_fields(trial, verdict)
                summary['passed'] = verdict.passed and not aborted
                summary['path_start_stamp_ns'], summary['path_end_stamp_ns'] = first, last
        summary['timing'] = self._timing()
        if not aborted:
            aborted = timing_fault(summary['timing'], setup.period_ns,
                                   self.value('timing_unanswered_max'),
                                   self.value('timing_p99_max_periods')) or capture_fault(
                summary['timing'], stamps_of(raw for _, raw in captured.commanded),
                stamps_of(raw for _, raw in captured.states))
            if aborted:
                self.get_logger().error(f'run {index} is not a verdict: {aborted}')
                summary['aborted'], summary['passed'] = aborted, False
        if captured.states:
            path = self._session / f'run_{index:03d}_{setup.payload:.6f}kg'
            write_run(path, setup, captured, trial, joints, rotors, run_custom(setup, plan, {
                'passed': summary['passed'], 'aborted': aborted,
                'path_start_stamp_ns': str(summary.get('path_start_stamp_ns', ''))}))
            summary['recording'] = str(path)
        return summary

    def _timing(self):
        """The controller's last `timing` status of the plan's generation (its figures)."""
        with self._lock:
            found = [v for e, v in self._statuses
                     if e == protocol.TIMING and v.get('tag') == self._plan_tag]
        if not found:
            return {}
        return {k: _number(v) for k, v in found[-1].items() if k not in ('event', 'tag')}

    # The study on hardware ------------------------------------------------------------------

    def config(self):
        """The Config of the parameters."""
        sections = config_sections_from_parameters(self, tuple(SECTIONS), self._defaults)
        return replace(self._defaults, **sections)

    def mount(self, config, mass):
        """The emulated arm's `payload` set and its reset at rest where it is."""
        joints = robots.robot_chain(config.robot).joints
        rotors = tuple(self.value('rotor_joints') or rotor_names(joints))
        rest = link_angles(measured_states([self._last_state[1]], joints, rotors)[1][0])
        self.calls.set_atomically('plant', [Parameter('payload', value=float(mass)), Parameter(
            'rest_pose', Parameter.Type.DOUBLE_ARRAY, rest.tolist())], 'emulated arm parameters')
        ok, message = self.calls.trigger('plant', 'reset', 'emulated arm reset')
        if not ok:
            raise TrialError(f'the emulated arm refused to reset: {message}')

    def run_all(self, read_line=sys.stdin.readline):
        """One run, or the guided search; (summary, exit code)."""
        config = self.config()
        out = Path(self.value('out'))
        check_writable(out)
        check_writable(Path(self.value('bags')), 'bags folder')
        self._session = session_folder(self.value('bags'))
        if not self.value('search'):
            summary, code = self.run(config, self.value('payload'))
        else:
            summary, code = self.search(config, read_line)
        files.write_text(out / 'summary.json', json.dumps(summary, indent=1) + '\n')
        print(f'summary: {out / "summary.json"}', flush=True)
        return summary, code

    def search(self, config, read_line):
        """The guided DLCC: mount, run, until the search is done; (summary, exit code)."""
        study = config.study
        guided = GuidedSearch(study.payload_step, study.tolerance, study.max_payload)
        joints = robots.robot_chain(config.robot).joints
        self.wait_for_states(joints, tuple(self.value('rotor_joints') or rotor_names(joints)))
        runs, code = [], 0
        while (proposed := guided.proposal()) is not None:
            print(f'mount {proposed:g} kg, then press Enter (or type the mass you mounted)',
                  flush=True)
            answer = read_line().strip()
            mass = float(answer) if answer else proposed
            if self.value('emulated'):
                self.mount(config, mass)
            summary, code = self.run(config, mass, len(runs))
            runs.append(summary)
            if code and summary['abort_kind'] != 'safety':
                break  # a fault: the search cannot go on
            code = 0  # (a safety abort: the arm could not carry this payload, held)
            guided.report(mass, summary['passed'])
            print(f'run {len(runs) - 1}: {mass:g} kg '
                  f'{"passed" if summary["passed"] else "failed"}', flush=True)
        simulated = study_method(config, config.controller.method).search.dlcc
        result = {'dlcc_kg': guided.dlcc, 'simulated_dlcc_kg': simulated, 'note': guided.note,
                  'runs': runs, 'aborted': runs[-1]['aborted'] if code else '',
                  'passed': not code}
        if not code:
            print(f'experimental DLCC: {guided.dlcc:g} kg (simulated: {simulated:g} kg, the '
                  'same configuration in process)', flush=True)
        return result, code


def _number(text):
    try:
        return json.loads(text)
    except ValueError:
        return text


def main(args=None):
    """`ros2 run fjr dlcc_hardware`: one run (or the guided search) on a real arm, then exit."""
    ensure_localhost_discovery()
    interruption = Interruption()
    interruption.install()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = spinner = None
    executor = SingleThreadedExecutor()
    code = 0
    log = rclpy.logging.get_logger('dlcc_hardware')
    try:
        node = HardwareSupervisor(interruption)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, name='dlcc-executor')
        spinner.start()
        _, code = node.run_all()
    except Interrupted as stop:
        interruption.hold()
        log.error(f'interrupted by {stop} {node.activity if node else ""}: the controller holds '
                  'the arm')
        code = 128 + stop.signum
    except (ConfigError, PathError, InputError, OutputFolderError) as error:
        log.fatal(f'bad input: {error}')
        code = 2
    except (TrialError, CallError, OSError) as error:
        log.error(str(error))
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
