"""The arm's link poses as tf2_msgs/msg/TFMessage CDR bytes, for the recordings (no rclpy).

Each sample's TFMessage holds one geometry_msgs/TransformStamped per actuated joint's child link
and one for the tip frame (its full pose, rotation included), each the frame's pose in the base
link (header.frame_id = the URDF's root link): fjr_sim.poses, which the live /tf
(fjr_ros.tf_publisher) publishes too. The messages are encoded by fjr_ros.cdr (the recorder
writes the type's definition text into the bag).
"""

from fjr_ros.cdr import encode_tf_message
from fjr_sim import poses
from fjr_sim import robot as robots


def frames(robot):
    """(base link, child frames) of a config's `robot`: the actuated links, then the tip frame."""
    return poses.frames(robots.robot_chain(robot))


def link_poses(robot, qs):
    """Poses (k × frames × 4 × 4) of `frames(robot)` in the base link at link angles qs [rad]."""
    return poses.link_poses(robots.robot_chain(robot), qs)


def encode_tf(stamp_ns, base, names, frame_poses):
    """A TFMessage as CDR: the poses (frames × 4 × 4) of frames `names` in `base` at stamp_ns."""
    return encode_tf_message(stamp_ns, base, poses.transforms(names, frame_poses))
