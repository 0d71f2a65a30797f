"""Desired paths and their joint reference up to the 4th derivative.

`cartesian`: tip polynomials x(t), y(t) of a planar two-joint arm, joints by analytic inverse
kinematics. `joint`: one polynomial per joint; `bspline`: one B-spline per joint on shared
knots (fjr_dlcc.optimize writes its optimal path so); the desired tip of both is the forward
kinematics of the desired joint angles. All evaluate whole arrays of times at once (`jets`): a
path is checked at every control sample in blocks of numpy operations, not one at a time.
"""

from typing import NamedTuple

import numpy as np

from fjr_sim import bspline
from fjr_sim.clock import sample_blocks
from fjr_sim.kinematics import KinematicsError, elbow_cosine, first, inverse_jet, out_of_reach

ORDER = 4  # link_fl needs q⁗_d


class PathError(ValueError):
    """The desired path leaves the workspace or comes too close to the elbow singularity."""


class JointReference(NamedTuple):
    """Desired link angles and derivatives at one time, each a tuple of one value per joint."""

    q: tuple  # [rad]
    dq: tuple  # [rad/s]
    ddq: tuple  # [rad/s²]
    d3q: tuple  # [rad/s³]
    d4q: tuple  # [rad/s⁴]


def _derivative_coefficients(coefficients, order):
    """Coefficient lists (ascending powers) of the polynomial and its first `order` derivatives."""
    out = [tuple(coefficients)]
    for _ in range(order):
        c = out[-1]
        out.append(tuple(i * c[i] for i in range(1, len(c))) or (0.0,))
    return out


def _horner(coefficients, t):
    """The polynomial at t [s] (a number or an array)."""
    value = 0.0
    for c in reversed(coefficients):
        value = value * t + c
    return value


class _SampledPath:
    """What both paths share: the reference at one time and the check of every sample."""

    def reference(self, t):
        """Joint reference at t [s]; raises PathError where the path is refused."""
        jets = self.jets(np.array([float(t)]))[:, :, 0]
        return JointReference(*(tuple(order) for order in jets.tolist()))

    def validate(self, period_ns):
        """Refuse the path at the first control sample of [0, T] where `jets` refuses it.

        Checked in blocks of samples (nothing kept); ConfigError first if the path has more
        than path.max_samples samples.
        """
        for _, t in sample_blocks(self.spec.duration, period_ns, self.spec.max_samples):
            self.jets(t)


def _finite(jets, t, what):
    """`jets` (5, n, len(t)), or PathError naming the first time t [s] where one is not finite."""
    k = first(~np.isfinite(jets).all(axis=(0, 1)))
    if k is not None:
        raise PathError(f'{what} at t = {t[k]:.6g} s is not finite')
    return jets


class CartesianPath(_SampledPath):
    """The tip path of a PathSpec for a planar two-joint arm with link lengths (l1, l2) [m]."""

    def __init__(self, spec, lengths):
        self.spec = spec
        self.l1, self.l2 = lengths
        self.elbow = 1.0 if spec.elbow == 'positive' else -1.0
        self._x = _derivative_coefficients(spec.x, ORDER)
        self._y = _derivative_coefficients(spec.y, ORDER)

    def tip(self, t):
        """Desired tip (x, y, 0) [m] at time t [s] (x and y arrays for an array t)."""
        return _horner(self._x[0], t), _horner(self._y[0], t), 0.0

    def tip_jet(self, t):
        """Jets of the desired tip x and y at t: (value, 1st … 4th derivative) [m, m/s, …]."""
        return (tuple(_horner(c, t) for c in self._x), tuple(_horner(c, t) for c in self._y))

    def jets(self, t):
        """Joint reference (5, 2, len(t)) at the times t [s] (array), by inverse kinematics.

        PathError at the first time out of reach, with |sin q2| not above
        path.singularity_margin, or with a jet that is not finite; it names the time and point.
        """
        with np.errstate(over='ignore', invalid='ignore'):  # what overflows is refused below
            x_jet, y_jet = self.tip_jet(t)
            x, y = x_jet[0], y_jet[0]
            cos_q2 = elbow_cosine(self.l1, self.l2, x, y)
            reachable = np.abs(cos_q2) <= 1.0
            sin_q2 = np.abs(np.sin(np.copysign(np.arccos(cos_q2), self.elbow)))
            margin = self.spec.singularity_margin
            k = first(~reachable | (sin_q2 <= margin))
            good = slice(None) if k is None else slice(0, k)  # the samples before the first bad
            try:
                q1_jet, q2_jet = inverse_jet(self.l1, self.l2, tuple(v[good] for v in x_jet),
                                             tuple(v[good] for v in y_jet), self.elbow)
            except KinematicsError as error:
                raise PathError(f'desired path at t = {t[error.index]:.6g} s: {error}') from error
        jets = _finite(np.array([q1_jet, q2_jet]).transpose(1, 0, 2), t[good],
                       'the joint reference of the desired path')
        if k is None:
            return jets
        where = f'desired path at t = {t[k]:.6g} s'
        if not reachable[k]:
            raise PathError(f'{where}: {out_of_reach(self.l1, self.l2, x[k], y[k])}')
        raise PathError(
            f'{where}, point ({x[k]:.6g}, {y[k]:.6g}) m: |sin q2| = {sin_q2[k]:.4g} is not above '
            f'path.singularity_margin = {margin:g} (too close to the elbow singularity)')


class JointPath(_SampledPath):
    """The joint path of a PathSpec: q_d,i(t) polynomials for the joints `joints`, in order."""

    def __init__(self, spec, joints):
        self.spec = spec
        self._q = [_derivative_coefficients(c, ORDER) for c in spec.joint_coefficients(joints)]

    def jets(self, t):
        """Joint reference (5, n, len(t)) at the times t [s] (array); PathError if not finite."""
        with np.errstate(over='ignore', invalid='ignore'):  # refused by _finite
            jets = np.array([[_horner(q[k], t) for q in self._q] for k in range(ORDER + 1)])
        return _finite(jets, t, 'desired joint path')


class BSplinePath(_SampledPath):
    """The bspline path of a PathSpec: a B-spline on path.knots per joint of `joints`, in order."""

    def __init__(self, spec, joints):
        self.spec = spec
        self.knots = np.array(spec.knots)
        self.coefficients = np.array(spec.joint_coefficients(joints))  # (n, ncp) [rad]
        self.degree = len(self.knots) - self.coefficients.shape[1] - 1

    def jets(self, t):
        """Joint reference (5, n, len(t)) at the times t [s] (array); PathError if not finite."""
        with np.errstate(over='ignore', invalid='ignore'):  # refused by _finite
            jets = bspline.evaluate(self.knots, self.degree, self.coefficients, t, ORDER)
        return _finite(jets, t, 'desired joint path')
