"""Numerical inverse kinematics of a tool-pose task on any arm, with exact joint derivatives.

A Cartesian task constrains m of the six coordinates of `tip_frame` in the base frame,

    c(q) = (x, y, z, roll, pitch, yaw),      R(q) = Rz(yaw)·Ry(pitch)·Rx(roll),

the position of the frame's origin [m] and its fixed-axis angles [rad] (URDF's rpy), each to a
given function of time x_d(t). With m = n joints the joint path solves c(q) = x_d. With m < n the
redundancy is resolved by the joint angles closest to the seed q_s (path.seed_q):

    q(t) = argmin ½·|q − q_s|²  subject to  c(q) = x_d(t),

whose stationarity conditions are G(q, λ) = [q − q_s − Jᵀ·λ; c(q) − x_d] = 0 (J = ∂c/∂q). Where
q_s is itself on the path this is the least joint speed, q̇ = J⁺·ẋ_d; elsewhere the curvature
of the constraint adds a pull toward q_s. The path q(t) is a smooth function of x_d(t), so its
derivatives are exact. An arm with more constrained coordinates than joints is refused by the
caller (fjr_sim.path.TaskPath).

Solving, with z = q (m = n) or z = (q, λ): q(0) by damped least squares from q_s (for m < n then
down the distance to q_s along the self-motion, to a nearest point), then Newton on G; each
later sample by NEWTON_STEPS Newton steps from the quadratic extrapolation of the three samples
before it (warm start), CHUNK samples per call of compiled code; samples whose residual is
still above TOLERANCE get POLISH_STEPS more. λ is the least-squares multiplier of q,
(J·Jᵀ)⁻¹·J·(q − q_s), exact at a solution. Derivatives: the k-th time derivative of G along the
path is linear in z⁽ᵏ⁾ with the matrix A = ∂G/∂z, so

    A·z⁽ᵏ⁾ = [0; x_d⁽ᵏ⁾] − (the k-th derivative of G with z⁽ᵏ⁾ set to zero),   k = 1 … 4,

the recursion fjr_sim.kinematics writes by hand for the planar arm (docs/design.md §1), here
from casadi.jtimes (forward mode) on G, exactly.

The tests every sample must pass (path.singularity_margin μ; fjr_sim.path.TaskPath refuses the
path at the first that fails, with `TaskSolver.measures`' values there):
- regular: σ_min(W·J) > μ, the smallest singular value of W·J, J the constrained Jacobian and
  W = 1/L on its position rows (L the arm's reach, `ArmPose.reach`), 1 on its angle rows: a tip
  motion of L counts as one radian of turning. It is 0 exactly where the arm cannot move along
  some combination of the constrained coordinates (a singular pose).
- |cos pitch| > μ of the tip frame when roll or yaw is constrained: at 0 they are not defined
  (the fixed-axis angles' own singularity).
- nearest (m < n): the least eigenvalue of the Hessian of the Lagrangian, I − Σ λ_i·∇²c_i, on
  the null space of J above μ: the rule's q is a strict nearest point there; at 0 the nearest
  point branches and its derivatives are not defined.
Both eigenvalue tests run in the compiled code as positive definiteness of a matrix minus μ
(the pivots of its L·D·Lᵀ factorization), at every sample.
"""

import functools
import hashlib
import math
from typing import NamedTuple

from adam.casadi import KinDynComputations
import casadi as ca
import numpy as np

from fjr_sim.compiled import BufferedCall, compiled
from fjr_sim.coordinates import ANGLES, COORDINATES

