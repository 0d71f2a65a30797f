"""The controller node (`ros2 run fjr controller`): joint states in, effort commands out.

Subscribes `/joint_states` (joints looked up by name: a hardware driver may order them
differently; the URDF's actuated joints and their rotors, `<joint>_rotor` unless the
`rotor_joints` parameter names them), answers each state with
`[tau1 … taun]` [N·m] on `/effort_controller/commands`
(std_msgs/Float64MultiArray, as ros2_control's forward_command_controller takes it) from the law
of `controller.method`. What the law follows (parameter `reference`: the path, a hold, or a
real arm's plan of approach, path and stop) is timed by the states' stamps from the first
state after `~/reset` (a hold on a real arm: from the newest state before it, if recent;
fjr_controller.follower). Parameter changes take effect at `~/reset`.

On a real arm (`hardware:=true`, wall clock): each command is clamped to the motor band at the
measured rotor speed; the law's own torque goes out on /fjr/controller/commanded
(sensor_msgs/JointState: the answered state's stamp, frame_id = the tag, the joints, effort =
the law's torque);
every state's latency (stamp → command out) and the gaps between states are measured
(fjr_controller.timing) and published every TIMING_S, and for the run a reset ends, as a
`timing` status. While states come, the loop's thread publishes it right after a command went
out, in the rest of that period: from the executor's thread it would hold up the states
behind the loop's lock and the interpreter's (0.6–1.6 ms here); a timer publishes it when no
state comes.

Every command is tagged with this instance of the controller and its reset: `layout.dim` holds
one dimension labelled `<fully qualified node name>#<random instance token>.<generation>` (size
n, stride n; ros2_control's forward_command_controller ignores the layout), where the generation
counts the resets. A supervisor tells the plant which commands to integrate (its
`command_source`): a reset by anyone else changes the tag, so the plant integrates none of the
commands after it.

What the controller did is reported as structured `fjr/controller` statuses on /diagnostics
(fjr_sim.protocol): at each reset what it applied and its tag; a state the law gives no command
for, and a JointState it cannot read (at the first after a reset, then at most every
REPORT_S).
"""

from dataclasses import replace
import math
import secrets
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout
from std_srvs.srv import Trigger

from fjr_controller.follower import REFERENCES, Follower, LawRefusedError
from fjr_controller.timing import Timing
from fjr_controller.trial import setup_trial
from fjr_ros.cdr import decode_joint_state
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
from fjr_ros.qos import RELIABLE, STREAM
from fjr_ros.stamps import stamp_of
from fjr_ros.status import ERROR, OK, status_array
from fjr_sim import protocol
from fjr_sim.params import ConfigError
from fjr_sim.path import PathError
from fjr_sim.realtime import make_realtime
from fjr_sim.state import JointNameError, JointOrders, rotor_names, state_from_joints
from fjr_sim.topics import COMMAND_TOPIC, DIAGNOSTICS_TOPIC, STATE_TOPIC

REPORT_S = 1.0  # least wall time between two statuses of one kind after the first [s]
TIMING_S = 1.0  # how often a real arm's timing is published [s]
RECENT_PERIODS = 5  # a state this many periods old at a reset still starts a hold from it
COMMANDED_TOPIC = '/fjr/controller/commanded'  # the law's torque, before the band (hardware)


