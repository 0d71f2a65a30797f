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
