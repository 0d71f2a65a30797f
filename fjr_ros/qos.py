"""The QoS profiles of fjr's topics."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# Deep enough for a whole trial: a recorder that falls behind catches up instead of losing data.
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
# /robot_description as robot_state_publisher offers it: the last one kept for late joiners.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
