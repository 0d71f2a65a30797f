"""The plant node (`ros2 run fjr plant`) and the ROS parameter plumbing the fjr nodes share.

Publishes `/joint_states` (sensor_msgs/JointState: joint1, joint2, joint1_rotor, joint2_rotor;
link effort = spring torque, rotor effort = applied motor torque) as the sensors give it
(`sensing.*`: delayed, noisy, quantized), the true state on `/fjr/true_joint_states` (unless the
sensing is exact: then /joint_states is the true state), `/clock`
(sim time, every `clock_steps` control periods and at a trial's last state) and, when a trial
ends, `/diagnostics`; takes `[tau1, tau2]` [N·m] from `/effort_controller/commands`. The arm it
simulates is `robot.*` with `plant_error.*` applied (fjr_sim.truth).

Lockstep (default): `~/start` publishes the state at t = 0; each valid command answering the last
state is held, clipped to the motor band, over one control period and the next state published,
until the path's last sample has been answered or the state runs away. Free-running (demos): a
wall-clock timer steps the plant holding the last command. Parameter changes take effect at
`~/reset`. With `command_source` set (the supervisor sets the controller's tag), a command of any
other tag is never integrated: it is counted and its publishers named in `/diagnostics`.
"""

from dataclasses import asdict, fields
import math
import os
import signal
import sys
import threading
import time
import traceback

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
from rclpy.callback_groups import CallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import (
    InvalidParameterTypeException,
    InvalidParameterValueException,
    ParameterUninitializedException,
)
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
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
from fjr_sim.topics import COMMAND_TOPIC, STATE_TOPIC, TRUE_STATE_TOPIC
from fjr_sim.truth import true_robot

DISCOVERY_RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
# /clock every 10 control periods (100 Hz of sim time at 1 kHz), as simulators throttle it
# (gazebo_ros: 10 Hz): a use_sim_time node's executor then wakes for a tenth of the steps.
CLOCK_STEPS_DEFAULT = 10
# Deep enough for a whole trial: a recorder that falls behind catches up instead of losing data.
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
LARGEST = sys.float_info.max
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'  # rmw's name of a node not yet discovered
UNNAMED = 'a node not named yet'
SPIN_POLL_S = 0.25  # longest wait of a node's executor before it looks at its context [s]
LOOKUP_S = 0.5  # least wall time between two graph lookups of foreign publishers [s]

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


def as_declared_type(parameter, declared):
    """`parameter` with an integer (array) value as doubles if `declared` is a double (array) type.

    A params file's `m1: 1` or `poles: [-10]` is typed integer by rclpy; fjr_sim.params takes
    such values as floats for the pure tools, and so do the nodes. Other parameters unchanged.
    """
    if declared == ParameterType.PARAMETER_DOUBLE and parameter.type_ == Parameter.Type.INTEGER:
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
    if (declared == ParameterType.PARAMETER_DOUBLE_ARRAY
            and parameter.type_ == Parameter.Type.INTEGER_ARRAY):
        return Parameter(parameter.name, Parameter.Type.DOUBLE_ARRAY,
                         [float(v) for v in parameter.value])
    return parameter


def declare(node, name, default, descriptor):
    """node.declare_parameter, taking an integer override of a double parameter as a double.

    The overrides (params file, `-p`) are rclpy's `Node._parameter_overrides` (rclpy pinned in
    requirements.txt; test_nodes checks an integer params file), the only place they are seen
    before declare_parameter refuses their type.
    """
    declared = (descriptor.type if descriptor.type != ParameterType.PARAMETER_NOT_SET
                else default.value if isinstance(default, Parameter.Type)
                else Parameter.Type.from_parameter_value(default).value)
    override = node._parameter_overrides.get(name)
    if override is not None:
        node._parameter_overrides[name] = as_declared_type(override, declared)
    return node.declare_parameter(name, default, descriptor)


