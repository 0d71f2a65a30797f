"""From a config's `robot` and `motor` to the arm fjr simulates: its chain and parameter vectors.

A URDF robot is read from `robot.urdf` (fjr_sim.urdf validates it); the planar two-link arm of
`robot.l1 … m_ee` is written as a URDF here, so both go through the same general model
(fjr_sim.arm). In that URDF the planar motion sees only Izz; Ixx and Iyy are set to the same
value, which keeps the tensor positive definite and changes nothing in the plane.
"""

import functools
import math
import xml.etree.ElementTree as ET

import numpy as np

from fjr_sim import visuals
from fjr_sim.arm import numeric_arm, parameter_vector, symbolic_arm
from fjr_sim.params import ConfigError, joint_values
from fjr_sim.payload import body_parameters
from fjr_sim.urdf import UrdfError, chain_from_text, load_chain


def _inertial(mass, com, inertia):
    return (f'<inertial><origin xyz="{com!r} 0 0" rpy="0 0 0"/><mass value="{mass!r}"/>'
            f'<inertia ixx="{inertia!r}" ixy="0" ixz="0" iyy="{inertia!r}" iyz="0" '
            f'izz="{inertia!r}"/></inertial>')


def planar_urdf(robot):
    """URDF text of the planar two-link arm of `robot` (joints about z, links along x).

    Drawn (fjr_sim.visuals) as rods of 3 % of the mean link length, a sphere at the tip.
    """
    r = robot
    radius = 0.03 * (r.l1 + r.l2) / 2.0  # of the drawn rods [m]
    joint = ('<joint name="{name}" type="revolute"><parent link="{parent}"/>'
             '<child link="{child}"/><origin xyz="{x!r} 0 0" rpy="0 0 0"/><axis xyz="0 0 1"/>'
             '<limit effort="1e6" velocity="1e6" lower="-1e6" upper="1e6"/></joint>')
    return ''.join((
        '<?xml version="1.0"?>\n<robot name="fjr_planar_two_link">', *visuals.MATERIALS,
        f'<link name="base_link">{visuals.base(3.0 * radius)}</link>',
        joint.format(name='joint1', parent='base_link', child='link1', x=0.0),
        f'<link name="link1">{_inertial(r.m1, r.lc1, r.I1)}{visuals.housing(1.5 * radius)}'
        f'{visuals.rod((r.l1, 0.0, 0.0), radius)}</link>',
        joint.format(name='joint2', parent='link1', child='link2', x=r.l1),
        f'<link name="link2">{_inertial(r.m2, r.lc2, r.I2)}{visuals.housing(1.5 * radius)}'
        f'{visuals.rod((r.l2, 0.0, 0.0), radius)}</link>',
        f'<joint name="tip_joint" type="fixed"><parent link="link2"/><child link="tip"/>'
        f'<origin xyz="{r.l2!r} 0 0" rpy="0 0 0"/></joint>'
        f'<link name="tip">{visuals.tip(1.5 * radius)}</link>',
        '</robot>\n'))


@functools.lru_cache(maxsize=16)
def robot_chain(robot):
    """The validated fjr_sim.urdf.Chain of `robot`; ConfigError (naming robot.urdf) if refused."""
    try:
        if robot.planar:
            return chain_from_text(planar_urdf(robot), 'tip', 'robot (planar two-link arm)')
        return load_chain(robot.urdf, robot.tip_frame)
    except UrdfError as error:
        raise ConfigError(f'robot.urdf: {error}') from error


def joint_count(robot):
    """Number of actuated joints n."""
    return robot_chain(robot).n


def arm(robot):
    """The symbolic model (fjr_sim.arm.SymbolicArm) of `robot`."""
    return symbolic_arm(robot_chain(robot), robot.gravity)


def numeric(robot):
    """The model's numeric functions (fjr_sim.arm.NumericArm) of `robot`."""
    return numeric_arm(robot_chain(robot), robot.gravity)


def parameters(robot, payload, plant_error=None):
    """Parameter vector p (fjr_sim.arm.param_layout) of `robot` carrying `payload` [kg].

    The payload is the body of robot.payload_com and robot.payload_gyration (fjr_sim.payload),
    its parameters `payload` times constants: p is affine in the payload, exactly. With
    `plant_error` (fjr_sim.params.PlantError): the true plant's, every uncertain value scaled
    by 1 + its error (the payload body is known exactly). The end-effector mass m_ee of the
    planar arm is a point at the tip.
    """
    if isinstance(payload, bool) or not isinstance(payload, (int, float)) or not (
            math.isfinite(payload) and payload >= 0.0):
        raise ConfigError(f'payload = {payload!r} kg is outside the allowed range [0, inf)')
    n = joint_count(robot)
    K = np.array(joint_values('robot.K', robot.K, n))
    Jr = np.array(joint_values('robot.Jr', robot.Jr, n))
    scales = {}
    if plant_error is not None and not plant_error.exact:
        K = K * plant_error.scales('K', n)
        Jr = Jr * plant_error.scales('Jr', n)
        scales = {name: plant_error.scales(name, n) for name in ('mass', 'com', 'inertia')}
    return parameter_vector(n, robot.m_ee or 0.0, body_parameters(robot, payload), K, Jr,
                            **scales)


def motor_vector(motor, n):
    """[tau_stall (n), w_noload (n)] of the motor section for n joints."""
    return np.array(joint_values('motor.tau_stall', motor.tau_stall, n)
                    + joint_values('motor.w_noload', motor.w_noload, n))


def planar_lengths(robot):
    """(l1, l2) [m] of a planar two-joint arm, for cartesian paths; ConfigError otherwise.

    A URDF arm qualifies when joint 1 sits at the base origin, both joints turn about z with
    no rotation in their origins, joint 2 sits at (l1, 0, 0) of link 1 and the tip at (l2, 0, 0)
    of link 2, so that its tip is (l1·cos q1 + l2·cos(q1 + q2), l1·sin q1 + l2·sin(q1 + q2), 0).
    """
    if robot.planar:
        return robot.l1, robot.l2
    chain = robot_chain(robot)
    reason = _not_planar(chain)
    if reason:
        raise ConfigError(f'path.type = cartesian needs a planar two-joint arm (joints about z, '
                          f'links along x); {robot.urdf} {reason}. Use path.type = joint')
    return _origins(chain)[1][0][0], chain.tip_offset[0]


def _origins(chain):
    root = ET.fromstring(chain.text)
    out = []
    for name in chain.joints:
        element = next(j for j in root.findall('joint') if j.get('name') == name)
        origin = element.find('origin')
        xyz = [float(v) for v in (origin.get('xyz', '0 0 0') if origin is not None
                                  else '0 0 0').split()]
        rpy = [float(v) for v in (origin.get('rpy', '0 0 0') if origin is not None
                                  else '0 0 0').split()]
        out.append((xyz, rpy))
    return out


def _not_planar(chain):
    if chain.n != 2:
        return f'has {chain.n} joints'
    origins = _origins(chain)
    if any(any(abs(v) > 0.0 for v in rpy) for _, rpy in origins):
        return 'has a joint origin with a rotation'
    if any(tuple(axis) != (0.0, 0.0, 1.0) for axis in chain.axes):
        return 'has a joint axis other than z'
    if any(abs(v) > 0.0 for v in origins[0][0]):
        return 'has joint 1 away from the base origin'
    x1, y1, z1 = origins[1][0]
    x2, y2, z2 = chain.tip_offset
    if y1 or z1 or y2 or z2 or x1 <= 0.0 or x2 <= 0.0:
        return "does not have joint 2 and the tip along the links' x axes"
    return ''
