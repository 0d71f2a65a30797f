"""The QoS profiles of fjr's topics."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# Deep enough for a whole trial: a recorder that falls behind catches up instead of losing data.
# For subscriptions, and for publishers of slow topics.
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
# Publishers of a loop's per-period streams (states, commands). A reliable writer keeps its
# samples until the readers acknowledge them (Fast DDS: after a heartbeat, about every 64 KiB
# sent), then releases them all at once in its middleware thread, which meanwhile takes no
# message: with a history deeper than the samples between two acknowledgements, that was a
# 2 ms stall of the node's incoming states every 0.76 s at 1 kHz (bench/hardware_timing.py,
# transport). With this depth the oldest sample goes as each new one comes. The readers keep
# RELIABLE's depth, so a slow one still catches up; this is the writer's window for resending
# a lost sample.
STREAM = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# /robot_description as robot_state_publisher offers it: the last one kept for late joiners.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