def accept_integers_for_doubles(node):
    """Set-parameters requests (services, `ros2 param set`) get as_declared_type too."""

    def convert(parameters):
        return [as_declared_type(p, node.describe_parameter(p.name).type)
                if node.has_parameter(p.name) else p for p in parameters]

    node.add_pre_set_parameters_callback(convert)


def declare_config_parameters(node, sections, defaults):
    """Declare `section.field` parameters of the given Config sections, defaults from `defaults`.

    The node's `--params-file` overrides them (integers where floats are expected taken as
    floats); an empty list default is declared by type only.
    """
    for section in sections:
        values = getattr(defaults, section)
        for f in fields(SECTIONS[section]):
            name = f'{section}.{f.name}'
            value = getattr(values, f.name)
            if isinstance(value, tuple):
                value = list(value)
            d = descriptor_of(f, name)
            declare(node, name, value if value != [] else Parameter.Type(d.type), d)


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


def refusing_invalid(build):
    """A set-parameters callback that refuses the changes `build(changes)` rejects, with why."""

    def check(parameters):
        try:
            build(parameters)
        except (ConfigError, PathError, ValueError) as error:
            return SetParametersResult(successful=False, reason=str(error))
        return SetParametersResult(successful=True)

    return check


def load_defaults(node):
    """The packaged default Config (share/fjr/config/paper.yaml), which parameters override."""
    path = default_config_path()
    node.get_logger().debug(f'defaults from {path}')
    return load_config(path)


def ensure_localhost_discovery():
    """Keep DDS on this host unless the user chose otherwise; call before rclpy.init."""
    os.environ.setdefault(DISCOVERY_RANGE, 'LOCALHOST')
    return os.environ[DISCOVERY_RANGE]


class _LoopOnly(CallbackGroup):
    """Entities no executor runs: their SubscriptionLoop takes their messages."""

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        return False

    def ending_execution(self, entity):
        pass


class SubscriptionLoop:
    """A node's per-step subscriptions, served on their own thread instead of by the executor.

    rclpy's executor rebuilds its wait set from every entity of the node (a dozen parameter and
    trigger services) and schedules each callback as a task: about half of each node's CPU per
    lockstep step here (bench/ros_speed.py, the plant: 0.50 ms per step through the executor,
    0.28 ms with this loop). This thread waits on the per-step subscriptions alone, with rclpy's
    own WaitSet binding as rclpy.wait_for_message does (rclpy pinned in requirements.txt), and
    runs their callbacks under `lock`; the node's executor callbacks take `lock` too, so no two
    callbacks of the node run at once. Stop it before the node is destroyed.
    """

    POLL_NS = 100_000_000  # longest wait before looking whether to stop [ns]

    def __init__(self, node):
        self.lock = threading.Lock()
        self._node = node
        self._group = _LoopOnly()
        self._entries = []
        self._stopping = threading.Event()
        self._thread = None

    def subscribe(self, kind, topic, callback, qos, raw=False):
        """Subscribe `callback` to `topic`; call before start()."""
        subscription = self._node.create_subscription(
            kind, topic, callback, qos, callback_group=self._group, raw=raw)
        self._entries.append((subscription, callback))

    def start(self):
        """Serve the subscriptions from now on."""
        self._thread = threading.Thread(
            target=self._serve, name=f'{self._node.get_name()}-subscriptions', daemon=True)
        self._thread.start()

    def stop(self):
        """Stop serving; returns once no callback runs any more."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def _serve(self):
        context = self._node.context
        entries = [(s.handle, s.handle.pointer, s.msg_type, s.raw, s.topic_name, callback)
                   for s, callback in self._entries]
        wait_set = _rclpy.WaitSet(len(entries), 0, 0, 0, 0, 0, context.handle)
        while not self._stopping.is_set() and context.ok():
            try:
                wait_set.clear_entities()
                for handle, *_ in entries:
                    wait_set.add_subscription(handle)
                wait_set.wait(self.POLL_NS)
            except Exception:  # the context was shut down meanwhile (Ctrl-C)
                if context.ok():
                    raise
                return
            ready = wait_set.get_ready_entities('subscription')
            for handle, pointer, msg_type, raw, topic, callback in entries:
                if pointer not in ready:
                    continue
                taken = handle.take_message(msg_type, raw)
                if taken is None:
                    continue
                with self.lock:
                    try:
                        callback(taken[0])
                    except Exception:  # keep serving the other messages; say why
                        if not context.ok():
                            return  # it failed because the context was shut down (a signal)
                        self._node.get_logger().error(
                            f'{topic} callback failed:\n{traceback.format_exc()}')


def publisher_names(node, topic):
    """Fully qualified names of the nodes publishing on `topic`, once per publisher, sorted.

    A publisher whose node the graph does not name yet (rmw's _NODE_NAME_UNKNOWN_: its
    endpoint is discovered before its node, for up to seconds) is UNNAMED.
    """
    return sorted(UNNAMED if e.node_name == UNKNOWN_NODE
                  else fully_qualified(e.node_namespace, e.node_name)
                  for e in node.get_publishers_info_by_topic(topic))


def fully_qualified(namespace, name):
    """'/ns/name' of a node's namespace and name."""
    return f'{namespace.rstrip("/")}/{name}'


