"""The QoS profiles of fjr's topics."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# Deep enough for a whole trial: a recorder that falls behind catches up instead of losing data.
# For subscriptions, and for publishers of slow topics.
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
# Publishers of a loop's per-period streams (states, commands). With RELIABLE's depth, the
# controller's command writer stalled its node's incoming states 2 ms every 0.76 s at 1 kHz
# (bench/hardware_timing.py, transport; gone at this depth, back at 1,000). What fits: a
# reliable Fast DDS writer keeps its samples until they are acknowledged, then releases them
# all at once in the middleware thread that also takes the node's incoming messages; at this
# depth the oldest goes as each new one comes. The readers keep RELIABLE's depth, so a slow
# one still catches up; this is the writer's window for resending a lost sample.
STREAM = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# /robot_description as robot_state_publisher offers it: the last one kept for late joiners.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