ORDER = 4  # link_fl needs q⁗_d
CHUNK = 250  # samples per compiled call (a path's last, partial call computes the rest padded)
BASE = 10  # mapaccum's unrolling base, as the trial engine's
NEWTON_STEPS = 1  # per sample, from the extrapolation of the three samples before
MAX_WEIGHT = 20.0  # largest extrapolation weight used (equal steps: 3) [-]
POLISH_STEPS = 8  # more Newton steps for a sample whose residual is above TOLERANCE
TOLERANCE = 1e-12  # largest residual of a solved sample [m, rad] (per metre of reach)
START_STEPS = 200  # damped least-squares and Newton steps from q_s to the path's start
START_STEP_RAD = 0.5  # largest joint step of the damped least squares [rad]
DESCENT_STEPS = 2000  # steps down the distance to the seed (m < n), from the pose's start
DESCENT_STOP_RAD = 1e-6  # the null-space offset at which Newton takes over [rad]
PROBES = 8  # seeded random configurations that find the coordinates an arm cannot move
PROBE_SEED = 20250117
IMMOVABLE = 1e-9  # largest |∂c_i/∂q| of a coordinate the arm cannot move [m/rad, rad/rad]


def _fixed_axis_angles(R):
    """(roll, pitch, yaw) [rad] of a rotation matrix R = Rz(yaw)·Ry(pitch)·Rx(roll), and cos pitch.

    pitch ∈ [−π/2, π/2]; roll and yaw in (−π, π].
    """
    cos_pitch = ca.sqrt(R[0, 0] ** 2 + R[1, 0] ** 2)
    return (ca.atan2(R[2, 1], R[2, 2]), ca.atan2(-R[2, 0], cos_pitch),
            ca.atan2(R[1, 0], R[0, 0])), cos_pitch


def wrapped(d):
    """An angle difference d [rad] wrapped into (−π, π] (numpy or CasADi)."""
    if isinstance(d, (ca.SX, ca.MX)):
        return ca.atan2(ca.sin(d), ca.cos(d))
    return np.arctan2(np.sin(d), np.cos(d))


class ArmPose:
    """The tip frame's pose c(q) and rotation R(q) of a chain, symbolic and compiled."""

    def __init__(self, chain):
        self.chain, self.n = chain, chain.n
        n = self.n
        kd = KinDynComputations(chain.text, list(chain.joints))
        q = ca.SX.sym('q', n)
        base = ca.SX.eye(4)
        T = kd.forward_kinematics(chain.tip_frame, base, q)
        R = T[:3, :3]
        angles, self.cos_pitch = _fixed_axis_angles(R)
        self.q = q
        self.c = ca.vertcat(T[:3, 3], *angles)
        origins = [kd.forward_kinematics(link, base, q)[:3, 3]
                   for link in (*chain.links, chain.tip_frame)]
        self.reach = _reach(ca.Function('origins', [q], [ca.horzcat(*origins)])(np.zeros(n)))
        frame = ca.Function('frame', [q], [ca.densify(ca.vertcat(T[:3, 3],
                                                                 ca.reshape(R.T, 9, 1)))])
        desired = ca.SX.sym('desired', 3, 3)  # R_d, row by row
        M = desired.T @ R
        skew = ca.vertcat(M[2, 1] - M[1, 2], M[0, 2] - M[2, 0], M[1, 0] - M[0, 1])
        angle = ca.Function('angle', [q, ca.reshape(desired.T, 9, 1)], [ca.atan2(
            0.5 * ca.norm_2(skew), 0.5 * (ca.trace(M) - 1.0))], {'cse': True})
        Q, D = ca.MX.sym('Q', n, CHUNK), ca.MX.sym('D', 9, CHUNK)
        tag = _tag(chain)
        self._frames = BufferedCall(compiled(ca.Function(
            f'fjr_tip_frames_n{n}_{tag}', [Q], [frame.map(CHUNK)(Q)])))
        self._angles = BufferedCall(compiled(ca.Function(
            f'fjr_tip_angles_n{n}_{tag}', [Q, D], [angle.map(CHUNK)(Q, D)])))
        self._pose = ca.Function('pose', [q], [self.c, ca.jacobian(self.c, q)])

    def pose(self, q):
        """(c (6), ∂c/∂q (6 × n)) at link angles q [rad]."""
        c, J = self._pose(np.asarray(q, dtype=float))
        return np.asarray(c.full()).reshape(-1), np.asarray(J.full())

    def frames(self, qs):
        """Positions (k × 3) [m] and rotations (k × 3 × 3) of the tip frame at qs (k × n)."""
        qs = np.asarray(qs, dtype=float).reshape(-1, self.n)
        out = np.empty((len(qs), 12))
        for start in range(0, len(qs), CHUNK):
            block = qs[start:start + CHUNK]
            out[start:start + len(block)] = self._frames(_padded(block.T))[0].T[:len(block)]
        return out[:, :3], out[:, 3:].reshape(-1, 3, 3)

    def orientation_errors(self, qs, desired):
        """The angle [rad] of the tip frame's rotation at qs (k × n) from `desired` (k × 3 × 3).

        θ = atan2(|vee(M − Mᵀ)|/2, (tr M − 1)/2) with M = R_dᵀ·R: accurate for small angles too.
        """
        qs = np.asarray(qs, dtype=float).reshape(-1, self.n)
        flat = np.asarray(desired, dtype=float).reshape(-1, 9)
        out = np.empty(len(qs))
        for start in range(0, len(qs), CHUNK):
            block = slice(start, start + CHUNK)
            count = len(qs[block])
            angles = self._angles(_padded(qs[block].T), _padded(flat[block].T))[0]
            out[block] = angles.reshape(-1)[:count]
        return out

    @functools.cached_property
    def immovable(self):
        """The coordinates (COORDINATES names) the arm cannot move at all.

        Those whose row of ∂c/∂q is below IMMOVABLE at PROBES seeded random configurations
        (z, roll and pitch of a planar arm turning about z): then c_i is constant.
        """
        rng = np.random.default_rng(PROBE_SEED)
        rows = np.zeros(len(COORDINATES))
        for _ in range(PROBES):
            _, J = self.pose(rng.uniform(-math.pi, math.pi, self.n))
            rows = np.maximum(rows, np.max(np.abs(J), axis=1))
        return tuple(c for c, row in zip(COORDINATES, rows) if row <= IMMOVABLE)