def stamp_of(ns):
    """builtin_interfaces/Time of an integer nanosecond count."""
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def run(node_class, args=None):
    """The standard main of an fjr node: init, spin until Ctrl-C or shutdown, clean up.

    On SIGINT and SIGTERM rclpy's own handler shuts the context down. Python's KeyboardInterrupt
    is not raised on top (it can land anywhere, e.g. in a __del__ that swallows it with a
    traceback). The executor waits at most SPIN_POLL_S at a time: rclpy's handler can shut the
    context down between two waits of rclpy.spin, whose next wait then never returns (seen
    here about once in 20 stops); and one that meets the context already shut down (rclpy
    raises RCLError then) ends as quietly.
    """
    ensure_localhost_discovery()
    signal.signal(signal.SIGINT, lambda signum, frame: None)  # rclpy chains to it after its own
    rclpy.init(args=args)
    node = None
    executor = SingleThreadedExecutor()
    code = 0
    try:
        node = node_class()
        executor.add_node(node)
        while rclpy.ok():
            executor.spin_once(timeout_sec=SPIN_POLL_S)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except _rclpy.RCLError:
        if rclpy.ok():
            raise
    except (ConfigError, PathError, InvalidParameterTypeException,
            InvalidParameterValueException) as error:
        rclpy.logging.get_logger(node_class.__name__).fatal(f'bad configuration: {error}')
        code = 2
    finally:
        executor.shutdown()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    if code:
        sys.exit(code)


