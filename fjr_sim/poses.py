"""The arm's frame poses for /tf: each actuated link and the tip frame in the base link (no ROS).

A tree of depth one from the base link to every frame, which Foxglove's 3D panel and RViz's
RobotModel (given /robot_description) draw: the child link of each actuated joint, then the tip
frame with its full pose (the fixed joints' origins after the last actuated joint, rotation
included). The poses are the forward kinematics of the link angles q1..qn by adam-robotics on
the URDF (CasADi backend), one Function per chain; test/test_poses.py checks them against
Pinocchio's frame placements. The recorder (fjr_dlcc.tf) and the live publishers
(fjr_ros.tf_publisher) share them, so a bag's /tf and the live /tf hold the same transforms.
"""

import functools
import math

from adam.casadi import KinDynComputations
import casadi as ca
import numpy as np


def frames(chain):
    """(base link, child frames) of an fjr_sim.urdf.Chain: the actuated links, then the tip."""
    return chain.base_link, (*chain.links, chain.tip_frame)


@functools.lru_cache(maxsize=8)
def _poses_function(chain):
    """CasADi Function q (n) [rad] ↦ the column-major 4 × 4 poses of frames(chain), stacked."""
    kd = KinDynComputations(chain.text, list(chain.joints))
    q = ca.SX.sym('q', chain.n)
    base = ca.SX.eye(4)
    poses = [kd.forward_kinematics(name, base, q) for name in frames(chain)[1]]
    return ca.Function('link_poses', [q], [ca.vertcat(*[ca.reshape(p, 16, 1) for p in poses])])


def link_poses(chain, qs):
    """Poses (k × frames × 4 × 4) of frames(chain) in the base link at link angles qs (k × n)."""
    names = frames(chain)[1]
    qs = np.asarray(qs, dtype=float)
    if len(qs) == 0:
        return np.zeros((0, len(names), 4, 4))
    flat = np.asarray(_poses_function(chain)(qs.T)).T  # (k, 16·frames), each column-major
    return flat.reshape(len(qs), len(names), 4, 4).transpose(0, 1, 3, 2)


def quaternion(R):
    """Unit quaternion (x, y, z, w) of a rotation matrix R[i][j] (Shepperd's method)."""
    trace = R[0][0] + R[1][1] + R[2][2]
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        return ((R[2][1] - R[1][2]) / s, (R[0][2] - R[2][0]) / s, (R[1][0] - R[0][1]) / s,
                0.25 * s)
    i = max(range(3), key=lambda k: R[k][k])
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * math.sqrt(1.0 + R[i][i] - R[j][j] - R[k][k])
    out = [0.0, 0.0, 0.0, (R[k][j] - R[j][k]) / s]
    out[i] = 0.25 * s
    out[j] = (R[j][i] + R[i][j]) / s
    out[k] = (R[k][i] + R[i][k]) / s
    return tuple(out)


def transforms(names, poses):
    """(child frame, (x, y, z) [m], (qx, qy, qz, qw)) of each pose (frames × 4 × 4) of `names`.

    In Python floats: each pose's rows as lists, which index faster than numpy's scalars.
    """
    out = []
    for name, T in zip(names, poses):
        rows = T.tolist()
        out.append((name, (rows[0][3], rows[1][3], rows[2][3]), quaternion(rows)))
    return out
