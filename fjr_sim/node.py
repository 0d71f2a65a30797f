"""The plant node (`ros2 run fjr plant`): the simulated arm over ROS.

Publishes `/joint_states` (sensor_msgs/JointState: the URDF's actuated joints, then a
`<joint>_rotor` per joint; link effort = spring torque, rotor effort = applied motor torque) as
the sensors give it (`sensing.*`: delayed, noisy, quantized), the true state on
`/fjr/true_joint_states` (unless the sensing is exact: then /joint_states is the true state),
`/clock` (sim time, every `clock_steps` control periods and at a trial's last state), when a
trial ends `/diagnostics`, the URDF on `/robot_description` (std_msgs/String, transient local),
and for RViz and Foxglove (visualization_msgs/MarkerArray, fjr_sim.markers) the desired tip
path on `/fjr/markers/desired_path` (a LINE_STRIP of every control sample in the URDF's base
link, at each reset, transient local), the true tip on `/fjr/markers/tip` (a SPHERE in the base
link, with each /clock) and the payload body on `/fjr/markers/payload` (its centre of mass and
ellipsoid of gyration in the tip frame, at each reset, transient local); takes
`[tau1 … taun]` [N·m] from `/effort_controller/commands`. The arm it simulates is `robot.*`
with `plant_error.*` applied.

Lockstep (default): `~/start` publishes the state at t = 0; each valid command answering the last
state is held, clipped to the motor band, over one control period and the next state published,
until the path's last sample has been answered or the state runs away. `~/start` refuses until
the command subscription and the state publisher have matched endpoints (a state published
before would be lost). Free (`mode: free`, an emulated real arm, fjr_sim.free_run): from each
`~/reset` the arm runs on the wall clock at the control rate, from rest at `rest_pose`, holding
the last command, zero torque after `command_timeout`; it speaks only the ros2_control topics
(/joint_states stamped with its clock, the commands), plus /robot_description, no /clock, and
`payload` is what is mounted; every TIMING_S a `timing` status says how late its states went
out since the current command tag's first command (fjr_sim.free_run's punctuality). Parameter
changes take effect at `~/reset`.

What the plant did is reported as structured statuses on /diagnostics (fjr_sim.protocol): at
each start what it applied, at each end how the trial ended. Nothing but the supervisor's own
calls may change a trial: a parameter change, a `~/reset` or a `~/start` while a trial runs ends
it at once as `interfered` (the change is refused); so does a command not tagged
`command_source` (the controller's tag, set by the supervisor), which is never integrated.
"""

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import Point
import numpy as np
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    ParameterType,
    SetParametersResult,
)
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from visualization_msgs.msg import Marker, MarkerArray

from fjr_ros.cdr import encode_joint_state, encode_marker_array
from fjr_ros.graph import UNNAMED, publisher_names
from fjr_ros.loop import SubscriptionLoop
from fjr_ros.main import log_discovery_range, run
from fjr_ros.parameters import (
    LARGEST,
    accept_integers_for_doubles,
    config_sections_from_parameters,
    declare,
    declare_config,
    parameter_value,
    refusing_invalid,
)
from fjr_ros.qos import LATCHED, RELIABLE
from fjr_ros.stamps import stamp_of
from fjr_ros.status import ERROR, OK, WARN, status_array
from fjr_ros.tf_publisher import TfPublisher
from fjr_sim import protocol
from fjr_sim import robot as robots
from fjr_sim.arm import param_layout
from fjr_sim.arm_thread import ArmThread
from fjr_sim.clock import sample_count
from fjr_sim.free_run import FellBehindError, FreeRun
from fjr_sim.markers import DESIRED_PATH, TIP, payload_markers
from fjr_sim.params import ConfigError
from fjr_sim.path import PathError
from fjr_sim.plant import Plant, divergence_reason
from fjr_sim.realtime import make_realtime
from fjr_sim.reference import desired_path, path_reference
from fjr_sim.state import joint_state_names, state_slices
from fjr_sim.timed_sender import TimedSender
from fjr_sim.topics import (
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    PATH_MARKERS_TOPIC,
    PAYLOAD_MARKERS_TOPIC,
    ROBOT_DESCRIPTION_TOPIC,
    STATE_TOPIC,
    TIP_MARKERS_TOPIC,
    TRUE_STATE_TOPIC,
)

