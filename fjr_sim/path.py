"""Desired paths and their joint reference up to the 4th derivative.

`CartesianPath`: tip polynomials x(t), y(t) of a planar two-joint arm, joints by analytic inverse
kinematics. `TaskPath`: the tool pose of any arm (the coordinates a cartesian PathSpec gives, as
polynomials or waypoints), joints by numerical inverse kinematics (fjr_sim.ik). `JointPath`: one
polynomial per joint; `BSplinePath`: one B-spline per joint on shared knots (fjr_dlcc.optimize
writes its optimal path so); the desired tip of both is the forward kinematics of the desired
joint angles. All evaluate whole arrays of times at once (`jets`): a path is checked at every
control sample in blocks, not one sample at a time.
"""

from typing import NamedTuple

import numpy as np
from scipy.interpolate import make_interp_spline

from fjr_sim import bspline, ik
from fjr_sim.clock import sample_blocks
from fjr_sim.coordinates import ANGLES, COORDINATES
from fjr_sim.kinematics import KinematicsError, elbow_cosine, first, inverse_jet, out_of_reach
from fjr_sim.params import ConfigError

ORDER = 4  # link_fl needs q⁗_d
SPLINE_DEGREE = 9  # waypoints: C⁸, with q̇ = q̈ = q⃛ = q⁗ = 0 at both ends
MAX_GAP_S = 0.01  # longest step of the inverse kinematics' continuation between samples [s]
FIXED_TOLERANCE = 1e-9  # a coordinate the arm cannot move: how far the path may differ [m, rad]


class PathError(ValueError):
    """The desired path leaves the workspace or comes too close to a singular pose."""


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

    def reference(self, t, near=None):
        """Joint reference at t [s]; raises PathError where the path is refused.

        `near` = (t_k [s], its 5n jet): a solved sample at or before t, where a numerical
        inverse starts (TaskPath); the analytic paths need none.
        """
        jets = self.jets(np.array([float(t)]), near)[:, :, 0]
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

    def jets(self, t, near=None):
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

    def jets(self, t, near=None):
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


class Targets:
    """x_d(t) of a cartesian PathSpec's coordinates and 4 derivatives: polynomials or waypoints.

    Waypoints are interpolated per coordinate by the spline of degree SPLINE_DEGREE through
    them with its first four derivatives zero at both ends (scipy's make_interp_spline): C⁴ and
    more, so link_fl's q⁗_d is continuous, and at rest where the path starts and ends (the
    springs at their static deflection).
    """

    def __init__(self, spec):
        self.coordinates = spec.coordinates
        if spec.waypoints:
            points = dict(spec.waypoints)
            rest = [(k, 0.0) for k in range(1, ORDER + 1)]
            splines = [make_interp_spline(points['t'], points[c], k=SPLINE_DEGREE,
                                          bc_type=(rest, rest)) for c in self.coordinates]
            self._orders = [[s.derivative(k) if k else s for k in range(ORDER + 1)]
                            for s in splines]
        else:
            self._orders = [[_Polynomial(c) for c in _derivative_coefficients(
                getattr(spec, name), ORDER)] for name in self.coordinates]

    def jets(self, t):
        """(5, m, len(t)): each coordinate and its first four derivatives at the times t [s]."""
        with np.errstate(over='ignore', invalid='ignore'):  # refused by the caller
            return np.array([[f(t) for f in orders] for orders in self._orders]).transpose(
                1, 0, 2)


class _Polynomial:
    def __init__(self, coefficients):
        self.coefficients = coefficients

    def __call__(self, t):
        return np.broadcast_to(_horner(self.coefficients, t), np.shape(t))


def _unit(coordinate):
    return 'rad' if coordinate in ANGLES else 'm'


