"""The controller node (`ros2 run fjr controller`): joint states in, effort commands out.

Subscribes `/joint_states` (joints looked up by name: a hardware driver may order them
differently; the URDF's actuated joints and their rotors, `<joint>_rotor` unless the
`rotor_joints` parameter names them), answers each state with
`[tau1 … taun]` [N·m] on `/effort_controller/commands`
(std_msgs/Float64MultiArray, as ros2_control's forward_command_controller takes it) from the law
of `controller.method`. Path time is the state's stamp minus the stamp of the first state after
start or `~/reset`; past the path's end the law holds the final pose. Parameter changes take
effect at `~/reset`.

Every command is tagged with this instance of the controller: `layout.dim` holds one dimension
labelled `<fully qualified node name>#<random instance token>` (size n, stride n; ros2_control's
forward_command_controller ignores the layout). `~/reset` answers with the label, so that the
supervisor can tell the plant which commands to integrate (its `command_source` parameter).
"""

from dataclasses import replace
import math
import secrets

from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterType
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, MultiArrayLayout
from std_srvs.srv import Trigger

from fjr_controller.trial import setup_trial
from fjr_sim.params import ConfigError
from fjr_sim.path import PathError
from fjr_sim.ros_common import (
    LARGEST,
    RELIABLE,
    SubscriptionLoop,
    accept_integers_for_doubles,
    config_sections_from_parameters,
    declare,
    declare_config,
    log_discovery_range,
    parameter_value,
    refusing_invalid,
    run,
)
from fjr_sim.state import JointNameError, JointOrders, state_from_joints
from fjr_sim.topics import COMMAND_TOPIC, STATE_TOPIC

TAG_PREFIX = 'commands tagged '  # in the ~/reset answer, before the label


def tag_of(reset_message):
    """The command label in a controller's `~/reset` answer, or '' if it names none."""
    return reset_message.rpartition(TAG_PREFIX)[2] if TAG_PREFIX in reset_message else ''


class ControllerNode(Node):
    """One control law of the paper over ROS."""

    SECTIONS = ('robot', 'path', 'controller')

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
        accept_integers_for_doubles(self)
        self.add_on_set_parameters_callback(refusing_invalid(self._build))
        self.label = f'{self.get_fully_qualified_name()}#{secrets.token_hex(4)}'
        self._command = Float64MultiArray(layout=MultiArrayLayout(
            dim=[MultiArrayDimension(label=self.label, size=0, stride=0)]))
        self._command_pub = self.create_publisher(Float64MultiArray, COMMAND_TOPIC, RELIABLE)
        self._loop = SubscriptionLoop(self)
        self._loop.subscribe(JointState, STATE_TOPIC, self._on_state, RELIABLE)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self._configure()
        self._loop.start()
        self.get_logger().info(f'controller ready: {self._method}, gains {list(self._gains)}, '
                               f'commands tagged {self.label}')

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
        return setup.law, setup.gains, config.controller.method, joints, rotors

    def _configure(self):
        self._law, self._gains, self._method, self._joints, self._rotors = self._build()
        n = len(self._joints)
        dim = self._command.layout.dim[0]
        dim.size = dim.stride = n
        self._n = n
        self._indices = JointOrders(self._joints, self._rotors)  # bounded: ORDERS_KEPT orders
        self._t0 = None

    def _on_reset(self, request, response):
        try:
            with self._loop.lock:
                self._configure()
        except (ConfigError, PathError) as error:
            response.success, response.message = False, str(error)
            return response
        response.success = True
        response.message = f'{self._method}, gains {list(self._gains)}, {TAG_PREFIX}{self.label}'
        return response

    def _on_state(self, msg):
        try:
            indices = self._indices.indices(msg.name)
        except JointNameError as error:
            self.get_logger().warning(str(error), throttle_duration_sec=1.0)
            return
        if len(msg.velocity) != len(msg.name) or len(msg.position) != len(msg.name):
            self.get_logger().warning('joint state without position and velocity for every '
                                      'joint', throttle_duration_sec=1.0)
            return
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        if self._t0 is None:
            self._t0 = ns
        t = (ns - self._t0) / 1e9
        x = state_from_joints(indices, msg.position, msg.velocity)
        try:
            tau = self._law.torque(t, x)
        except (ArithmeticError, ValueError) as error:
            self.get_logger().error(f'no command at t = {t:.6g} s: {error}',
                                    throttle_duration_sec=1.0)
            return
        if not all(math.isfinite(v) for v in tau):
            self.get_logger().error(f'the law gave non-finite torques {tau} at t = '
                                    f'{t:.6g} s: not sent', throttle_duration_sec=1.0)
            return
        self._command.data = list(tau)
        self._command_pub.publish(self._command)


def main(args=None):
    """`ros2 run fjr controller`."""
    run(ControllerNode, args)


if __name__ == '__main__':
    main()
