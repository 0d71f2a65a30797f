"""The static limit: the largest payload the arm holds still at every pose of the desired path.

As MoveIt's getMaxPayload and the Robotics Toolbox's payload_capacity define it: no motion, the
weight of the arm and of the payload body (fjr_sim.payload: its centre of mass included) held
by the stall torques. What the flexible joint means at rest (q̇ = θ̇ = 0, q̈ = θ̈ = 0): the link
equation gives K·(θ − q) = g(q) and the rotor's τ = K·(θ − q), so the motor holds g(q) through a
spring deflected by g/K; the stiffness sets where the rotor stands, not the torque, and the
link can sit exactly at the desired pose (no accuracy limit). At rotor speed 0 the motor band
(eq. 9) is [−τs, τs].

The gravity torque is affine in the payload mass m, because p is (fjr_sim.robot.parameters):
g(q, m) = g0(q) + m·g1(q). Per pose and joint the payload that reaches the band is

    m_i = (τs_i − g0_i)/g1_i  where g1_i > 0,   (−τs_i − g0_i)/g1_i  where g1_i < 0,

unbounded where |g1_i| ≤ UNLOADED (the payload's weight does not load the joint) and 0 where
the arm alone already needs more than τs_i. The capacity is the least m_i over the joints and
the path's control samples; the arm is the true plant's (plant_error applied), as the DLCC's.
"""

from dataclasses import dataclass
import math

import numpy as np

from fjr_sim import robot as robots
from fjr_sim.reference import path_reference

UNLOADED = 1e-10  # [N·m/kg] a joint loaded less than this by 1 kg of payload imposes no limit


@dataclass(frozen=True)
class StaticCapacity:
    """The static limit along a path: the payload, and the joint and sample that bind."""

    kg: float  # largest payload held still at every pose [kg]; inf if no joint is loaded
    joint: int  # 1 … n, the binding joint; None if unbounded
    time_s: float  # time of the binding pose on the desired path [s]; None if unbounded

    def as_dict(self):
        """summary.json's `static_capacity`: kg, joint, time_s (null where unbounded)."""
        bounded = math.isfinite(self.kg)
        return {'kg': self.kg if bounded else None, 'joint': self.joint, 'time_s': self.time_s}


def pose_limits(robot, motor, qs, plant_error=None):
    """m_i [kg] (k × n) at link angles qs (k × n) [rad]: the payload joint i holds there.

    inf where the payload does not load the joint, 0 where the arm alone exceeds the stall torque.
    """
    qs = np.asarray(qs, dtype=float)
    n = qs.shape[1]
    arm = robots.numeric(robot)
    p0 = robots.parameters(robot, 0.0, plant_error)
    p1 = robots.parameters(robot, 1.0, plant_error)
    g0 = arm.gravities(qs, p0)
    g1 = arm.gravities(qs, p1) - g0  # [N·m/kg]: g is linear in the payload's parameters
    stall = robots.motor_vector(motor, n)[:n]
    bound = np.where(g1 > 0.0, stall, -stall)
    loaded = np.abs(g1) > UNLOADED
    with np.errstate(divide='ignore', invalid='ignore'):
        limits = np.where(loaded, (bound - g0) / np.where(loaded, g1, 1.0), math.inf)
    limits[np.abs(g0) > stall] = 0.0
    return limits


def static_capacity(config):
    """The StaticCapacity of `config`'s true arm along its desired path (every control sample)."""
    reference = path_reference(config.path, config.robot, config.controller.period_ns)
    n = robots.joint_count(config.robot)
    limits = pose_limits(config.robot, config.motor, reference.R[:n].T, config.plant_error)
    k, i = np.unravel_index(int(np.argmin(limits)), limits.shape)
    kg = float(limits[k, i])
    if not math.isfinite(kg):
        return StaticCapacity(math.inf, None, None)
    return StaticCapacity(kg, int(i) + 1, float(reference.times[k]))