# /clock every 10 control periods (100 Hz of sim time at 1 kHz), as simulators throttle it
# (gazebo_ros: 10 Hz): a use_sim_time node's executor then wakes for a tenth of the steps.
CLOCK_STEPS_DEFAULT = 10
LOOKUP_S = 0.5  # least wall time between two graph lookups of foreign publishers [s]
MODES = ('lockstep', 'free')
TIMING_S = 1.0  # how often the emulated arm reports its punctuality [s]


class PlantNode(Node):
    """The simulated arm over ROS: state out, effort commands in, sim time owned here."""

    SECTIONS = ('robot', 'motor', 'path', 'controller', 'plant', 'plant_error', 'sensing')

    def __init__(self):
        super().__init__('plant')
        log_discovery_range(self)
        if self.get_parameter('use_sim_time').value:
            # The plant is the clock: following its own /clock would only add a callback per step.
            self.set_parameters([Parameter('use_sim_time', value=False)])
            self.get_logger().info('use_sim_time ignored: the plant publishes /clock')
        self._defaults = declare_config(self, self.SECTIONS)
        declare(self, 'payload', 0.0, ParameterDescriptor(
            description='true payload at the tip [kg], range [0, inf)',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=LARGEST)]))
        declare(self, 'initial_state', Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY,
            description='initial state q1..qn, th1..thn [rad], dq1..dqn, dth1..dthn [rad/s]; '
                        'empty: the path start at rest with unloaded springs'))
        declare(self, 'mode', 'lockstep', ParameterDescriptor(
            description='lockstep (steps when the command answering the last state arrives) '
                        'or free (an emulated real arm: runs on the wall clock from each reset)'))
        declare(self, 'rest_pose', Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
            type=ParameterType.PARAMETER_DOUBLE_ARRAY,
            description='free: link angles the arm starts at rest at, springs deflected by '
                        "gravity [rad]; empty: the path's start"))
        declare(self, 'command_timeout', 10.0, ParameterDescriptor(
            description='lockstep: wall time without a valid command that ends a trial; free: '
                        'after which the torque is zero [s], range (0, inf)',
            floating_point_range=[FloatingPointRange(from_value=1e-3, to_value=LARGEST)]))
        declare(self, 'clock_steps', CLOCK_STEPS_DEFAULT, ParameterDescriptor(
            description='publish /clock every this many control periods, and at the last state '
                        'of a trial (1: every step), range [1, 1000000]',
            integer_range=[IntegerRange(from_value=1, to_value=1_000_000, step=1)]))
        declare(self, 'command_source', '', ParameterDescriptor(
            description='tag (layout.dim[0].label) of the only commands a trial integrates, '
                        "the controller's <node name>#<instance>; a command from any other "
                        'publisher is counted and named in /diagnostics; empty: accept any'))
        declare(self, 'request', '', ParameterDescriptor(
            description="a supervisor's id of the next trial: its start status reports it, so "
                        'that the supervisor tells its own start from any other'))
        accept_integers_for_doubles(self)
        self._validate = refusing_invalid(self._settings)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._state_pub = self.create_publisher(JointState, STATE_TOPIC, RELIABLE)
        self._true_pub = self.create_publisher(JointState, TRUE_STATE_TOPIC, RELIABLE)
        self._clock_pub = self.create_publisher(ClockMsg, CLOCK_TOPIC, RELIABLE)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, RELIABLE)
        self._description_pub = self.create_publisher(String, ROBOT_DESCRIPTION_TOPIC, LATCHED)
        self._description = None
        self._path_markers_pub = self.create_publisher(MarkerArray, PATH_MARKERS_TOPIC, LATCHED)
        self._tip_markers_pub = self.create_publisher(MarkerArray, TIP_MARKERS_TOPIC, RELIABLE)
        self._payload_markers_pub = self.create_publisher(MarkerArray, PAYLOAD_MARKERS_TOPIC,
                                                          LATCHED)
        self._tf = TfPublisher(self)  # /tf: the link poses of the true state, with each /clock
        self._loop = SubscriptionLoop(self)
        self._command_sub = self._loop.subscribe(Float64MultiArray, COMMAND_TOPIC,
                                                 self._on_command, RELIABLE)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(Trigger, '~/start', self._on_start)
        self.create_service(Trigger, '~/stop', self._on_stop)
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self.create_timer(0.2, self._check_timeout, clock=steady)
        self._arm = None  # steps the arm in mode free (fjr_sim.arm_thread)
        self._punctuality_due = 0  # when the next timing status is due [ns, monotonic]
        self._run_id = 0
        self._running = False
        self._resets = 0  # ~/reset calls since the last start
        self._rejected = 0
        self._names = ()  # the JointState names: the joints, then their rotors
        self._reset()
        self._loop.start()
        self.get_logger().info(
            f'plant ready: payload {self._payload:g} kg, {self._mode}, period '
            f'{self._period_ns} ns, {self._steps_total} steps per trial')

    def destroy_node(self):
        """Stop the arm's and the subscriptions' threads, then destroy the node."""
        self._stop_timer(join=True)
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
        if mode not in MODES:
            raise ConfigError(f'mode = {mode!r} is not one of {", ".join(map(repr, MODES))}')
        initial = value('initial_state')
        n = robots.joint_count(sections['robot'])
        rest = value('rest_pose')
        if rest and (len(rest) != n or not all(math.isfinite(v) for v in rest)):
            raise ConfigError(f'rest_pose needs n = {n} finite link angles [rad], got '
                              f'{list(rest)}')
        if initial and (len(initial) != 4 * n or not all(math.isfinite(v) for v in initial)):
            raise ConfigError(
                f'initial_state needs 4n = {4 * n} finite values (q1..q{n}, th1..th{n}, '
                f'dq1..dq{n}, dth1..dth{n}), got {list(initial)}')
        start = desired_path(sections['path'], sections['robot']).reference(0.0)
        if not initial:
            q, dq = start[:2]
            initial = (*q, *q, *dq, *dq)
        return (sections, float(value('payload')), tuple(initial), mode,
                value('command_timeout'), value('clock_steps'), value('command_source'),
                tuple(rest) or start.q)

    def _on_set_parameters(self, parameters):
        """Refuse invalid values; during a trial refuse any change and end it as interfered."""
        if self._running:
            names = ', '.join(p.name for p in parameters)
            with self._loop.lock:
                if self._running:
                    self._interfered(f'a parameter change ({names}) during run {self._run_id}')
            return SetParametersResult(
                successful=False, reason=f'a trial is running: {names} may change between trials')
        return self._validate(parameters)

    # Services ------------------------------------------------------------------------------

    def _reset(self):
        sections, payload, x0, mode, timeout, clock_steps, source, rest = self._settings()
        period_ns = sections['controller'].period_ns
        # The controller's reference (PathError here if it would refuse the path too).
        tips = path_reference(sections['path'], sections['robot'], period_ns).tips
        self._stop_timer()
        self._running = False
        self._payload, self._mode, self._timeout = payload, mode, timeout
        self._clock_steps = clock_steps
        self._source = source
        self._foreign = 0  # commands not tagged `source` since the reset
        self._foreign_names = set()
        self._digest = protocol.settings_digest(sections)
        self._next_lookup = 0.0  # monotonic time of the next graph lookup of their publishers
        self._clock_published_at = None  # step of the last /clock sent
        self._period_ns = period_ns
        self._steps_total = sample_count(sections['path'].duration, self._period_ns)
        hold = None
        if mode == 'free':  # at rest at `rest`: K·(θ − q) = g(q), held by τ = g(q)
            p = robots.parameters(sections['robot'], payload, sections['plant_error'])
            hold = robots.numeric(sections['robot']).gravity(rest, p)
            K = p[param_layout(len(rest))['K']]
            x0 = (*rest, *(np.asarray(rest) + hold / K), *(0.0,) * (2 * len(rest)))
        self._plant = Plant(sections['robot'], sections['motor'], sections['plant'], payload,
                            self._period_ns, x0, sections['sensing'], sections['plant_error'])
        chain = robots.robot_chain(sections['robot'])
        names = list(joint_state_names(chain.joints))
        self._names = tuple(names)
        self._K = self._plant.p[param_layout(chain.n)['K']].tolist()  # true stiffness [N·m/rad]
        self._q, self._th = state_slices(chain.n)[:2]
        if chain.text != self._description:
            self._description = chain.text
            self._description_pub.publish(String(data=chain.text))
        path = marker(DESIRED_PATH, chain.base_link)
        path.points = [Point(x=x, y=y, z=z) for x, y, z in tips.tolist()]
        self._path_markers_pub.publish(MarkerArray(markers=[path]))
        payload = []
        for style, com in payload_markers(sections['robot']):
            m = marker(style, chain.tip_frame)
            m.pose.position.x, m.pose.position.y, m.pose.position.z = com
            payload.append(m)
        self._payload_markers_pub.publish(MarkerArray(markers=payload))
        self._base_link = chain.base_link
        self._tf.use(sections['robot'])
        # Exact sensing: /joint_states is the true state; a second copy would cost each step.
        self._true_pub_on = not sections['sensing'].exact
        self._applied = (0.0,) * self._plant.n
        self._rejected = 0
        self._free = None
        if mode == 'free':
            self._start_free(hold)

    def _start_free(self, hold):
        """Run the arm on the wall clock from now, holding it at rest until a command comes.

        Its states go out from C at their due times (fjr_sim.timed_sender: SenderError, a
        ConfigError, where it cannot run) on this node's /joint_states publisher.
        """
        sender = TimedSender(self._state_pub.handle.pointer)
        if not sender.realtime:
            self.get_logger().warning('the emulated arm: its sender thread is not real-time '
                                      '(SCHED_FIFO not allowed): other processes can delay it')
        self._steady0, self._wall0 = time.monotonic_ns(), time.time_ns()
        self._free = FreeRun(self._plant, self._period_ns, self._steady0, hold.tolist(),
                             round(self._timeout * 1e9))
        self._arm = ArmThread(sender, self._loop.lock, self._next_free_states, self._free_sent,
                              self._realtime)
        self._arm.start()  # the state at rest first, at once

    def _on_reset(self, request, response):
        try:
            with self._loop.lock:
                if self._running:
                    self._interfered(f'a ~/reset call during run {self._run_id}')
                self._resets += 1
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
        if self._free is not None:
            response.success = False
            response.message = 'mode free: the arm runs from each ~/reset (no trial to start)'
            return response
        if self._running:
            self._interfered(f'a ~/start call during run {self._run_id}')
            response.success = False
            response.message = 'a trial was running: it ended as interfered'
            return response
        unmatched = self._unmatched()
        if unmatched:
            response.success, response.message = False, f'not ready: {unmatched}'
            return response
        self._run_id += 1
        self._running = True
        self._last_progress = time.monotonic()
        response.success, response.message = True, f'run {self._run_id}'
        self._publish_status(OK, 'trial started', {
            'event': protocol.START, 'run': self._run_id, 'payload_kg': self._payload,
            'initial_state': list(self._plant.state), 'mode': self._mode,
            'command_source': self._source, 'settings': self._digest, 'resets': self._resets,
            'request': self.get_parameter('request').value})
        self._resets = 0
        self.get_logger().info(f'run {self._run_id} started: payload {self._payload:g} kg')
        self._publish_state()
        detail = self._plant.runaway()
        if detail:
            self._finish(divergence_reason(0.0, detail), ERROR, protocol.DIVERGED)
        return response

    def _unmatched(self):
        """What a lockstep start still waits for: '' once both topics have matched endpoints."""
        if self._mode != 'lockstep':
            return ''
        missing = []
        if self._command_sub.get_publisher_count() == 0:
            missing.append(f'no publisher of {COMMAND_TOPIC} is matched yet')
        if self._state_pub.get_subscription_count() == 0:
            missing.append(f'no subscriber of {STATE_TOPIC} is matched yet')
        return '; '.join(missing)

    def _on_stop(self, request, response):
        with self._loop.lock:
            was_running = self._running
            if was_running:
                self._finish('stopped by ~/stop', WARN, protocol.STOPPED)
        response.success = True
        response.message = 'stopped' if was_running else 'no trial was running'
        return response

    # Stepping ------------------------------------------------------------------------------

    def _on_command(self, msg):
        if self._source and not self._from_source(msg):
            if self._running:
                self._interfered(f'{self._foreign} command(s) on {COMMAND_TOPIC} not tagged '
                                 f'{self._source!r} during run {self._run_id}')
            return
        data = msg.data
        n = self._plant.n
        if len(data) != n or not all(math.isfinite(v) for v in data):
            self._rejected += 1
            self.get_logger().warning(
                f'rejected command {list(data)} on {COMMAND_TOPIC}: expected {n} finite torques '
                f'[tau1 … tau{n}] N·m', throttle_duration_sec=1.0)
            return
        if self._free is not None:
            self._free.command(tuple(data), command_tag(msg), time.monotonic_ns())
            return
        if not self._running:
            return
        self._last_progress = time.monotonic()
        if self._plant.steps >= self._steps_total:
            self._finish('trial finished', OK, protocol.FINISHED)
            return
        self._step(tuple(data))

    def _from_source(self, msg):
        """Whether `msg` carries the tag `command_source`; if not, count it and name its sender.

        The message info of rclpy 7.1.6 holds no publisher id, so the senders are named from the
        graph: every publisher on the command topic but the expected controller (looked up at
        most every LOOKUP_S while foreign commands arrive), and the tag's node if it has one.
        """
        label = command_tag(msg)
        if label == self._source:
            return True
        self._foreign += 1
        controller = self._source.partition('#')[0]
        if label and label.rpartition('.')[0] != self._source.rpartition('.')[0]:
            # (the controller itself after a reset by another node is not what to name)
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

    def _realtime(self):
        """The arm's thread at a real-time priority, where the system allows (fjr_sim.realtime).

        True if it is real-time now.
        """
        why_not = make_realtime()
        if why_not:
            self.get_logger().warning(f'the emulated arm: {why_not}')
        return not why_not

    def _next_free_states(self):
        """Mode free, from the arm's thread, under the lock: the states to send next.

        (due [ns], CDR bytes, (FreeRun, Sample)) of the next one, integrated ahead of its time,
        or of every one due by now if the thread fell behind; none once the arm has stopped:
        a runaway arm trips, and one the machine cannot keep up with stops as a driver that
        loses its arm does.
        """
        free = self._free
        if free is None or not self.context.ok():  # (shutting down: Ctrl-C)
            return []
        was_timed_out = free.timed_out
        try:
            samples = free.advance(max(time.monotonic_ns(), free.next_due_ns))
        except FellBehindError as error:
            samples, detail = [], str(error)
        else:
            if free.timed_out and not was_timed_out:
                self.get_logger().warning(f'no command for {self._timeout:g} s: zero torque')
            detail = self._plant.runaway()
        if detail:
            self._free = None  # these states still go out; no more after them
            self.get_logger().error(f'the arm stopped: {detail}')
        return [(sample.stamp_ns, self._encoded(self._driver_stamp(sample), sample.measured,
                                                self._efforts(sample.state, sample.applied)),
                 (free, sample)) for sample in samples]

    def _free_sent(self, item, sent):
        """Mode free, under the lock: a state went out (`sent`: fjr_sim.timed_sender.Sent).

        Then the true state, and the tip, /tf and the timing status as due: in the rest of
        the period, not from the executor's thread, where they would hold up the next state
        behind the lock (a timing status from a timer sent it up to 0.9 ms late).
        """
        free, sample = item
        if sent.rc:
            if self.context.ok() and self._free is free:
                self._free = None
                self.get_logger().error(f'the arm stopped: publishing {STATE_TOPIC} failed '
                                        f'(rcl return code {sent.rc})')
            return
        free.sent(sample, sent.sent_ns)
        stamp = self._driver_stamp(sample)
        if self._true_pub_on:
            self._true_pub.publish(self._encoded(stamp, sample.state,
                                                 self._efforts(sample.state, sample.applied)))
        if (sample.stamp_ns - self._steady0) // self._period_ns % self._clock_steps == 0:
            self._publish_tip(stamp, sample.state)
        if time.monotonic_ns() >= self._punctuality_due:
            self._publish_punctuality(free)

    def _driver_stamp(self, sample):
        """The wall-clock stamp [ns] of a free arm's `sample` (its due time)."""
        return self._wall0 + sample.stamp_ns - self._steady0

    def _efforts(self, x, applied):
        """The JointState efforts of state x: the spring torques, then the `applied` ones."""
        springs = [k * (th - q) for k, q, th in zip(self._K, x[self._q], x[self._th])]
        return [*springs, *applied]

    def _step(self, tau):
        """One control period under the commanded torques, the next state out, runaway check."""
        self._applied = self._plant.step(tau)
        self._publish_state()
        detail = self._plant.runaway()
        if detail:
            self._finish(divergence_reason(self._plant.steps * self._period_ns / 1e9, detail),
                         ERROR, protocol.DIVERGED)

    def _check_timeout(self):
        with self._loop.lock:
            if not self._running or self._mode != 'lockstep':
                return
            waited = time.monotonic() - self._last_progress
            if waited > self._timeout:
                self._finish(f'no valid command answered step {self._plant.steps} within '
                             f'{self._timeout:g} s', ERROR, protocol.TIMEOUT)

    def _publish_punctuality(self, free):
        """Mode free: how late the arm's states went out (FreeRun.punctuality), every TIMING_S."""
        self._punctuality_due = time.monotonic_ns() + round(TIMING_S * 1e9)
        self._publish_status(OK, 'timing', {'event': protocol.TIMING, **free.punctuality()})

    def _publish_state(self):
        """The measured state on /joint_states, the true one (unless the same), /clock if due.

        Both carry the true efforts (spring torque, applied torque): torque is not sensed.
        """
        s = self._plant.state
        stamp = self._plant.steps * self._period_ns
        effort = self._efforts(s, self._applied)
        self._state_pub.publish(  # first: the controller answers it at once
            self._encoded(stamp, self._plant.measurement(), effort))
        if self._true_pub_on:
            self._true_pub.publish(self._encoded(stamp, s, effort))
        steps = self._plant.steps
        if steps % self._clock_steps == 0 or steps == self._steps_total:
            self._publish_clock()
            self._publish_tip()

    def _encoded(self, stamp, x, effort):
        """The JointState of state `x` and `effort` at `stamp` [ns], as CDR bytes.

        fjr_ros.cdr encodes it faster than rclpy converts the message (the names are encoded
        once per trial; bench/message_cost.py), and that is part of each state's latency.
        """
        half = len(x) // 2
        return encode_joint_state(stamp, self._names, x[:half], x[half:], effort)

    def _publish_clock(self):
        self._clock_pub.publish(ClockMsg(clock=stamp_of(self._plant.steps * self._period_ns)))
        self._clock_published_at = self._plant.steps

    def _publish_tip(self, stamp_ns=None, x=None):
        """The true tip's marker and /tf of state x at `stamp_ns` (default: the last state's)."""
        stamp = self._plant.steps * self._period_ns if stamp_ns is None else stamp_ns
        q = (self._plant.state if x is None else x)[self._q]
        tip = self._tf.publish(stamp, q)  # /tf at the same times
        self._tip_markers_pub.publish(
            encode_marker_array(stamp, self._base_link, [(TIP, tip, ())]))

    def _interfered(self, what):
        """End the running trial at once: another node acted on it (`what` it did)."""
        self._finish(f'interfered: {what}', ERROR, protocol.INTERFERED, what)

    def _finish(self, message, level, end, interference=''):
        self._running = False
        self._stop_timer()
        if self._clock_published_at != self._plant.steps:
            self._publish_clock()  # sim time ends at the trial's last state
            self._publish_tip()
        self._publish_status(level, message, {
            'event': protocol.END, 'run': self._run_id, 'end': end, 'steps': self._plant.steps,
            'sim_time_s': self._plant.steps * self._period_ns / 1e9,
            'rejected_commands': self._rejected, 'payload_kg': self._payload,
            'command_source': self._source, 'foreign_commands': self._foreign,
            'foreign_publishers': ', '.join(sorted(self._foreign_names)),
            'interference': interference})
        text = f'run {self._run_id}: {message} after {self._plant.steps} steps'
        # One call site per severity: rclpy refuses a call site whose severity changes.
        if level == OK:
            self.get_logger().info(text)
        else:
            self.get_logger().warning(text)

    def _publish_status(self, level, message, values):
        """A `fjr/plant` status (fjr_sim.protocol) stamped with the plant's time."""
        self._diag_pub.publish(status_array(self._plant.steps * self._period_ns,
                                            protocol.PLANT_STATUS, level, message,
                                            'fjr_sim', values))

    def _stop_timer(self, join=False):
        """Stop the free arm: no state goes out after this (its thread ends by itself)."""
        if self._arm is not None:
            self._arm.stop(join)
            self._arm = None


def command_tag(msg):
    """The tag of a command (its layout.dim[0].label: fjr_controller's), '' if it has none."""
    dim = msg.layout.dim
    return dim[0].label if dim else ''


def marker(style, frame_id=''):
    """A visualization_msgs/Marker of a fjr_sim.markers style at the origin of `frame_id`."""
    m = Marker(ns=style.ns, id=style.id, type=style.type, action=Marker.ADD)
    m.header.frame_id = frame_id
    m.pose.orientation.w = 1.0
    m.scale.x, m.scale.y, m.scale.z = style.scale
    m.color.r, m.color.g, m.color.b, m.color.a = style.color
    return m


def main(args=None):
    """`ros2 run fjr plant`."""
    run(PlantNode, args)


if __name__ == '__main__':
    main()