class TaskPath(_SampledPath):
    """The tool pose of a cartesian PathSpec for the arm `chain`, by numerical IK (fjr_sim.ik).

    The coordinates the spec gives are constrained. One the arm cannot move at all (z of a
    planar arm) must stay at the arm's value and is left out of the inverse kinematics; more
    coordinates than joints are refused. Each sample's joints come from Newton, warm-started
    from the samples before (the last one solved, or `near`; the start from path.seed_q).
    """

    def __init__(self, spec, chain):
        self.spec, self.chain = spec, chain
        self.targets = Targets(spec)
        self.pose = ik.arm_pose(chain)
        n = chain.n
        if len(spec.seed_q) != n:
            raise ConfigError(f'path.seed_q has {len(spec.seed_q)} values; the arm has {n} '
                              f'joints ({", ".join(chain.joints)}): give one angle per joint')
        self.seed = np.array(spec.seed_q)
        given = spec.coordinates
        cannot = self.pose.immovable
        self.fixed = tuple(c for c in given if c in cannot)
        self.free = tuple(c for c in given if c not in cannot)
        values = self.pose.pose(self.seed)[0]
        self._fixed = {c: float(values[COORDINATES.index(c)]) for c in self.fixed}
        if not self.free:
            raise ConfigError(
                f'path.{", path.".join(given)}: the arm cannot move its tip frame in '
                f'{"this coordinate" if len(given) == 1 else "these coordinates"} at all; '
                'give a coordinate it can move')
        if len(self.free) > n:
            raise ConfigError(
                f'the path constrains {len(self.free)} coordinates the arm can move '
                f'({", ".join(self.free)}) but the arm has {n} joints: it cannot follow '
                f'{", ".join(self.free[n:])} as well as {", ".join(self.free[:n])} (leave out '
                f'{len(self.free) - n} of them)')
        self.solver = ik.task_solver(chain, self.free)
        self._columns = [given.index(c) for c in self.free]
        self._start = None  # (0, jet (5 × n)) once solved
        self._last = None  # the last sample solved: (t [s], jet)

    def jets(self, t, near=None):
        """Joint reference (5, n, len(t)) at the increasing times t [s] in [0, T].

        PathError at the first sample whose pose no joint angles near the samples before
        reach, too close to a singular pose, … (fjr_sim.ik's measures), naming its time and pose.
        """
        t = np.asarray(t, dtype=float)
        x = self.targets.jets(t)
        self._check_targets(t, x)
        anchor = self._anchor(t[0], near)
        times, kept = _continued(anchor[0], t)
        X = x if len(times) == len(t) else self.targets.jets(times)
        jets = self._solved(times, X[:, self._columns], anchor)[:, :, kept]
        self._last = (float(t[-1]), jets[:, :, -1].copy())
        return jets

    def desired_tips(self, t, positions):
        """The desired tip (k × 3) [m]: the path's x, y, z where given, else `positions`."""
        tips = np.array(positions, dtype=float)
        x = self.targets.jets(np.asarray(t, dtype=float))[0]
        for row, c in enumerate(self.targets.coordinates):
            if c in ('x', 'y', 'z'):
                tips[:, COORDINATES.index(c)] = x[row]
        return tips

    def _check_targets(self, t, x):
        """PathError at the first time the path is not finite or leaves a fixed coordinate."""
        _finite(x, t, 'the desired pose')
        for row, c in enumerate(self.targets.coordinates):
            if c not in self._fixed:
                continue
            difference = x[0, row] - self._fixed[c]
            if c in ANGLES:
                difference = ik.wrapped(difference)
            k = first(~(np.abs(difference) <= FIXED_TOLERANCE))
            if k is not None:
                raise PathError(
                    f'path.{c} at t = {t[k]:.6g} s is {x[0, row, k]:.6g} {_unit(c)}, but the '
                    f'arm cannot move its tip frame in {c}: it stays at {self._fixed[c]:.6g} '
                    f'{_unit(c)} (give that value, or leave path.{c} out)')

    def _anchor(self, t0, near):
        """The latest solved sample (t [s], 5 × n jet) at or before t0 [s]."""
        found = [self._start_sample()]
        if self._last is not None:
            found.append(self._last)
        if near is not None:
            found.append((float(near[0]), np.asarray(near[1], dtype=float).reshape(
                ORDER + 1, -1)))
        return max((a for a in found if a[0] <= t0), key=lambda a: a[0])

    def _start_sample(self):
        """The solved sample at t = 0, from path.seed_q."""
        if self._start is None:
            t = np.zeros(1)
            x = self.targets.jets(t)
            self._check_targets(t, x)
            X = x[:, self._columns]
            q0 = self.solver.start(X[0, :, 0], self.seed)
            if q0 is None:
                raise PathError(f'desired path at t = 0 s, pose {self._pose_text(x[0, :, 0])}: '
                                'no joint angles near path.seed_q reach it (out of the '
                                'workspace, or a seed_q too far from it)')
            rest = np.vstack([q0, np.zeros((ORDER, self.chain.n))])
            self._start = (0.0, self._solved(t, X, (0.0, rest))[:, :, 0])
        return self._start

    def _solved(self, times, X, anchor):
        """Jets (5, n, k) at `times` from `anchor`; PathError at the first refused sample."""
        margin = self.spec.singularity_margin
        solution = self.solver.solve(anchor, times, X, self.seed, margin)
        bad = {
            'residual': ~(solution.residual <= self.solver.tolerance),
            'singular': ~solution.regular,
            'pitch': (~(solution.cos_pitch > margin) if {'roll', 'yaw'} & set(self.free)
                      else np.zeros(len(times), dtype=bool)),
            'nearest': ~solution.nearest,
            'finite': ~np.isfinite(solution.jets).all(axis=(0, 1)),
        }
        firsts = {kind: first(flags) for kind, flags in bad.items()}
        found = [(k, i, kind) for i, (kind, k) in enumerate(firsts.items()) if k is not None]
        if not found:
            return solution.jets
        k, _, kind = min(found)
        where = (f'desired path at t = {times[k]:.6g} s, pose '
                 f'{self._pose_text(self.targets.jets(times[k:k + 1])[0, :, 0])}')
        q = solution.jets[0, :, k]
        if kind == 'residual':
            raise PathError(f'{where}: no joint angles near those of the sample before reach '
                            'it (out of the workspace?)')
        if kind == 'finite':
            raise PathError(f'{where}: the joint reference is not finite')
        sigma, curvature = self.solver.measures(q, self.seed)
        if kind == 'singular':
            raise PathError(
                f'{where}: too close to a singular pose (q = {_angles(q)} rad): the smallest '
                f"singular value of the constrained Jacobian (position rows over the arm's "
                f'reach {self.pose.reach:.4g} m) is {sigma:.4g}, not above '
                f'path.singularity_margin = {margin:g}')
        if kind == 'pitch':
            raise PathError(
                f'{where}: |cos pitch| = {solution.cos_pitch[k]:.4g} is not above '
                f'path.singularity_margin = {margin:g} (at pitch = ±90° roll and yaw are not '
                'defined)')
        raise PathError(
            f'{where}: the joint angles nearest to path.seed_q are not a strict nearest point '
            f'there (q = {_angles(q)} rad; the least eigenvalue of the reduced Hessian is '
            f'{curvature:.4g}, not above path.singularity_margin = {margin:g}): the redundancy '
            'rule branches')

    def _pose_text(self, values):
        """'(x = 0.5 m, yaw = 0.1 rad)' of the given coordinates' values."""
        return '(' + ', '.join(f'{c} = {v:.6g} {_unit(c)}'
                               for c, v in zip(self.targets.coordinates, values)) + ')'


def _continued(t_a, t):
    """(times, where t is in them): t with samples every MAX_GAP_S across its longer steps.

    The inverse kinematics warm-starts each sample from the ones before; from the anchor at
    t_a [s] to t[0] and between samples of t further apart it steps at most MAX_GAP_S.
    """
    grid = np.concatenate([[t_a], t])
    wide = np.flatnonzero(np.diff(grid) > MAX_GAP_S)
    if not wide.size:
        return t, slice(None)
    pieces, start = [], 0
    for i in wide:  # the step from grid[i] to grid[i + 1] = t[i], in equal steps
        steps = int(np.ceil((grid[i + 1] - grid[i]) / MAX_GAP_S))
        pieces += [t[start:i], np.linspace(grid[i], grid[i + 1], steps + 1)[1:-1]]
        start = i
    times = np.concatenate([*pieces, t[start:]])
    return times, np.searchsorted(times, t)


def _angles(q):
    return '(' + ', '.join(f'{v:.4g}' for v in q) + ')'
