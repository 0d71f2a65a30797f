"""The DLCC supervisor node (`ros2 run fjr dlcc`): the study of fjr_dlcc.study over ROS.

For each trial it sets payload, method, gains and initial state on the plant and controller
nodes (SetParametersAtomically), resets both and starts the plant (std_srvs/Trigger), captures
`/joint_states`, `/effort_controller/commands`, `/clock` and `/diagnostics` as they flow, waits
for the plant's end-of-trial diagnostic, evaluates the trial with the same engine as the
in-process study, and records it as a rosbag2 folder under `bags/<study>/`. When every method is
done it writes summary.json and the report, then exits (0 on success).
"""

from dataclasses import replace
import json
import math
import os
from pathlib import Path
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from diagnostic_msgs.msg import DiagnosticStatus as StatusMsg
from rcl_interfaces.msg import ParameterDescriptor
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.serialization import deserialize_message
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger
import yaml

from fjr_controller.trial import evaluate_samples, setup_trial
from fjr_dlcc.decode import decode_clock, decode_float64_multi_array, decode_joint_state
from fjr_dlcc.recorder import (
    ERROR,
    OK,
    BagWriter,
    DiagnosticStatus,
    QosProfile,
    encode_diagnostic_array,
    encode_point_stamped,
)
from fjr_dlcc.study import print_table, run_and_report
from fjr_sim import __version__
from fjr_sim.node import (
    COMMAND_TOPIC,
    DISCOVERY_RANGE,
    RELIABLE,
    SubscriptionLoop,
    config_sections_from_parameters,
    declare_config_parameters,
    ensure_localhost_discovery,
    load_defaults,
)
from fjr_sim.params import SECTIONS, ConfigError
from fjr_sim.path import PathError
from fjr_sim.state import joint_indices, state_from_joints

PLANT_SECTIONS = ('robot', 'motor', 'path', 'controller', 'plant')
QOS = QosProfile(depth=RELIABLE.depth)  # as the nodes offer them: reliable, volatile
CONTROLLER_SECTIONS = ('robot', 'path', 'controller')
TOPICS = {
    '/joint_states': 'sensor_msgs/msg/JointState',
    COMMAND_TOPIC: 'std_msgs/msg/Float64MultiArray',
    '/clock': 'rosgraph_msgs/msg/Clock',
    '/diagnostics': 'diagnostic_msgs/msg/DiagnosticArray',
    '/fjr/tip': 'geometry_msgs/msg/PointStamped',
    '/fjr/tip_desired': 'geometry_msgs/msg/PointStamped',
}


class TrialError(RuntimeError):
    """The nodes did not run a trial (a service refused or timed out)."""


def section_parameters(config, sections):
    """Rclpy Parameters `section.field` of a Config's sections, typed as the nodes declare them."""
    out = []
    for section in sections:
        values = getattr(config, section)
        for name in SECTIONS[section].__dataclass_fields__:
            value = getattr(values, name)
            full = f'{section}.{name}'
            if isinstance(value, tuple):
                kind = (Parameter.Type.STRING_ARRAY if value and isinstance(value[0], str)
                        else Parameter.Type.DOUBLE_ARRAY)
                out.append(Parameter(full, kind, list(value)))
            else:
                out.append(Parameter(full, value=value))
    return out


def config_yaml(config):
    """The Config as a ROS 2 parameters file (floats exact), for a recording's metadata."""
    return yaml.safe_dump({'/**': {'ros__parameters': config.to_dict()}}, sort_keys=False)


class Capture:
    """Serialized messages of one trial as they arrive (the node's threads append)."""

    def __init__(self):
        self.states, self.commands, self.clock, self.diagnostics = [], [], [], []
        self.done = threading.Event()
        self.end = None  # the plant's end-of-trial DiagnosticStatus
        self.run_id = None


