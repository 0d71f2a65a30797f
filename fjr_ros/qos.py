"""The QoS profiles of fjr's topics."""

from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

# Deep enough for a whole trial: a recorder that falls behind catches up instead of losing data.
# For subscriptions, and for publishers of slow topics.
RELIABLE = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
# The controller's command publisher on a real arm. With RELIABLE's depth, that writer stalled
# its node's incoming states 2 ms every 0.76 s at 1 kHz (bench/hardware_timing.py, transport;
# gone at this depth, back at 1,000). What fits: a reliable Fast DDS writer keeps its samples
# until they are acknowledged, then releases them all at once in the middleware thread that
# also takes the node's incoming messages; at this depth the oldest goes as each new one comes.
# It is also the writer's window for resending a lost sample: the writers of what a verdict or
# a recording needs whole (states, the law's torques) keep RELIABLE's, since a reader starved
# under load (the SHM queue full) then loses samples for good (a lockstep test did, with 100).
STREAM = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)
# /robot_description as robot_state_publisher offers it: the last one kept for late joiners.
LATCHED = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL)