def _tag(chain):
    """A short digest of the chain's URDF and tip frame, for the names of its Functions."""
    return hashlib.sha256(f'{chain.text}\0{chain.tip_frame}'.encode()).hexdigest()[:10]


def _reach(origins):
    """L [m]: the sum of the distances between consecutive joint origins and to the tip frame.

    `origins` (3 × (n + 1)): each joint's origin and the tip frame's, in any one configuration
    (each distance is fixed in a link). 1 m for an arm whose joints all sit at one point.
    """
    points = np.asarray(origins.full()).T
    length = float(np.sum(np.linalg.norm(np.diff(points, axis=0), axis=1)))
    return length if length > 0.0 else 1.0


def _padded(block):
    """A (rows × CHUNK) block: the last column repeated past the data (computed, then cut)."""
    if block.shape[1] == CHUNK:
        return block
    pad = np.repeat(block[:, -1:], CHUNK - block.shape[1], axis=1)
    return np.concatenate([block, pad], axis=1)


@functools.lru_cache(maxsize=16)
def arm_pose(chain):
    """The ArmPose of a chain (fjr_sim.urdf.Chain), built once per process."""
    return ArmPose(chain)


class Solution(NamedTuple):
    """The joint path at k samples, and the tests it must pass (module docstring)."""

    jets: np.ndarray  # (5, n, k): q, q̇, q̈, q⃛, q⁗ [rad, rad/s, …]
    residual: np.ndarray  # (k,) largest |G| [m, rad]
    regular: np.ndarray  # (k,) bool: σ_min(W·J) > margin
    cos_pitch: np.ndarray  # (k,) |cos pitch| of the tip frame [-]
    nearest: np.ndarray  # (k,) bool: the reduced Hessian's eigenvalues > margin (all if m = n)


