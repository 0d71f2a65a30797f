"""The arm's link poses as tf2_msgs/msg/TFMessage, for the recordings (no rclpy, no tf2_msgs).

Each sample's TFMessage holds one geometry_msgs/TransformStamped per actuated joint's child link
and one for the tip frame, each the frame's pose in the base link (header.frame_id = the URDF's
root link): a tree of depth one from the base to every link, which Foxglove's 3D panel and
RViz's RobotModel (given /robot_description) draw. The poses are the forward kinematics of the
link angles q1..qn, a CasADi Function over fjr_sim.arm.SymbolicArm.poses; the tip frame's pose
is its link's, moved and turned by the URDF's fixed joints from that link to the tip frame.
The messages are encoded by fjr_dlcc.cdr (the wheels have no tf2_msgs; the recorder writes the
type's definition text into the bag).
"""

import functools

import casadi as ca
import numpy as np

from fjr_dlcc.cdr import encode_tf_message
from fjr_sim import robot as robots


@functools.lru_cache(maxsize=8)
def _poses_function(robot):
    arm = robots.arm(robot)
    chain = arm.chain
    q = arm.sym['q']
    tip = arm.poses[chain.tip_link] @ ca.vertcat(
        ca.horzcat(ca.DM(chain.tip_rotation), ca.DM(chain.tip_offset)), ca.DM([[0, 0, 0, 1]]))
    frames = (*chain.links, chain.tip_frame)
    poses = [arm.poses[link] for link in chain.links] + [tip]
    return frames, ca.Function('link_poses', [q], [ca.vertcat(*[ca.reshape(p, 16, 1)
                                                                   for p in poses])])


def frames(robot):
    """(base link, child frames): the actuated joints' child links, then the tip frame."""
    chain = robots.robot_chain(robot)
    return chain.base_link, _poses_function(robot)[0]


def link_poses(robot, qs):
    """World poses (k × frames × 4 × 4) of `frames(robot)` at link angles qs (k × n) [rad]."""
    names, function = _poses_function(robot)
    qs = np.asarray(qs, dtype=float)
    if len(qs) == 0:
        return np.zeros((0, len(names), 4, 4))
    flat = np.asarray(function.map(len(qs))(qs.T).full()).T  # (k, 16·frames), column-major
    return flat.reshape(len(qs), len(names), 4, 4).transpose(0, 1, 3, 2)


def quaternion(R):
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method)."""
    trace = R[0, 0] + R[1, 1] + R[2, 2]
    if trace > 0.0:
        s = 2.0 * np.sqrt(trace + 1.0)
        return ((R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s,
                0.25 * s)
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k])
    out = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
    out[i] = 0.25 * s
    out[j] = (R[j, i] + R[i, j]) / s
    out[k] = (R[k, i] + R[i, k]) / s
    return tuple(out)


def encode_tf(stamp_ns, base, names, poses):
    """A TFMessage as CDR: the poses (frames × 4 × 4) of frames `names` in `base` at stamp_ns."""
    return encode_tf_message(stamp_ns, base, [
        (name, T[:3, 3].tolist(), quaternion(T)) for name, T in zip(names, poses)])
