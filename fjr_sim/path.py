"""Desired tip path (polynomials per axis) and its joint reference up to the 4th derivative."""

import math
from typing import NamedTuple

from fjr_sim.clock import sample_count, sample_time
from fjr_sim.kinematics import KinematicsError, inverse, inverse_jet

ORDER = 4  # link_fl needs q⁗_d


class PathError(ValueError):
    """The desired path leaves the workspace or comes too close to the elbow singularity."""


class JointReference(NamedTuple):
    """Desired link angles and derivatives at one time, each a (joint 1, joint 2) pair."""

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
    value = 0.0
    for c in reversed(coefficients):
        value = value * t + c
    return value


class DesiredPath:
    """The path of a PathSpec for an arm with link lengths l1, l2 [m]."""

    def __init__(self, spec, robot):
        self.spec = spec
        self.l1, self.l2 = robot.l1, robot.l2
        self.elbow = 1.0 if spec.elbow == 'positive' else -1.0
        self._x = _derivative_coefficients(spec.x, ORDER)
        self._y = _derivative_coefficients(spec.y, ORDER)

    def tip(self, t):
        """Desired tip (x, y) [m] at time t [s]."""
        return _horner(self._x[0], t), _horner(self._y[0], t)

    def tip_jet(self, t):
        """Jets of the desired tip x and y at t: (value, 1st … 4th derivative) [m, m/s, …]."""
        return (tuple(_horner(c, t) for c in self._x), tuple(_horner(c, t) for c in self._y))

    def reference(self, t):
        """Joint reference at t [s] by analytic inverse kinematics; raises PathError off reach."""
        x_jet, y_jet = self.tip_jet(t)
        try:
            q1, q2 = inverse_jet(self.l1, self.l2, x_jet, y_jet, self.elbow)
        except KinematicsError as error:
            raise PathError(f'desired path at t = {t:.6g} s: {error}') from error
        return JointReference(*zip(q1, q2))

    def validate(self, period_ns):
        """Refuse a path that leaves the workspace or nears the singularity at any sample.

        Checks every control sample of [0, T]; the error names the first bad time and point.
        """
        margin = self.spec.singularity_margin
        for k in range(sample_count(self.spec.duration, period_ns) + 1):
            t = sample_time(k, period_ns)
            x, y = self.tip(t)
            try:
                q2 = inverse(self.l1, self.l2, x, y, self.elbow)[1]
            except KinematicsError as error:
                raise PathError(f'desired path at t = {t:.6g} s: {error}') from error
            if abs(math.sin(q2)) <= margin:
                raise PathError(
                    f'desired path at t = {t:.6g} s, point ({x:.6g}, {y:.6g}) m: |sin q2| = '
                    f'{abs(math.sin(q2)):.4g} is not above path.singularity_margin = {margin:g} '
                    '(too close to the elbow singularity)')
            self.reference(t)