class PlantNode(Node):
    """The simulated arm over ROS: state out, effort commands in, sim time owned here."""

    SECTIONS = ('robot', 'motor', 'path', 'controller', 'plant', 'plant_error', 'sensing')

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
        declare(self, 'payload', 0.0, ParameterDescriptor(
            description='true payload at the tip [kg], range [0, inf)',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=LARGEST)]))
        declare(self, 'initial_state', Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY,
            description='initial state q1,q2,th1,th2 [rad], dq1,dq2,dth1,dth2 [rad/s]; empty: '
                        'the path start at rest with unloaded springs'))
        declare(self, 'mode', 'lockstep', ParameterDescriptor(
            description='lockstep (steps when the command answering the last state arrives) '
                        'or free_running (wall-clock timer, demos only)'))
        declare(self, 'command_timeout', 10.0, ParameterDescriptor(
            description='lockstep: wall time without a valid command that ends a trial [s], '
                        'range (0, inf)',
            floating_point_range=[FloatingPointRange(from_value=1e-3, to_value=LARGEST)]))
        declare(self, 'clock_steps', CLOCK_STEPS_DEFAULT, ParameterDescriptor(
            description='publish /clock every this many control periods, and at the last state '
                        'of a trial (1: every step), range [1, 1000000]',
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)]))
        declare(self, 'command_source', '', ParameterDescriptor(
            description='tag (layout.dim[0].label) of the only commands a trial integrates, '
                        "the controller's <node name>#<instance>; a command from any other "
                        'publisher is counted and named in /diagnostics; empty: accept any'))
        accept_integers_for_doubles(self)
        self.add_on_set_parameters_callback(refusing_invalid(self._settings))
        self._state_pub = self.create_publisher(JointState, STATE_TOPIC, RELIABLE)
        self._true_pub = self.create_publisher(JointState, TRUE_STATE_TOPIC, RELIABLE)
        self._clock_pub = self.create_publisher(ClockMsg, '/clock', RELIABLE)
        self._diag_pub = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        self._loop = SubscriptionLoop(self)
        self._loop.subscribe(Float64MultiArray, COMMAND_TOPIC, self._on_command, RELIABLE)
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
        self._true_message = JointState(name=list(JOINT_NAMES))
        self._reset()
        self._loop.start()
        self.get_logger().info(
            f'plant ready: payload {self._payload:g} kg, {self._mode}, period '
            f'{self._period_ns} ns, {self._steps_total} steps per trial')

    def destroy_node(self):
        """Stop the subscription thread, then destroy the node."""
        self._loop.stop()
        super().destroy_node()

    # Parameters --------------------------------------------------------------------------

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
        return (sections, float(value('payload')), State(*initial), mode,
                value('command_timeout'), value('clock_steps'), value('command_source'))

    # Services ------------------------------------------------------------------------------

    def _reset(self):
        sections, payload, x0, mode, timeout, clock_steps, source = self._settings()
        self._stop_timer()
        self._running = False
        self._payload, self._mode, self._timeout = payload, mode, timeout
        self._clock_steps = clock_steps
        self._source = source
        self._foreign = 0  # commands not tagged `source` since the reset
        self._foreign_names = set()
        self._next_lookup = 0.0  # monotonic time of the next graph lookup of their publishers
        self._clock_published_at = None  # step of the last /clock sent
        self._period_ns = sections['controller'].period_ns
        self._steps_total = sample_count(sections['path'].duration, self._period_ns)
        self._plant = Plant(true_robot(sections['robot'], sections['plant_error']),
                            sections['motor'], sections['plant'], payload, self._period_ns, x0,
                            sections['sensing'])
        # Exact sensing: /joint_states is the true state; a second copy would cost each step.
        self._true_pub_on = not sections['sensing'].exact
        self._applied = (0.0, 0.0)
        self._rejected = 0

    def _on_reset(self, request, response):
        try:
            with self._loop.lock:
                self._reset()
        except (ConfigError, PathError) as error:
            response.success, response.message = False, str(error)
            return response
        response.success, response.message = True, f'reset: payload {self._payload:g} kg'
        return response

    def _on_start(self, request, response):
        with self._loop.lock:
            return self._start(response)

    def _start(self, response):
        if self._running:
            response.success, response.message = False, 'a trial is already running'
            return response
        self._run_id += 1
        self._running = True
        self._last_progress = time.monotonic()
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
        with self._loop.lock:
            was_running = self._running
            if was_running:
                self._finish('stopped by ~/stop', DiagnosticStatus.WARN)
        response.success = True
        response.message = 'stopped' if was_running else 'no trial was running'
        return response

    # Stepping ------------------------------------------------------------------------------

    def _on_command(self, msg):
        if self._source and not self._from_source(msg):
            return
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
        self._last_progress = time.monotonic()
        if self._plant.steps >= self._steps_total:
            self._finish('trial finished', DiagnosticStatus.OK)
            return
        self._step(data[0], data[1])

    def _from_source(self, msg):
        """Whether `msg` carries the tag `command_source`; if not, count it and name its sender.

        The message info of rclpy 7.1.6 holds no publisher id, so the senders are named from the
        graph: every publisher on the command topic but the expected controller (looked up at
        most every LOOKUP_S while foreign commands arrive), and the tag's node if it has one.
        """
        dim = msg.layout.dim
        label = dim[0].label if dim else ''
        if label == self._source:
            return True
        self._foreign += 1
        controller = self._source.partition('#')[0]
        if label:
            node = label.partition('#')[0]
            self._foreign_names.add(node if node != controller else f'{node} (another instance)')
        now = time.monotonic()
        if now >= self._next_lookup:
            self._next_lookup = now + LOOKUP_S
            self._foreign_names.update(
                n for n in publisher_names(self, COMMAND_TOPIC) if n not in (controller, UNNAMED))
        self.get_logger().warning(
            f'ignored a command on {COMMAND_TOPIC} not tagged {self._source!r} (tag {label!r}); '
            f'other publishers: {", ".join(sorted(self._foreign_names)) or "none seen"}',
            throttle_duration_sec=1.0)
        return False

    def _on_tick(self):
        with self._loop.lock:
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
        with self._loop.lock:
            if not self._running or self._mode != 'lockstep':
                return
            waited = time.monotonic() - self._last_progress
            if waited > self._timeout:
                self._finish(f'no valid command answered step {self._plant.steps} within '
                             f'{self._timeout:g} s', DiagnosticStatus.ERROR)

    def _publish_state(self):
        """The measured state on /joint_states, the true one (unless the same), /clock if due.

        Both carry the true efforts (spring torque, applied torque): torque is not sensed.
        """
        s = self._plant.state
        stamp = stamp_of(self._plant.steps * self._period_ns)
        K = self._plant.model.K
        effort = [K * (s.th1 - s.q1), K * (s.th2 - s.q2), *self._applied]
        self._state_pub.publish(  # first: the controller answers it at once
            self._filled(self._message, stamp, self._plant.measurement(), effort))
        if self._true_pub_on:
            self._true_pub.publish(self._filled(self._true_message, stamp, s, effort))
        steps = self._plant.steps
        if steps % self._clock_steps == 0 or steps == self._steps_total:
            self._publish_clock()

    @staticmethod
    def _filled(message, stamp, x, effort):
        """`message` (a JointState) holding state `x` and `effort` at `stamp`."""
        message.header.stamp = stamp
        message.position = [x[0], x[1], x[2], x[3]]
        message.velocity = [x[4], x[5], x[6], x[7]]
        message.effort = effort
        return message

    def _publish_clock(self):
        self._clock_pub.publish(ClockMsg(clock=stamp_of(self._plant.steps * self._period_ns)))
        self._clock_published_at = self._plant.steps

    def _finish(self, message, level):
        self._running = False
        self._stop_timer()
        if self._clock_published_at != self._plant.steps:
            self._publish_clock()  # sim time ends at the trial's last state
        stamp = stamp_of(self._plant.steps * self._period_ns)
        values = {'run': self._run_id, 'steps': self._plant.steps,
                  'sim_time_s': self._plant.steps * self._period_ns / 1e9,
                  'rejected_commands': self._rejected, 'payload_kg': self._payload,
                  'command_source': self._source, 'foreign_commands': self._foreign,
                  'foreign_publishers': ', '.join(sorted(self._foreign_names))}
        status = DiagnosticStatus(
            level=level, name='fjr/plant', message=message, hardware_id='fjr_sim',
            values=[KeyValue(key=k, value=v if isinstance(v, str) else repr(v))
                    for k, v in values.items()])
        self._diag_pub.publish(DiagnosticArray(header=Header(stamp=stamp), status=[status]))
        text = f'run {self._run_id}: {message} after {self._plant.steps} steps'
        # One call site per severity: rclpy refuses a call site whose severity changes.
        if level == DiagnosticStatus.OK:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    def _stop_timer(self):
        if self._step_timer is not None:
            self.destroy_timer(self._step_timer)
            self._step_timer = None


def main(args=None):
    """`ros2 run fjr plant`."""
    run(PlantNode, args)


if __name__ == '__main__':
    main()