def _pivots(S):
    """The pivots d_j of S = L·D·Lᵀ (symmetric SX, no pivoting): all > 0 iff S is PD.

    S positive definite (PD) has a factorization without pivoting, with every d_j > 0; a
    pivot ≤ 0 (or NaN after one) shows it is not.
    """
    size = S.shape[0]
    L = [[None] * size for _ in range(size)]
    d = []
    for j in range(size):
        d.append(S[j, j] - sum((L[j][k] ** 2 * d[k] for k in range(j)), ca.SX(0)))
        for i in range(j + 1, size):
            L[i][j] = (S[i, j] - sum((L[i][k] * L[j][k] * d[k] for k in range(j)), ca.SX(0))
                       ) / d[j]
    return ca.vertcat(*d)


class TaskSolver:
    """Newton tracking and exact jets of the task constraining `coordinates` (COORDINATES names).

    `coordinates` are in COORDINATES order, at most n of them and none the arm cannot move.
    """

    def __init__(self, pose, coordinates):
        n, m = pose.n, len(coordinates)
        self.pose, self.n, self.m = pose, n, m
        self.coordinates = coordinates
        self.redundant = m < n
        rows = [COORDINATES.index(c) for c in coordinates]
        angular = [c in ANGLES for c in coordinates]
        self.tolerance = TOLERANCE * max(1.0, pose.reach)
        q, seed, x = pose.q, ca.SX.sym('seed', n), ca.SX.sym('x', m)
        c = pose.c[rows]
        J = ca.jacobian(c, q)
        diff = ca.vertcat(*[wrapped(c[i] - x[i]) if angular[i] else c[i] - x[i]
                            for i in range(m)])
        if self.redundant:
            lam = ca.SX.sym('lam', m)
            z = ca.vertcat(q, lam)
            first = q - seed - J.T @ lam
            G0, G = ca.vertcat(first, c), ca.vertcat(first, diff)
            start = ca.vertcat(q, ca.solve(J @ J.T, J @ (q - seed)))  # z of q: λ(q)
        else:
            z, G0, G, start = q, c, diff, q
        A = ca.jacobian(G0, z)
        step = ca.Function('step', [z, x, seed], [z - ca.solve(A, G)])
        of_q = ca.Function('of_q', [q, seed], [start])
        WJ = ca.diag(ca.DM([1.0 if a else 1.0 / pose.reach for a in angular])) @ J
        H = A[:n, :n] if self.redundant else ca.SX.eye(n)
        self._local = ca.Function('local', [q, x], [diff, J])
        self._step, self._of_q = step, of_q
        self._residual = ca.Function('residual', [z, x, seed], [ca.mmax(ca.fabs(G))])
        self._measures = ca.Function('measures', [q, seed], ca.Function(
            'kkt', [z, seed], [WJ, H])(of_q(q, seed), seed))
        name = f'n{n}_{"_".join(coordinates)}_{_tag(pose.chain)}'
        self._track = BufferedCall(compiled(self._track_definition(step, of_q, name)))
        self._polish = BufferedCall(compiled(self._polish_definition(step, of_q, name)))
        self._jets = BufferedCall(compiled(self._jets_definition(
            z, G0, G, A, WJ, H, x, seed, of_q, name)))

    def _track_definition(self, step, of_q, name):
        """CHUNK samples: q_k by Newton from w_k · (q_{k−1}, q_{k−2}, q_{k−3})."""
        n, m = self.n, self.m
        carry, x, w, seed = (ca.SX.sym('carry', 3 * n), ca.SX.sym('x', m), ca.SX.sym('w', 3),
                             ca.SX.sym('seed', n))
        q_pred = w[0] * carry[:n] + w[1] * carry[n:2 * n] + w[2] * carry[2 * n:]
        z = of_q(q_pred, seed)
        for _ in range(NEWTON_STEPS):
            z = step(z, x, seed)
        q = ca.densify(z[:n])
        body = ca.Function('body', [carry, x, w, seed], [ca.vertcat(q, carry[:2 * n]), q],
                           {'cse': True})
        accumulate = body.mapaccum('accumulate', CHUNK, 1, {'base': BASE})
        C0, X, W, S = (ca.MX.sym('carry', 3 * n), ca.MX.sym('X', m, CHUNK),
                       ca.MX.sym('W', 3, CHUNK), ca.MX.sym('seed', n))
        _, Q = accumulate(C0, X, W, ca.repmat(S, 1, CHUNK))
        return ca.Function(f'fjr_ik_track_{name}', [C0, X, W, S], [Q])

    def _polish_definition(self, step, of_q, name):
        """CHUNK samples: one Newton step from each q."""
        n, m = self.n, self.m
        q, x, seed = ca.SX.sym('q', n), ca.SX.sym('x', m), ca.SX.sym('seed', n)
        one = ca.Function('one', [q, x, seed], [ca.densify(step(of_q(q, seed), x, seed)[:n])],
                          {'cse': True})
        Q, X, S = ca.MX.sym('Q', n, CHUNK), ca.MX.sym('X', m, CHUNK), ca.MX.sym('seed', n)
        return ca.Function(f'fjr_ik_polish_{name}', [Q, X, S],
                           [one.map(CHUNK)(Q, X, ca.repmat(S, 1, CHUNK))])

    def _jets_definition(self, z, G0, G, A, WJ, H, x, seed, of_q, name):
        """CHUNK samples: (q⁽¹⁾ … q⁽⁴⁾, the two tests' pivots, cos pitch, residual).

        Tests at margin μ: W·J·Jᵀ·W − μ²·I positive definite (σ_min > μ), and (m < n) the
        reduced Hessian minus μ·I: P·H·P + (1 + μ)·(I − P) − μ·I with P = I − J⁺·J, whose
        eigenvalues are the reduced Hessian's and 1 (module docstring).
        """
        n, m = self.n, self.m
        width = z.shape[0]
        derivatives = [ca.SX.sym(f'z{k}', width) for k in range(1, ORDER + 1)]
        series = [G0]
        for k in range(1, ORDER + 1):
            series.append(ca.jtimes(series[-1], ca.vertcat(z, *derivatives[:k - 1]),
                                    ca.vertcat(*derivatives[:k])))
        X = ca.SX.sym('X', m, ORDER + 1)
        padding = ca.SX.zeros(width - m)
        found = []
        for k in range(1, ORDER + 1):
            rest = ca.substitute(series[k], ca.vertcat(*derivatives[:k]),
                                 ca.vertcat(*found, ca.SX.zeros(width)))
            found.append(ca.solve(A, ca.vertcat(padding, X[:, k]) - rest))
        margin = ca.SX.sym('margin')
        tests = [_pivots(WJ @ WJ.T - margin ** 2 * ca.SX.eye(m))]
        if self.redundant:
            J = WJ  # the null space of W·J is J's
            P = ca.SX.eye(n) - J.T @ ca.solve(J @ J.T, J)
            S = P @ (0.5 * (H + H.T)) @ P + (1.0 + margin) * (ca.SX.eye(n) - P)
            tests.append(_pivots(S - margin * ca.SX.eye(n)))
        outputs = [ca.vertcat(*[d[:n] for d in found]), ca.vertcat(*tests),
                   self.pose.cos_pitch, ca.mmax(ca.fabs(ca.substitute(G, x, X[:, 0])))]
        body = ca.Function('body', [z, X, seed, margin], [ca.densify(e) for e in outputs])
        q = self.pose.q
        one = ca.Function('one', [q, ca.reshape(X, m * (ORDER + 1), 1), seed, margin],
                          body(of_q(q, seed), X, seed, margin), {'cse': True})
        Q, XX = ca.MX.sym('Q', n, CHUNK), ca.MX.sym('X', m * (ORDER + 1), CHUNK)
        S, M = ca.MX.sym('seed', n), ca.MX.sym('margin')
        return ca.Function(f'fjr_ik_jets_{name}', [Q, XX, S, M], one.map(CHUNK)(
            Q, XX, ca.repmat(S, 1, CHUNK), ca.repmat(M, 1, CHUNK)))

    # --- numbers ---
    def start(self, x0, seed):
        """Link angles q [rad] with c(q) = x0 near `seed` (m < n: the nearest), else None.

        Damped least squares from the seed onto the path's start; for m < n then down the
        distance to the seed along the self-motion (the seed's offset projected on J's null
        space, and back onto the pose), to a nearest point, not a saddle; then Newton on G.
        """
        x0 = np.asarray(x0, dtype=float)
        q = self._onto(np.array(seed, dtype=float), x0)
        if q is not None and self.redundant:
            q = self._nearest(q, x0, np.asarray(seed, dtype=float))
        if q is None:
            return None
        z = np.asarray(self._of_q(q, seed).full()).reshape(-1)
        for _ in range(START_STEPS):
            residual = float(self._residual(z, x0, seed))
            if not math.isfinite(residual):
                return None
            if residual <= self.tolerance:
                return z[:self.n]
            z = np.asarray(self._step(z, x0, seed).full()).reshape(-1)
        return None

    def _onto(self, q, x0):
        """Q moved onto the pose x0 by damped least squares (steps ≤ START_STEP_RAD), or None."""
        for _ in range(START_STEPS):
            r, J = (np.asarray(v.full()) for v in self._local(q, x0))
            r = r.reshape(-1)
            if not (np.all(np.isfinite(r)) and np.all(np.isfinite(J))):
                return None
            if np.max(np.abs(r)) <= self.tolerance:
                return q
            damping = 1e-6 * np.trace(J @ J.T) / self.m
            dq = -J.T @ np.linalg.solve(J @ J.T + damping * np.eye(self.m), r)
            size = np.linalg.norm(dq)
            q = q + (dq if size <= START_STEP_RAD else dq * (START_STEP_RAD / size))
        return None

    def _nearest(self, q, x0, seed):
        """From q on the pose, down |q − seed| along the pose's self-motion; None if lost.

        Each step removes the null-space part of q − seed (at most START_STEP_RAD) and goes
        back onto the pose, until it is below DESCENT_STOP_RAD (Newton finishes from there).
        """
        for _ in range(DESCENT_STEPS):
            J = np.asarray(self._local(q, x0)[1].full())
            offset = q - seed
            step = offset - J.T @ np.linalg.lstsq(J.T, offset, rcond=None)[0]
            size = np.linalg.norm(step)
            if size <= DESCENT_STOP_RAD:
                return q
            q = self._onto(q - (step if size <= START_STEP_RAD else
                               step * (START_STEP_RAD / size)), x0)
            if q is None:
                return None
        return q

    def solve(self, anchor, times, x_jets, seed, margin):
        """The Solution at `times` (increasing, none before the anchor) from a solved sample.

        `anchor` = (t_a [s], its jet (5 × n)); x_jets (5, m, k): the constrained coordinates
        and their derivatives at `times`; `margin` the tests' μ (path.singularity_margin).
        """
        q = self._tracked(anchor, times, x_jets[0], seed)
        out = self._evaluate(q, x_jets, seed, margin)
        for _ in range(POLISH_STEPS):
            bad = np.flatnonzero(~(out[3] <= self.tolerance))
            if not bad.size:
                break
            q[:, bad] = self._chunked(q[:, bad], x_jets[0][:, bad], seed)
            again = self._evaluate(q[:, bad], x_jets[:, :, bad], seed, margin)
            for whole, part in zip(out, again):
                whole[..., bad] = part
        D, tests, cos_pitch, residual = out
        jets = np.concatenate([q[None], D.reshape(ORDER, self.n, -1)])
        with np.errstate(invalid='ignore'):
            positive = tests > 0.0
        return Solution(jets, residual, np.all(positive[:self.m], axis=0), cos_pitch,
                        np.all(positive[self.m:], axis=0))

    def measures(self, q, seed):
        """(σ_min(W·J), least reduced Hessian eigenvalue or inf) at link angles q (one sample)."""
        WJ, H = (np.asarray(v.full()) for v in self._measures(q, seed))
        sigma = float(np.linalg.svd(WJ, compute_uv=False)[-1])
        if not self.redundant:
            return sigma, math.inf
        Z = np.linalg.svd(WJ, full_matrices=True)[2][self.m:]
        return sigma, float(np.linalg.eigvalsh(Z @ (0.5 * (H + H.T)) @ Z.T)[0])

    def _tracked(self, anchor, times, x, seed):
        """Link angles (n × k) at `times` by Newton from the extrapolation of the three before.

        Before the first: the anchor's Taylor series at three earlier times, spaced as the
        first step (the anchor itself among them unless it is the first of `times`).
        """
        t_a, jet = anchor
        times = np.asarray(times, dtype=float)
        h = times[0] - t_a
        if h > 0.0:
            history = t_a - h * np.array([2.0, 1.0, 0.0])
        else:
            h = times[1] - times[0] if len(times) > 1 else 1e-3
            history = t_a - h * np.array([3.0, 2.0, 1.0])
        steps = history - t_a
        solved = np.empty((self.n, 3 + len(times)))  # the history, then the samples
        solved[:, :3] = sum(np.outer(jet[i], steps ** i) / math.factorial(i)
                            for i in range(ORDER + 1))
        w = _extrapolation_weights(np.concatenate([history, times]))
        for start in range(0, len(times), CHUNK):
            cols = slice(start, start + CHUNK)
            count = len(times[cols])
            carry = np.concatenate([solved[:, start + 2], solved[:, start + 1],
                                    solved[:, start]])
            Q = self._track(carry, _padded(x[:, cols]), _padded(w[:, cols]), seed)[0]
            solved[:, 3 + start:3 + start + count] = Q[:, :count]
        return solved[:, 3:]

    def _chunked(self, Q, X, seed):
        """One Newton step from each column of Q (n × k) towards X (m × k)."""
        out = np.empty_like(Q)
        for start in range(0, Q.shape[1], CHUNK):
            cols = slice(start, start + CHUNK)
            count = Q[:, cols].shape[1]
            out[:, cols] = self._polish(_padded(Q[:, cols]), _padded(X[:, cols]),
                                        seed)[0][:, :count]
        return out

    def _evaluate(self, q, x_jets, seed, margin):
        """(D (4n × k), test pivots (m or m + n × k), cos pitch (k), residual (k)) at q."""
        k = q.shape[1]
        X = x_jets.reshape(-1, k)  # row j·m + i: order j of coordinate i
        rows = (ORDER * self.n, self.m + (self.n if self.redundant else 0), 1, 1)
        parts = [np.empty((r, k)) for r in rows]
        for start in range(0, k, CHUNK):
            cols = slice(start, start + CHUNK)
            count = q[:, cols].shape[1]
            outs = self._jets(_padded(q[:, cols]), _padded(X[:, cols]), seed, margin)
            for part, o in zip(parts, outs):
                part[:, cols] = o.reshape(part.shape[0], CHUNK)[:, :count]
        return parts[0], parts[1], parts[2][0], parts[3][0]


def _extrapolation_weights(grid):
    """(3 × k) weights of the samples at grid[j+2], grid[j+1], grid[j] predicting grid[j+3].

    Quadratic (Lagrange) extrapolation: (3, −3, 1) for equal steps. Where a step is much
    longer than the span before it (a weight above MAX_WEIGHT) it would amplify the samples'
    rounding, and the prediction is the last sample instead, (1, 0, 0).
    """
    t, t1, t2, t3 = grid[3:], grid[2:-1], grid[1:-2], grid[:-3]
    w = np.array([(t - t2) * (t - t3) / ((t1 - t2) * (t1 - t3)),
                  (t - t1) * (t - t3) / ((t2 - t1) * (t2 - t3)),
                  (t - t1) * (t - t2) / ((t3 - t1) * (t3 - t2))])
    wild = ~(np.max(np.abs(w), axis=0) <= MAX_WEIGHT)
    w[:, wild] = np.array([[1.0], [0.0], [0.0]])
    return w


@functools.lru_cache(maxsize=16)
def task_solver(chain, coordinates):
    """The TaskSolver of a chain and constrained coordinates, built and compiled once."""
    return TaskSolver(arm_pose(chain), coordinates)
