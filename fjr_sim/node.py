"""The plant node (`ros2 run fjr plant`) and the ROS parameter plumbing the fjr nodes share.

Publishes `/joint_states` (sensor_msgs/JointState: joint1, joint2, joint1_rotor, joint2_rotor;
link effort = spring torque, rotor effort = applied motor torque), `/clock` (sim time) and, when
a trial ends, `/diagnostics`; takes `[tau1, tau2]` [N·m] from `/effort_controller/commands`.

Lockstep (default): `~/start` publishes the state at t = 0; each valid command answering the last
state is held, clipped to the motor band, over one control period and the next state published,
until the path's last sample has been answered or the state runs away. Free-running (demos): a
wall-clock timer steps the plant holding the last command. Parameter changes take effect at
`~/reset`.
"""

from dataclasses import asdict, fields
import math
import os
import sys

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, Header
from std_srvs.srv import Trigger

from fjr_sim.clock import sample_count
from fjr_sim.params import (
    SECTIONS,
    ConfigError,
    build_section,
    default_config_path,
    field_description,
    load_config,
)
from fjr_sim.path import DesiredPath, PathError
from fjr_sim.plant import Plant, divergence_reason
from fjr_sim.state import JOINT_NAMES, State

DISCOVERY_RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
COMMAND_TOPIC = '/effort_controller/commands'
# Deep enough for a whole trial: a recorder that falls behind catches up instead of losing data.
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
LARGEST = sys.float_info.max

_PARAMETER_TYPES = {
    'float': ParameterType.PARAMETER_DOUBLE, 'int': ParameterType.PARAMETER_INTEGER,
    'str': ParameterType.PARAMETER_STRING, 'bool': ParameterType.PARAMETER_BOOL,
    'float_list': ParameterType.PARAMETER_DOUBLE_ARRAY,
    'str_list': ParameterType.PARAMETER_STRING_ARRAY,
}


def descriptor_of(f, name):
    """ParameterDescriptor of a params.py field: type, description with unit, and range."""
    meta = f.metadata
    d = ParameterDescriptor(name=name, type=_PARAMETER_TYPES[meta['kind']],
                            description=field_description(f))
    if meta['kind'] == 'float':
        lo, hi = meta['range'][:2]
        d.floating_point_range = [FloatingPointRange(
            from_value=max(lo, -LARGEST), to_value=min(hi, LARGEST), step=0.0)]
    elif meta['kind'] == 'int':
        lo, hi = meta['range'][:2]
        d.integer_range = [IntegerRange(from_value=int(lo), to_value=int(hi), step=1)]
    return d


def declare_config_parameters(node, sections, defaults):
    """Declare `section.field` parameters of the given Config sections, defaults from `defaults`.

    The node's `--params-file` overrides them; an empty list default is declared by type only.
    """
    for section in sections:
        values = getattr(defaults, section)
        for f in fields(SECTIONS[section]):
            name = f'{section}.{f.name}'
            value = getattr(values, f.name)
            if isinstance(value, tuple):
                value = list(value)
            d = descriptor_of(f, name)
            node.declare_parameter(name, value if value != [] else Parameter.Type(d.type), d)


def parameter_value(node, name, pending=None):
    """A parameter's value (a pending change first); () for an unset typed list."""
    if pending and name in pending:
        parameter = pending[name]
    else:
        try:
            parameter = node.get_parameter(name)
        except ParameterUninitializedException:
            return ()
    value = parameter.value
    if parameter.type_ == Parameter.Type.NOT_SET:
        return ()
    if isinstance(value, (list, tuple)) or hasattr(value, 'tolist'):
        return tuple(value.tolist() if hasattr(value, 'tolist') else value)
    return value


def config_sections_from_parameters(node, sections, defaults, changes=()):
    """The Config sections built from the node's parameters with `changes` applied (validated)."""
    pending = {p.name: p for p in changes}
    built = {}
    for section in sections:
        values = asdict(getattr(defaults, section))
        for f in fields(SECTIONS[section]):
            values[f.name] = parameter_value(node, f'{section}.{f.name}', pending)
        built[section] = build_section(section, values)
    return built


def load_defaults(node):
    """The packaged default Config (share/fjr/config/paper.yaml), which parameters override."""
    path = default_config_path()
    node.get_logger().debug(f'defaults from {path}')
    return load_config(path)


def ensure_localhost_discovery():
    """Keep DDS on this host unless the user chose otherwise; call before rclpy.init."""
    os.environ.setdefault(DISCOVERY_RANGE, 'LOCALHOST')
    return os.environ[DISCOVERY_RANGE]


