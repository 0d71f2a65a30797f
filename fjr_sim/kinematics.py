"""Planar two-link kinematics: forward and inverse kinematics, Jacobian, and time derivatives.

`q2` is the elbow angle relative to link 1. Time derivatives are carried as jets: a jet of a
quantity is the tuple (value, 1st, 2nd, … derivative). Every function but `forward` takes numbers
or numpy arrays of points, elementwise (a path's samples at once); errors name the first bad one.
"""

import math

import numpy as np


class KinematicsError(ValueError):
    """A point is out of reach or the arm is singular there; `index`: the first such (flat)."""

    def __init__(self, message, index=0):
        super().__init__(message)
        self.index = index


def forward(l1, l2, q1, q2):
    """Tip position (x, y) [m] of link angles q1, q2 [rad]."""
    q12 = q1 + q2
    return l1 * math.cos(q1) + l2 * math.cos(q12), l1 * math.sin(q1) + l2 * math.sin(q12)


def elbow_cosine(l1, l2, x, y):
    """The elbow's cos q2 [-] for the tip at (x, y) [m] (law of cosines); |·| > 1: out of reach."""
    return (x * x + y * y - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)


def first(bad):
    """Flat index of the first true element of `bad` (a bool or an array of them), or None."""
    where = np.flatnonzero(bad)
    return int(where[0]) if where.size else None


def out_of_reach(l1, l2, x, y, index=0):
    """The KinematicsError of the point (x, y) [m] (numbers) out of reach of links l1, l2 [m]."""
    x, y = float(x), float(y)
    distance = math.sqrt(x * x + y * y)
    return KinematicsError(
        f'point ({x:.6g}, {y:.6g}) m is out of reach: its distance {distance:.6g} m is outside '
        f'[{abs(l1 - l2):.6g}, {l1 + l2:.6g}] m', index)


def inverse(l1, l2, x, y, elbow=1.0):
    """Link angles (q1, q2) [rad] that put the tip at (x, y) [m]; `elbow` is the sign of q2."""
    x, y = np.broadcast_arrays(x, y)
    cos_q2 = elbow_cosine(l1, l2, x, y)
    k = first(~(np.abs(cos_q2) <= 1.0))
    if k is not None:
        raise out_of_reach(l1, l2, float(x.flat[k]), float(y.flat[k]), k)
    q2 = np.copysign(np.arccos(cos_q2), elbow)
    q1 = np.arctan2(y, x) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
    return q1[()], q2[()]


def jacobian(l1, l2, q1, q2):
    """Tip Jacobian d(x, y)/d(q1, q2) as ((J11, J12), (J21, J22)) [m/rad]."""
    s1, c1 = np.sin(q1), np.cos(q1)
    s12, c12 = np.sin(q1 + q2), np.cos(q1 + q2)
    return ((-l1 * s1 - l2 * s12, -l2 * s12), (l1 * c1 + l2 * c12, l2 * c12))


def cos_sin_jets(phi):
    """Jets of cos φ and sin φ up to the order of the jet `phi` = (φ, φ̇, φ̈, φ⃛, φ⁗), order ≤ 4."""
    order = len(phi) - 1
    p0 = phi[0]
    p1, p2, p3, p4 = (*phi[1:], 0.0, 0.0, 0.0, 0.0)[:4]
    c, s = np.cos(p0), np.sin(p0)
    p1s = p1 * p1
    cos_jet = (c, -s * p1, -c * p1s - s * p2, s * p1s * p1 - 3.0 * c * p1 * p2 - s * p3,
               c * p1s * p1s + 6.0 * s * p1s * p2 - 3.0 * c * p2 * p2 - 4.0 * c * p1 * p3 - s * p4)
    sin_jet = (s, c * p1, -s * p1s + c * p2, -c * p1s * p1 - 3.0 * s * p1 * p2 + c * p3,
               s * p1s * p1s - 6.0 * c * p1s * p2 - 3.0 * s * p2 * p2 - 4.0 * s * p1 * p3 + c * p4)
    return cos_jet[:order + 1], sin_jet[:order + 1]


def forward_jet(l1, l2, q1_jet, q2_jet):
    """Jets of the tip (x, y) from jets of q1 and q2 of the same order (≤ 4)."""
    q12_jet = tuple(a + b for a, b in zip(q1_jet, q2_jet))
    c1, s1 = cos_sin_jets(q1_jet)
    c12, s12 = cos_sin_jets(q12_jet)
    x_jet = tuple(l1 * a + l2 * b for a, b in zip(c1, c12))
    y_jet = tuple(l1 * a + l2 * b for a, b in zip(s1, s12))
    return x_jet, y_jet


def inverse_jet(l1, l2, x_jet, y_jet, elbow=1.0):
    """Jets (q1, q2) up to the order of the tip jets (≤ 4) by analytic inverse kinematics.

    Order n solves J·q⁽ⁿ⁾ = x⁽ⁿ⁾ − R⁽ⁿ⁾, where R⁽ⁿ⁾ is the n-th derivative of the forward
    kinematics with q⁽ⁿ⁾ set to zero: the recursion J·q̈ = ẍ − J̇·q̇, J·q⃛ = x⃛ − J̈·q̇ − 2·J̇·q̈, …
    """
    q1, q2 = inverse(l1, l2, x_jet[0], y_jet[0], elbow)
    (j11, j12), (j21, j22) = jacobian(l1, l2, q1, q2)
    det = j11 * j22 - j12 * j21  # = l1·l2·sin q2
    k = first(det == 0.0)
    if k is not None:
        raise KinematicsError(f'the arm is singular at q2 = {float(np.ravel(q2)[k])!r} rad '
                              '(sin q2 = 0)', k)
    q1_jet, q2_jet = [q1], [q2]
    for n in range(1, len(x_jet)):
        rx, ry = forward_jet(l1, l2, (*q1_jet, 0.0), (*q2_jet, 0.0))
        bx = x_jet[n] - rx[n]
        by = y_jet[n] - ry[n]
        q1_jet.append((j22 * bx - j12 * by) / det)
        q2_jet.append((j11 * by - j21 * bx) / det)
    return tuple(q1_jet), tuple(q2_jet)