class ControllerNode(Node):
    """One control law of the paper over ROS."""

    SECTIONS = ('robot', 'motor', 'path', 'controller')

    def __init__(self):
        super().__init__('controller')
        log_discovery_range(self)
        self._defaults = declare_config(self, self.SECTIONS)
        declare(self, 'rotor_joints', Parameter.Type.STRING_ARRAY, ParameterDescriptor(
            type=ParameterType.PARAMETER_STRING_ARRAY,
            description='names of the rotor (motor-side) joints on /joint_states, one per URDF '
                        'joint in chain order; empty: <joint>_rotor'))
        declare(self, 'payload', 0.0, ParameterDescriptor(
            description="payload the arm carries [kg], used by the controller's model when "
                        'controller.model_knows_payload, range [0, inf)',
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=LARGEST)]))
        declare(self, 'request', '', ParameterDescriptor(
            description="a supervisor's id of the next ~/reset: its reset status reports it, so "
                        'that the supervisor tells its own reset from any other'))
        declare(self, 'reference', 'path', ParameterDescriptor(
            description='what the law follows from the first state after ~/reset, one of: '
                        f'{", ".join(REFERENCES)} (fjr_controller.follower)'))
        for name, what in (('hold_pose', 'hold: link angles to rest at [rad]; empty: where '
                                         'the first state finds the arm'),
                           ('plan_start', 'plan: link angles the arm rests at [rad]'),
                           ('plan_durations', 'plan: approach and stop durations [s]; empty: '
                                              'the shortest within the motor band (slow)')):
            declare(self, name, Parameter.Type.DOUBLE_ARRAY, ParameterDescriptor(
                type=ParameterType.PARAMETER_DOUBLE_ARRAY, description=what))
        declare(self, 'hardware', False, ParameterDescriptor(
            description='on a real arm: commands clamped to the motor band, the law torque on '
                        f'{COMMANDED_TOPIC}, timing on /diagnostics'))
        accept_integers_for_doubles(self)
        self.add_on_set_parameters_callback(refusing_invalid(self._build))
        self._instance = f'{self.get_fully_qualified_name()}#{secrets.token_hex(4)}'
        self._generation = -1  # resets so far (the first configuration is generation 0)
        self._command = Float64MultiArray(layout=MultiArrayLayout(
            dim=[MultiArrayDimension(label='', size=0, stride=0)]))
        # On a real arm, a short history (fjr_ros.qos.STREAM: a deep one stalls the incoming
        # states); chosen at start, as the arm's launch sets `hardware`.
        self._command_pub = self.create_publisher(
            Float64MultiArray, COMMAND_TOPIC,
            STREAM if self.get_parameter('hardware').value else RELIABLE)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, RELIABLE)
        self._commanded_pub = self.create_publisher(JointState, COMMANDED_TOPIC, RELIABLE)
        self._commanded = JointState()
        self._timing = None  # the run's Timing on a real arm
        self._timing_due = 0  # when the next timing status is due [ns, monotonic]
        self._clamped = 0
        self._newest = None  # (stamp [ns], x, received [ns]) of the newest state
        self.create_timer(TIMING_S, self._on_timing_timer,
                          clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._loop = SubscriptionLoop(self, self._realtime)
        self._state_sub = self._loop.subscribe(JointState, STATE_TOPIC, self._on_state, RELIABLE,
                                               raw=True, with_info=True)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._reported = {}  # status event -> monotonic time it was last published
        self._configure(self._build())
        self._loop.start()
        self.get_logger().info(f'controller ready: {self._method}, gains {list(self._gains)}, '
                               f'commands tagged {self.tag}')

    def _realtime(self):
        """On a real arm, the state → command loop at a real-time priority (fjr_sim.realtime).

        True if it is real-time now.
        """
        if not self.get_parameter('hardware').value:
            return False
        why_not = make_realtime()
        if why_not:
            self.get_logger().warning(f'the control loop: {why_not}')
        return not why_not

    @property
    def tag(self):
        """The label of the commands from now on: instance and generation."""
        return self._command.layout.dim[0].label

    def destroy_node(self):
        """Stop the subscription thread, then destroy the node."""
        self._loop.stop()
        super().destroy_node()

    def _build(self, changes=()):
        """Law, gains and joint names (the URDF's) from the parameters with `changes` applied."""
        pending = {p.name: p for p in changes}
        sections = config_sections_from_parameters(self, self.SECTIONS, self._defaults, changes)
        config = replace(self._defaults, **sections)
        payload = float(parameter_value(self, 'payload', pending))
        setup = setup_trial(config, payload)
        joints = setup.chain.joints
        rotors = tuple(parameter_value(self, 'rotor_joints', pending))
        if rotors and len(rotors) != len(joints):
            raise ConfigError(f'rotor_joints names {len(rotors)} joints; the arm has '
                              f'{len(joints)} ({", ".join(joints)}): give one rotor per joint, '
                              'or none for <joint>_rotor')
        follower = Follower(setup, *(parameter_value(self, name, pending) for name in (
            'reference', 'hold_pose', 'plan_start', 'plan_durations', 'hardware')),
            hold_from=self._recent_state(setup))
        return (follower, setup.gains, config.controller.method, joints, rotors, payload,
                protocol.settings_digest(sections), setup.period_ns)

    def _recent_state(self, setup):
        """(stamp [ns], x) of the newest state if it came within RECENT_PERIODS, else None.

        A hold on a real arm starts from it (fjr_controller.follower: its Stop is built here,
        outside the loop); an older one (states stopped) or one of another arm is not used.
        """
        newest = self._newest
        if newest is None or len(newest[1]) != 4 * setup.chain.n:
            return None
        stamp, x, received = newest
        if time.time_ns() - received > RECENT_PERIODS * setup.period_ns:
            return None
        return stamp, x

    def _configure(self, built):
        """Apply `built` (a `_build()`); then the ended run's final timing and the reset status.

        Only the swap of what the loop reads holds the loop's lock: with a new Timing's arrays,
        the percentiles and both statuses under it, states waited 2.4 ms here. The final timing
        goes out before the reset status, on one publisher: a supervisor that has the reset
        status has the timing too.
        """
        (follower, gains, method, joints, rotors, payload, digest, period_ns) = built
        timing = Timing(period_ns) if follower.hardware else None
        with self._loop.lock:
            ended = (self._timing, self.tag, self._clamped)
            self._follower, self._gains, self._method = follower, gains, method
            self._joints, self._rotors = joints, rotors
            self._timing, self._clamped = timing, 0
            self._commanded.name = list(joints)
            self._generation += 1
            dim = self._command.layout.dim[0]
            dim.size = dim.stride = len(joints)
            dim.label = f'{self._instance}.{self._generation}'
            self._commanded.header.frame_id = dim.label  # which reset's law torques these are
            self._indices = JointOrders(joints, rotors)  # bounded: ORDERS_KEPT orders
            self._reported.clear()
        if ended[0] is not None:
            self._publish_status(OK, 'timing', self._timing_values(*ended, final=True))
        self._publish_status(OK, 'reset', {
            'event': protocol.RESET, 'tag': self.tag, 'generation': self._generation,
            'request': self.get_parameter('request').value,
            'method': method, 'gains': list(gains), 'payload_kg': payload,
            'rotor_joints': list(rotors or rotor_names(joints)), 'settings': digest,
            'state_publishers': self._state_sub.get_publisher_count(),
            'command_subscribers': self._command_pub.get_subscription_count()})

    def _on_reset(self, request, response):
        try:
            built = self._build()  # outside the lock: the old law answers the states meanwhile
        except (ConfigError, PathError) as error:
            response.success, response.message = False, str(error)
            return response
        self._configure(built)
        response.success = True
        response.message = f'{self._method}, gains {list(self._gains)}, commands tagged {self.tag}'
        return response

    def _on_state(self, data, info):
        """A /joint_states message: CDR bytes and the middleware's message info (fjr_ros.loop).

        fjr_ros.cdr decodes the bytes faster than rclpy.
        """
        received = time.time_ns()
        ns, names, position, velocity, _ = decode_joint_state(data)
        try:
            indices = self._indices.indices(names)
        except JointNameError as error:
            self._refuse(protocol.JOINT_NAMES, ns, str(error))
            return
        if len(velocity) != len(names) or len(position) != len(names):
            self._refuse(protocol.JOINT_NAMES, ns, 'a joint state without position and '
                         'velocity for every joint')
            return
        if self._timing is not None:
            self._timing.state(ns)
        x = state_from_joints(indices, position, velocity)
        self._newest = (ns, x, received)
        try:
            answer = self._follower.answer(ns, x)
        except LawRefusedError as refusal:
            self._refuse(protocol.REFUSED, ns, refusal.reason, refusal.torque)
            return
        self._command.data = list(answer.command)
        self._command_pub.publish(self._command)
        if self._timing is not None:
            self._timing.answered_state(ns, received, time.time_ns(), info['source_timestamp'],
                                        info['received_timestamp'])
            self._clamped += answer.clamped
            self._commanded.header.stamp = stamp_of(ns)
            self._commanded.effort = list(answer.law)
            self._commanded_pub.publish(self._commanded)
            if time.monotonic_ns() >= self._timing_due:
                self._publish_timing()

    def _on_timing_timer(self):
        """The timing status when no state came to publish it (_on_state)."""
        with self._loop.lock:
            if time.monotonic_ns() >= self._timing_due:
                self._publish_timing()

    def _publish_timing(self):
        """The run's timing so far as a `timing` status (on a real arm); under the lock."""
        if self._timing is None:
            return
        self._timing_due = time.monotonic_ns() + round(TIMING_S * 1e9)
        self._publish_status(OK, 'timing', self._timing_values(self._timing, self.tag,
                                                               self._clamped))

    @staticmethod
    def _timing_values(timing, tag, clamped, final=False):
        """A `timing` status's values: the figures of `timing`, the run's `tag`, its clamps."""
        return {'event': protocol.TIMING, 'tag': tag, 'final': final, **timing.summary(),
                'clamped_commands': clamped}

    def _refuse(self, event, stamp, reason, torque=None):
        """No command for the state stamped `stamp` [ns]: why, at once, then every REPORT_S."""
        now = time.monotonic()
        if now - self._reported.get(event, -math.inf) < REPORT_S:
            return
        self._reported[event] = now
        self.get_logger().error(f'no command for the state stamped {stamp} ns: {reason}')
        self._publish_status(ERROR, reason, {
            'event': event, 'tag': self.tag, 'stamp_ns': stamp,
            'reason': reason, 'torque': 'null' if torque is None else list(torque)})

    def _publish_status(self, level, message, values):
        """A `fjr/controller` status (fjr_sim.protocol)."""
        self._diag_pub.publish(status_array(self.get_clock().now().nanoseconds,
                                            protocol.CONTROLLER_STATUS, level, message,
                                            'fjr_controller', values))


def main(args=None):
    """`ros2 run fjr controller`."""
    run(ControllerNode, args)


if __name__ == '__main__':
    main()