def stamp_of(ns):
    """builtin_interfaces/Time of an integer nanosecond count."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def run(node_class, args=None):
    """The standard main of an fjr node: init, spin until Ctrl-C or shutdown, clean up."""
    ensure_localhost_discovery()
    rclpy.init(args=args)
    node = None
    code = 0
    try:
        node = node_class()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ConfigError, PathError, InvalidParameterTypeException,
            InvalidParameterValueException) as error:
        rclpy.logging.get_logger(node_class.__name__).fatal(f'bad configuration: {error}')
        code = 2
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)


class PlantNode(Node):
    """The simulated arm over ROS: state out, effort commands in, sim time owned here."""

    SECTIONS = ('robot', 'motor', 'path', 'controller', 'plant')

    def __init__(self):
        super().__init__('plant')
        self.get_logger().info(
            f'{DISCOVERY_RANGE}={os.environ.get(DISCOVERY_RANGE, "")}')
        if self.get_parameter('use_sim_time').value:
            # The plant is the clock: following its own /clock would only add a callback per step.
            self.set_parameters([Parameter('use_sim_time', value=False)])
            self.get_logger().info('use_sim_time ignored: the plant publishes /clock')
        self._defaults = load_defaults(self)
        declare_config_parameters(self, self.SECTIONS, self._defaults)
        self.declare_parameter('payload', 0.0, ParameterDescriptor(
            description='true payload at the tip [kg], range [0, inf)',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=LARGEST)]))
        self.declare_parameter('initial_state', Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY,
            description='initial state q1,q2,th1,th2 [rad], dq1,dq2,dth1,dth2 [rad/s]; empty: '
                        'the path start at rest with unloaded springs'))
        self.declare_parameter('mode', 'lockstep', ParameterDescriptor(
            description='lockstep (steps when the command answering the last state arrives) '
                        'or free_running (wall-clock timer, demos only)'))
        self.declare_parameter('command_timeout', 10.0, ParameterDescriptor(
            description='lockstep: wall time without a valid command that ends a trial [s], '
                        'range (0, inf)',
            floating_point_range=[FloatingPointRange(from_value=1e-3, to_value=LARGEST)]))
        self.add_on_set_parameters_callback(self._check_parameters)
        self._state_pub = self.create_publisher(JointState, '/joint_states', RELIABLE)
        self._clock_pub = self.create_publisher(ClockMsg, '/clock', RELIABLE)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        self.create_subscription(Float64MultiArray, COMMAND_TOPIC, self._on_command, RELIABLE)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(Trigger, '~/start', self._on_start)
        self.create_service(Trigger, '~/stop', self._on_stop)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._watchdog = self.create_timer(0.2, self._check_timeout, clock=steady)
        self._steady = steady
        self._step_timer = None
        self._run_id = 0
        self._running = False
        self._rejected = 0
        self._message = JointState(name=list(JOINT_NAMES))
        self._reset()
        self.get_logger().info(
            f'plant ready: payload {self._payload:g} kg, {self._mode}, period '
            f'{self._period_ns} ns, {self._steps_total} steps per trial')

    # Parameters --------------------------------------------------------------------------

    def _check_parameters(self, parameters):
        try:
            self._settings(parameters)
        except (ConfigError, PathError, ValueError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    def _settings(self, changes=()):
        """Validated settings from the parameters with `changes` applied."""
        sections = config_sections_from_parameters(self, self.SECTIONS, self._defaults, changes)
        pending = {p.name: p for p in changes}

        def value(name):
            return parameter_value(self, name, pending)

        mode = value('mode')
        if mode not in ('lockstep', 'free_running'):
            raise ConfigError(f"mode = {mode!r} is not one of 'lockstep', 'free_running'")
        initial = value('initial_state')
        if initial and (len(initial) != len(State._fields)
                        or not all(math.isfinite(v) for v in initial)):
            raise ConfigError(
                f'initial_state needs {len(State._fields)} finite values '
                f'({",".join(State._fields)}), got {list(initial)}')
        if not initial:
            path = DesiredPath(sections['path'], sections['robot'])
            q, dq = path.reference(0.0)[:2]
            initial = (*q, *q, *dq, *dq)
        return sections, float(value('payload')), State(*initial), mode, value('command_timeout')

    # Services ------------------------------------------------------------------------------

    def _reset(self):
        sections, payload, x0, mode, timeout = self._settings()
        self._stop_timer()
        self._running = False
        self._payload, self._mode, self._timeout = payload, mode, timeout
        self._period_ns = sections['controller'].period_ns
        self._steps_total = sample_count(sections['path'].duration, self._period_ns)
        self._plant = Plant(sections['robot'], sections['motor'], sections['plant'], payload,
                            self._period_ns, x0)
        self._applied = (0.0, 0.0)
        self._rejected = 0

    def _on_reset(self, request, response):
        try:
            self._reset()
        except (ConfigError, PathError) as error:
            response.success, response.message = False, str(error)
            return response
        response.success, response.message = True, f'reset: payload {self._payload:g} kg'
        return response

    def _on_start(self, request, response):
        if self._running:
            response.success, response.message = False, 'a trial is already running'
            return response
        self._run_id += 1
        self._running = True
        self._last_progress = self._steady.now()
        response.success, response.message = True, f'run {self._run_id}'
        if self._mode == 'free_running':
            self._command = (0.0, 0.0)
            self._step_timer = self.create_timer(self._period_ns / 1e9, self._on_tick,
                                            clock=self._steady)
        self._publish_state()
        detail = self._plant.runaway()
        if detail:
            self._finish(divergence_reason(0.0, detail), DiagnosticStatus.ERROR)
        return response

    def _on_stop(self, request, response):
        was_running = self._running
        if was_running:
            self._finish('stopped by ~/stop', DiagnosticStatus.WARN)
        response.success = True
        response.message = 'stopped' if was_running else 'no trial was running'
        return response

    # Stepping ------------------------------------------------------------------------------

    def _on_command(self, msg):
        data = msg.data
        if len(data) != 2 or not (math.isfinite(data[0]) and math.isfinite(data[1])):
            self._rejected += 1
            self.get_logger().warning(
                f'rejected command {list(data)} on {COMMAND_TOPIC}: expected 2 finite torques '
                '[tau1, tau2] N·m', throttle_duration_sec=1.0)
            return
        if not self._running:
            return
        if self._mode == 'free_running':
            self._command = (data[0], data[1])
            return
        self._last_progress = self._steady.now()
        if self._plant.steps >= self._steps_total:
            self._finish('trial finished', DiagnosticStatus.OK)
            return
        self._step(data[0], data[1])

    def _on_tick(self):
        self._step(*self._command)

    def _step(self, tau1, tau2):
        """One control period under the commanded torques, the next state out, runaway check."""
        self._applied = self._plant.step(tau1, tau2)
        self._publish_state()
        detail = self._plant.runaway()
        if detail:
            self._finish(divergence_reason(self._plant.steps * self._period_ns / 1e9, detail),
                         DiagnosticStatus.ERROR)

    def _check_timeout(self):
        if not self._running or self._mode != 'lockstep':
            return
        waited = (self._steady.now() - self._last_progress).nanoseconds / 1e9
        if waited > self._timeout:
            self._finish(f'no valid command answered step {self._plant.steps} within '
                         f'{self._timeout:g} s', DiagnosticStatus.ERROR)

    def _publish_state(self):
        s = self._plant.state
        stamp = stamp_of(self._plant.steps * self._period_ns)
        m = self._message
        m.header.stamp = stamp
        m.position = [s.q1, s.q2, s.th1, s.th2]
        m.velocity = [s.dq1, s.dq2, s.dth1, s.dth2]
        K = self._plant.model.K
        m.effort = [K * (s.th1 - s.q1), K * (s.th2 - s.q2), *self._applied]
        self._state_pub.publish(m)  # first: the controller answers it while /clock goes out
        self._clock_pub.publish(ClockMsg(clock=stamp))

    def _finish(self, message, level):
        self._running = False
        self._stop_timer()
        stamp = stamp_of(self._plant.steps * self._period_ns)
        values = {'run': self._run_id, 'steps': self._plant.steps,
                  'sim_time_s': self._plant.steps * self._period_ns / 1e9,
                  'rejected_commands': self._rejected, 'payload_kg': self._payload}
        status = DiagnosticStatus(
            level=level, name='fjr/plant', message=message, hardware_id='fjr_sim',
            values=[KeyValue(key=k, value=repr(v)) for k, v in values.items()])
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=stamp), status=[status]))
        log = self.get_logger().info if level == DiagnosticStatus.OK else self.get_logger().warning
        log(f'run {self._run_id}: {message} after {self._plant.steps} steps')

    def _stop_timer(self):
        if self._step_timer is not None:
            self.destroy_timer(self._step_timer)
            self._step_timer = None


def main(args=None):
    """`ros2 run fjr plant`."""
    run(PlantNode, args)


if __name__ == '__main__':
    main()