class SupervisorNode(Node):
    """Runs the DLCC study over the plant and controller nodes."""

    def __init__(self):
        super().__init__('dlcc')
        self.get_logger().info(f'{DISCOVERY_RANGE}={os.environ.get(DISCOVERY_RANGE, "")}')
        self._defaults = load_defaults(self)
        declare_config_parameters(self, tuple(SECTIONS), self._defaults)
        self.declare_parameter('out', '', ParameterDescriptor(
            description='folder of summary.json and the report; empty: results/<study.name>'))
        self.declare_parameter('bags', 'bags', ParameterDescriptor(
            description='folder of the recordings: <bags>/<study.name>/<trial>/'))
        self.declare_parameter('plant', 'plant', ParameterDescriptor(
            description='name of the plant node'))
        self.declare_parameter('controller', 'controller', ParameterDescriptor(
            description='name of the controller node'))
        self.declare_parameter('trial_timeout', 120.0, ParameterDescriptor(
            description='wall time one trial may take [s]'))
        self.declare_parameter('progress', True, ParameterDescriptor(
            description='show a progress bar of the trials'))
        self._capture = None
        self._loop = SubscriptionLoop(self)
        for topic, kind, callback in (
                ('/joint_states', JointState, self._on_state),
                (COMMAND_TOPIC, Float64MultiArray, self._on_command),
                ('/clock', ClockMsg, self._on_clock)):
            self._loop.subscribe(kind, topic, callback, RELIABLE, raw=True)
        self.create_subscription(
            DiagnosticArray, '/diagnostics', self._on_diagnostics, RELIABLE, raw=True)
        plant = self.get_parameter('plant').value
        controller = self.get_parameter('controller').value
        self._plant_params = self.create_client(
            SetParametersAtomically, f'/{plant}/set_parameters_atomically')
        self._controller_params = self.create_client(
            SetParametersAtomically, f'/{controller}/set_parameters_atomically')
        self._plant_reset = self.create_client(Trigger, f'/{plant}/reset')
        self._plant_start = self.create_client(Trigger, f'/{plant}/start')
        self._plant_stop = self.create_client(Trigger, f'/{plant}/stop')
        self._controller_reset = self.create_client(Trigger, f'/{controller}/reset')
        self._last = None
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
        for status in deserialize_message(raw, DiagnosticArray).status:
            values = {kv.key: kv.value for kv in status.values}
            if status.name == 'fjr/plant' and values.get('run') == repr(capture.run_id):
                capture.diagnostics.append(raw)
                capture.end = (status, values)
                capture.done.set()

    # Calls (main thread) -------------------------------------------------------------------

    def _wait(self, future, what, timeout=10.0):
        done = threading.Event()
        future.add_done_callback(lambda _: done.set())
        if not done.wait(timeout):
            raise TrialError(f'{what}: no answer within {timeout:g} s')
        return future.result()

    def _trigger(self, client, what):
        response = self._wait(client.call_async(Trigger.Request()), what)
        if not response.success:
            raise TrialError(f'{what} refused: {response.message}')
        return response.message

    def _set(self, client, parameters, what):
        request = SetParametersAtomically.Request(
            parameters=[p.to_parameter_msg() for p in parameters])
        result = self._wait(client.call_async(request), what).result
        if not result.successful:
            raise TrialError(f'{what} refused: {result.reason}')

    def wait_for_nodes(self, timeout=30.0):
        """Block until the plant's and controller's services and topics are matched."""
        deadline = time.monotonic() + timeout
        clients = (self._plant_params, self._controller_params, self._plant_reset,
                   self._plant_start, self._plant_stop, self._controller_reset)
        while time.monotonic() < deadline:
            ready = all(c.service_is_ready() for c in clients)
            ready = ready and self.count_subscribers('/joint_states') >= 2
            ready = ready and self.count_subscribers(COMMAND_TOPIC) >= 2
            ready = ready and self.count_publishers(COMMAND_TOPIC) >= 1
            if ready:
                time.sleep(0.5)  # let DDS finish matching the endpoints it has discovered
                return
            time.sleep(0.05)
        raise TrialError(f'the plant and controller nodes did not appear within {timeout:g} s')

    # One trial -----------------------------------------------------------------------------

    def run_trial(self, config, payload):
        """The trial of `config.controller` at `payload` [kg], run over the ROS nodes."""
        setup = setup_trial(config, payload)
        self._set(self._plant_params, [
            *section_parameters(config, PLANT_SECTIONS), Parameter('payload', value=payload),
            Parameter('initial_state', Parameter.Type.DOUBLE_ARRAY, list(setup.x0)),
            Parameter('mode', value='lockstep')], 'plant parameters')
        self._set(self._controller_params, [
            *section_parameters(config, CONTROLLER_SECTIONS),
            Parameter('payload', value=payload)], 'controller parameters')
        self._trigger(self._controller_reset, 'controller reset')
        self._trigger(self._plant_reset, 'plant reset')
        capture = Capture()
        self._capture = capture
        try:
            message = self._trigger(self._plant_start, 'plant start')
            capture.run_id = int(message.split()[-1])
            timeout = self.get_parameter('trial_timeout').value
            if not capture.done.wait(timeout):
                self._trigger(self._plant_stop, 'plant stop')
                capture.done.wait(5.0)
            status, values = capture.end if capture.end else (None, {})
            steps = int(values.get('steps', len(capture.states) - 1))
            finished = status is not None and status.level == StatusMsg.OK
            self._wait_for_messages(capture, steps + 1, steps + 1 if finished else steps,
                                    steps * setup.period_ns)
        finally:
            self._capture = None
        indices = None
        states = []
        for raw in capture.states[:steps + 1]:
            _, names, position, velocity, _ = decode_joint_state(raw)
            indices = indices or joint_indices(names)
            states.append(state_from_joints(indices, position, velocity))
        # A trial that ended early has no command at its last state (as in the pure loop), even
        # if the controller's answer to it arrived: the plant never applied it.
        answered = len(states) if finished else max(len(states) - 1, 0)
        commands = [decode_float64_multi_array(raw) for raw in capture.commands[:answered]]
        reason = '' if finished else (status.message if status else 'the plant did not report')
        commands += [(math.nan, math.nan)] * (len(states) - len(commands))
        trial = evaluate_samples(setup, states, commands, reason)
        self._last = (setup, capture, trial, answered)
        return trial

    def _wait_for_messages(self, capture, states, commands, end_ns, timeout=5.0):
        """Until `states` states, `commands` commands and the /clock of `end_ns` have arrived."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if (len(capture.states) >= states and len(capture.commands) >= commands
                    and capture.clock and decode_clock(capture.clock[-1]) == end_ns):
                return
            time.sleep(0.001)
        raise TrialError(
            f'the recording is incomplete: {len(capture.states)}/{states} states, '
            f'{len(capture.commands)}/{commands} commands and the /clock at the end '
            f'({end_ns} ns) arrived')

    # Recording -----------------------------------------------------------------------------

    def record(self, record):
        """Write the last trial's rosbag2 recording, its verdict and reproduction metadata."""
        setup, capture, trial, answered = self._last
        config = setup.config
        bags = Path(self.get_parameter('bags').value) / config.study.name
        name = f'{trial.method}_{record.index:03d}_{record.payload:.6f}kg'
        v = record.verdict
        period = setup.period_ns
        custom = {
            'fjr_version': __version__, 'study': config.study.name, 'method': trial.method,
            'trial_index': str(record.index), 'purpose': record.purpose,
            'payload_kg': repr(record.payload), 'model_payload_kg': repr(setup.model_payload),
            'gains': json.dumps(list(setup.gains)),
            'initial_state': json.dumps([float(x) for x in setup.x0]),
            'period_ns': str(period), 'steps': str(setup.steps),
            'config': config_yaml(config),
            'rerun': (f'python -m fjr_controller.trial --config <config as a file> --method '
                      f'{trial.method} --payload {record.payload!r}'),
        }
        verdict = {
            'passed': str(v.passed).lower(), 'binding': v.binding.name,
            'max_utilization': repr(v.actuator.worst), 'utilization_joint': str(v.actuator.joint),
            'utilization_time_s': repr(v.actuator.time_s),
            'max_tip_error_m': repr(v.accuracy.worst), 'tip_error_time_s': repr(v.accuracy.time_s),
            'diverged': str(v.diverged).lower(), 'reason': v.reason,
        }
        end_ns = (len(trial.t) - 1) * period
        with BagWriter(bags / name, custom) as bag:
            for topic, kind in TOPICS.items():
                bag.add_topic(topic, kind, QOS)
            for k, raw in enumerate(capture.states):
                bag.write('/joint_states', raw, k * period)
            for raw in capture.clock:
                bag.write('/clock', raw, decode_clock(raw))
            for k, raw in enumerate(capture.commands[:answered]):  # those the plant applied
                bag.write(COMMAND_TOPIC, raw, k * period)
            for k in range(len(trial.t)):
                ns = k * period
                bag.write('/fjr/tip',
                          encode_point_stamped(ns, *trial.tip[k], 0.0, 'base_link'), ns)
                bag.write('/fjr/tip_desired',
                          encode_point_stamped(ns, *trial.tip_d[k], 0.0, 'base_link'), ns)
            for raw in capture.diagnostics:
                bag.write('/diagnostics', raw, end_ns)
            status = DiagnosticStatus(
                OK if v.passed else ERROR, 'fjr/dlcc: trial verdict',
                'pass' if v.passed else f'fail: {v.binding.name}', 'fjr_dlcc',
                tuple(verdict.items()))
            bag.write('/diagnostics', encode_diagnostic_array(end_ns, [status]), end_ns)
            bag.update_custom_data(verdict)
        record.recording = str(bags / name)

    # The study -----------------------------------------------------------------------------

    def run_study(self):
        """The whole study; returns the summary dict."""
        sections = config_sections_from_parameters(self, tuple(SECTIONS), self._defaults)
        config = replace(self._defaults, **sections)
        out = self.get_parameter('out').value or f'results/{config.study.name}'
        self.wait_for_nodes()
        self.get_logger().info(f'study {config.study.name}: {", ".join(config.study.methods)}')
        summary = run_and_report(config, out, runner=self.run_trial, on_trial=self.record,
                                 show_progress=self.get_parameter('progress').value)
        print_table(summary)
        bags = Path(self.get_parameter('bags').value) / config.study.name
        print(f'recordings: {bags}/   report: {Path(out) / "report.md"}')
        return summary


def main(args=None):
    """`ros2 run fjr dlcc`: run the study over the plant and controller nodes, then exit."""
    ensure_localhost_discovery()
    rclpy.init(args=args)
    try:
        node = SupervisorNode()
    except (ConfigError, PathError, InvalidParameterTypeException,
            InvalidParameterValueException) as error:
        rclpy.logging.get_logger('dlcc').fatal(f'bad configuration: {error}')
        rclpy.try_shutdown()
        sys.exit(2)
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    spinner = threading.Thread(target=executor.spin, name='dlcc-executor')
    spinner.start()
    code = 0
    try:
        node.run_study()
    except KeyboardInterrupt:
        code = 130
    except (TrialError, ConfigError, PathError, OSError) as error:
        node.get_logger().error(str(error))
        code = 1
    finally:
        executor.shutdown()
        spinner.join()
        node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == '__main__':
    main()
