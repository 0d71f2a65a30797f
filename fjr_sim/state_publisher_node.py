"""The state publisher (`ros2 run fjr state_publisher`): /joint_states in, /tf out, for a real arm.

What robot_state_publisher does, for fjr's frames: subscribes `/joint_states` (the URDF's
actuated joints looked up by name; other entries, such as the plant's `<joint>_rotor`, are
ignored; best effort, as robot_state_publisher subscribes, so a reliable or a best-effort driver
matches) and publishes each state's link poses on `/tf` (tf2_msgs/TFMessage, stamped with the
state's stamp: each actuated link and the tip frame in the base link, fjr_sim.poses, the frames
the plant and the recordings give), and the URDF on `/robot_description` (std_msgs/String,
transient local) at start-up. The robot is `robot.*` (a params file such as config/paper.yaml),
read at start-up. Not beside the simulated plant, which publishes /tf itself.
"""

import math

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from fjr_ros.main import log_discovery_range, run
from fjr_ros.parameters import config_sections_from_parameters, declare_config
from fjr_ros.qos import LATCHED
from fjr_ros.stamps import stamp_ns
from fjr_ros.tf_publisher import TfPublisher
from fjr_sim import robot as robots
from fjr_sim.topics import ROBOT_DESCRIPTION_TOPIC, STATE_TOPIC

# tf2_ros' TransformBroadcaster QoS (DynamicBroadcasterQoS): reliable, volatile, depth 100.
TF_QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
WARN_S = 1.0  # least wall time between two warnings about unusable joint states [s]


class StatePublisherNode(Node):
    """Link poses on /tf from the joint angles on /joint_states, and the URDF."""

    def __init__(self):
        super().__init__('state_publisher')
        log_discovery_range(self)
        defaults = declare_config(self, ('robot',))
        robot = config_sections_from_parameters(self, ('robot',), defaults)['robot']
        self._chain = robots.robot_chain(robot)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        self._description_pub = self.create_publisher(String, ROBOT_DESCRIPTION_TOPIC, LATCHED)
        self._description_pub.publish(String(data=self._chain.text))
        self._tf = TfPublisher(self, TF_QOS)
        self._tf.use(robot)
        self._order = ((), None)  # the last message's names, their chain joints' indices
        self.create_subscription(JointState, STATE_TOPIC, self._on_joint_state,
                                 qos_profile_sensor_data)
        self.get_logger().info(
            f'state publisher ready: {", ".join(self._chain.joints)} on {STATE_TOPIC} -> /tf')

    def _on_set_parameters(self, parameters):
        """Refuse robot.* changes: the robot is read at start-up."""
        names = [p.name for p in parameters if p.name.startswith('robot.')]
        if names:
            return SetParametersResult(successful=False, reason=(
                f'{", ".join(names)}: the robot is read at start-up; restart the state '
                'publisher to change it'))
        return SetParametersResult(successful=True)

    def _on_joint_state(self, msg):
        """Publish the link poses of a JointState's angles of the chain's joints."""
        names = tuple(msg.name)
        if names != self._order[0]:
            missing = [j for j in self._chain.joints if j not in names]
            if missing:
                self.get_logger().warning(
                    f'ignored a message on {STATE_TOPIC}: it lacks {", ".join(missing)} (has '
                    f'{", ".join(names) or "no names"})', throttle_duration_sec=WARN_S)
                return
            self._order = (names, [names.index(j) for j in self._chain.joints])
        indices = self._order[1]
        if len(msg.position) != len(names):
            self.get_logger().warning(
                f'ignored a message on {STATE_TOPIC}: {len(msg.position)} positions for '
                f'{len(names)} names', throttle_duration_sec=WARN_S)
            return
        q = [msg.position[i] for i in indices]
        if not all(math.isfinite(v) for v in q):
            self.get_logger().warning(
                f'ignored a message on {STATE_TOPIC}: non-finite angles {q} [rad]',
                throttle_duration_sec=WARN_S)
            return
        self._tf.publish(stamp_ns(msg.header.stamp), q)


def main(args=None):
    """`ros2 run fjr state_publisher`."""
    run(StatePublisherNode, args)


if __name__ == '__main__':
    main()
