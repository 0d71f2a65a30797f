"""The one state layout of fjr.

fjr name   meaning                                  paper (eq. 18)
q1, q2     link angles, q2 relative to link 1 [rad]  X1 = q1, X3 = q3
th1, th2   rotor angles, link side of the gear [rad] X5 = q2, X7 = q4
dq1, dq2   link angular speeds [rad/s]               X2, X4
dth1, dth2 rotor angular speeds [rad/s]              X6, X8
"""

from typing import NamedTuple


class State(NamedTuple):
    """Plant state [rad, rad/s] in fjr's order (not the paper's X1…X8 order)."""

    q1: float
    q2: float
    th1: float
    th2: float
    dq1: float
    dq2: float
    dth1: float
    dth2: float


STATE_NAMES = State._fields
POSITION_NAMES = STATE_NAMES[:4]
VELOCITY_NAMES = STATE_NAMES[4:]

# ros2_control joint names on /joint_states: the links, then their rotors.
LINK_JOINTS = ('joint1', 'joint2')
ROTOR_JOINTS = ('joint1_rotor', 'joint2_rotor')
JOINT_NAMES = LINK_JOINTS + ROTOR_JOINTS


class JointNameError(KeyError):
    """A joint the state needs is missing from a joint-state message."""


def joint_indices(names, link_joints=LINK_JOINTS, rotor_joints=ROTOR_JOINTS):
    """Indices of q1, q2, th1, th2 in a joint-state message's `names` (looked up by name)."""
    try:
        return tuple(list(names).index(n) for n in (*link_joints, *rotor_joints))
    except ValueError:
        missing = [n for n in (*link_joints, *rotor_joints) if n not in names]
        raise JointNameError(f'joint state lacks {", ".join(missing)} (has '
                             f'{", ".join(names) or "no names"})') from None


def state_from_joints(indices, position, velocity):
    """State from joint-state position [rad] and velocity [rad/s] arrays at `indices`."""
    i1, i2, r1, r2 = indices
    return State(position[i1], position[i2], position[r1], position[r2],
                 velocity[i1], velocity[i2], velocity[r1], velocity[r2])
