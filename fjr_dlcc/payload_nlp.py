"""The largest payload of a rest-to-rest task as an NLP, solved by IPOPT through casadi.Opti.

    maximize m   over the spline coefficients c and m ≥ 0
    subject to   −(1 − δ) ≤ u_k(c, m) ≤ 1 − δ   every control period k and joint (eq. 9)
                 −(1 − δ) ≤ u_k(c, 0) ≤ 1 − δ   the same unloaded
                 |g(q_start, m)|, |g(q_end, m)| ≤ (1 − δ)·τs   (holding torques at rest,
                                                  a bound on m: they are affine in it)

(fjr_dlcc.flat_band gives u; δ is the band margin fjr_dlcc.optimize tightens until the replay
in the plant passes). u is affine in m at a fixed path (the parameter vector is), so the band at
m and at 0 holds at every payload between: the path carries any payload up to m, as a DLCC
means, not m alone. (Without the unloaded rows a gravity arm's optimum can lean on the payload's
weight: the vertical 3-joint arm's uses 1.51 of its band unloaded.)

The band is a semi-infinite constraint sampled at every control period
(8,000 of them for 8 s at 1 kHz) while the path has a few hundred degrees of freedom, and
IPOPT's linear algebra slows down steeply with the rows (about 3 s per iteration at 16,000
here). So the NLP is solved by exchange: on a working set of periods (a uniform grid and the
local maxima of |u|), then the band is checked at every period and the local maxima that come
within NEAR of the bound are added, until no period violates it. The last solve is a relaxation
of the full problem whose optimum is feasible for it, hence its optimum; its KKT point is the
full problem's, with zero multipliers for the periods left out (`kkt_residuals` checks this on
every period).

`least_band_use` solves min ρ s.t. |u_k| ≤ ρ at no payload the same way: a task is feasible in
its duration iff ρ ≤ 1 − δ (it gives the start when the polynomial is infeasible, and the
smallest feasible duration by bisection on the sample count).
"""

import time
from typing import NamedTuple

import casadi as ca
import numpy as np

from fjr_dlcc.flat_band import FlatBand
from fjr_dlcc.nlp_callbacks import ExactConstraints
from fjr_sim import bspline

NEAR = 0.001  # local maxima of |u| within this of the bound join the working set [-]
FEASIBILITY = 1e-8  # the band may be exceeded by this at a period left out [-]
MAX_ROUNDS = 40
GRID_PER_COEFFICIENT = 4  # periods of the first working set per spline coefficient [-]
IPOPT = {'ipopt.tol': 1e-6, 'ipopt.constr_viol_tol': 1e-8, 'ipopt.max_iter': 1000,
         'ipopt.mumps_pivot_order': 0,  # AMD: 15-50 % faster here than MUMPS's own choice
         'ipopt.print_level': 0, 'ipopt.sb': 'yes', 'print_time': False}
WARM = {'ipopt.warm_start_init_point': 'yes', 'ipopt.mu_init': 1e-7,
        'ipopt.warm_start_bound_push': 1e-9, 'ipopt.warm_start_mult_bound_push': 1e-9}
SOLVED = ('Solve_Succeeded', 'Solved_To_Acceptable_Level')


def unloaded(x):
    """The same path as x, with no payload."""
    x = np.array(x, dtype=float)
    x[-1] = 0.0
    return x


class Problem:
    """A task's transcription: q_start → q_end [rad] in samples·period_ns, B-spline of `degree`.

    `arm` is the symbolic model, `p0` and `p1` its parameter vectors at 0 and 1 kg, `motor`
    [tau_stall (n), w_noload (n)]; the knots split [0, T] into `segments` equal spans.
    """

    def __init__(self, arm, p0, p1, motor, q_start, q_end, segments, degree, period_ns,
                 samples):
        self.duration = samples * period_ns / 1e9
        self.segments, self.degree, self.period_ns, self.samples = (
            segments, degree, period_ns, samples)
        self.knots = bspline.clamped_knots(self.duration, segments, degree)
        self._args = (arm, p0, p1, motor, q_start, q_end, self.knots, degree, period_ns,
                      samples)
        self.full = FlatBand(*self._args)
        n = arm.n
        self.stall = motor[:n]
        g0 = [self.full.holding_torque(q, 0.0) for q in (q_start, q_end)]
        g1 = [self.full.holding_torque(q, 1.0) - g for q, g in zip((q_start, q_end), g0)]
        self.holding = (np.concatenate(g0), np.concatenate(g1))  # g(q, m) = g0 + m·g1 [N·m]

    def holding_limit(self, limit):
        """The largest m [kg] whose holding torques at both ends keep within `limit` [-].

        |g0 + m·g1| ≤ limit·τs at rest (g0 within it: checked first); inf if gravity does not
        load the joints.
        """
        g0, g1 = self.holding
        stall = limit * np.tile(self.stall, 2)
        with np.errstate(divide='ignore'):
            room = np.where(g1 > 0.0, (stall - g0) / g1, np.where(g1 < 0.0, (-stall - g0) / g1,
                                                                 np.inf))
        return float(np.min(room))

    def utilization(self, x, levels):
        """The band use u (levels × N × n) [-]: at x's payload, then (levels = 2) unloaded."""
        u = [self.full.utilization(x)]
        if levels == 2:
            u.append(self.full.utilization(unloaded(x)))
        return np.array(u)

    def band(self, rows):
        """The constraints of the rows (level, period, joint) set in `rows` (levels × N × n).

        One level: a FlatBand; two: a PayloadRange (at the payload, and unloaded).
        """
        bands = []
        for level in rows:
            periods = np.flatnonzero(level.any(axis=1))
            bands.append(FlatBand(*self._args, periods=periods, joints=level[periods]))
        return bands[0] if len(bands) == 1 else PayloadRange(*bands)

    def first_rows(self, x, levels):
        """The first working set (levels × N × n): a uniform grid, both ends, |u(x)|'s maxima."""
        N = self.samples
        stride = max(1, N // (GRID_PER_COEFFICIENT * (self.segments + self.degree)))
        rows = local_maxima(self.utilization(x, levels), 0.0)
        rows[:, ::stride] = True
        rows[:, [0, N - 1]] = True
        return rows


class PayloadRange:
    """The band rows at the payload m, then unloaded, as one constraint vector of x.

    `loaded` and `unloaded` are FlatBands (their own working sets); the unloaded rows are u(c, 0):
    nothing of them depends on x's payload m (their column of m is left out, and m's row and
    column of their Hessian). The interface is FlatBand's, which nlp_callbacks uses.
    """

    def __init__(self, loaded, unloaded):
        self.loaded, self.unloaded = loaded, unloaded
        self.x_size = loaded.x_size
        self.constraint_count = loaded.constraint_count + unloaded.constraint_count
        rows_l, cols_l = loaded.sparsity()
        rows_u, cols_u = unloaded.sparsity()
        self._keep = cols_u != self.x_size - 1
        rows = np.concatenate([rows_l, rows_u[self._keep] + loaded.constraint_count])
        cols = np.concatenate([cols_l, cols_u[self._keep]])
        self._order = np.lexsort((rows, cols))  # CSC: by column, then row
        self._sparsity = rows[self._order], cols[self._order]

    def value(self, x):
        """u(c, m) on the loaded rows, then u(c, 0) on the unloaded ones."""
        return np.concatenate([self.loaded.value(x), self.unloaded.value(unloaded(x))])

    def sparsity(self):
        """(rows, cols) of the Jacobian's nonzeros in CSC order."""
        return self._sparsity

    def jacobian(self, x):
        """The Jacobian's nonzeros in the order of `sparsity()`."""
        values = np.concatenate([self.loaded.jacobian(x),
                                 self.unloaded.jacobian(unloaded(x))[self._keep]])
        return values[self._order]

    def hessian_sparsity(self):
        """The loaded band's pattern, which holds the unloaded one's."""
        return self.loaded.hessian_sparsity()

    def hessian(self, x, lam):
        """∇²_x (λ·value) (dense) for multipliers λ of `value`'s rows."""
        split = self.loaded.constraint_count
        H = self.loaded.hessian(x, lam[:split]).copy()
        H[:-1, :-1] += self.unloaded.hessian(unloaded(x), lam[split:])[:-1, :-1]
        return H


def local_maxima(u, level):
    """Where |u| (… × N × n) of a joint is a local maximum in time (axis −2), at least `level`."""
    a = np.abs(u)
    pad = [(0, 0)] * (a.ndim - 2) + [(1, 1), (0, 0)]
    padded = np.pad(a, pad, constant_values=-np.inf)
    return (a >= padded[..., :-2, :]) & (a >= padded[..., 2:, :]) & (a >= level)


class Round(NamedTuple):
    """One solve of the exchange on a working set."""

    rows: int  # band rows (period, joint) in the working set
    iterations: int
    status: str
    objective: float  # payload [kg] or least band use [-]
    worst: float  # largest |u| over every period [-]
    wall_s: float


class Solution(NamedTuple):
    """What the exchange found."""

    x: np.ndarray  # spline coefficients and payload (fjr_dlcc.flat_band)
    objective: float  # payload [kg] or least band use ρ [-]
    success: bool
    status: str  # IPOPT's return status of the last round
    rounds: list  # of Round
    rows: np.ndarray  # the working set of the last round (levels × N × n, boolean)
    multipliers: np.ndarray  # of the band rows (levels × N × n; 0 outside the working set)
    other_multipliers: np.ndarray  # of the other rows (payload mode: 0 ≤ m ≤ holding limit)
    history: dict  # IPOPT's iterates of the last round: obj, inf_pr, inf_du, mu

    @property
    def iterations(self):
        """IPOPT iterations over every round."""
        return sum(r.iterations for r in self.rounds)


def _opti_problem(problem, band, constraints, mode, margin):
    """(opti, x, objective, limit) of the payload or least-band-use NLP on `band`'s rows."""
    opti = ca.Opti()
    x = opti.variable(band.x_size)
    u = constraints.function(x)
    m = x[-1]
    if mode == 'payload':
        limit = 1.0 - margin
        opti.subject_to(opti.bounded(-limit, u, limit))
        opti.subject_to(opti.bounded(0.0, m, problem.holding_limit(limit)))
        opti.minimize(-m)
        return opti, x, m, limit
    rho = opti.variable()
    opti.subject_to(u - rho <= 0.0)
    opti.subject_to(u + rho >= 0.0)
    opti.subject_to(m == 0.0)
    opti.minimize(rho)
    opti.set_initial(rho, 1.0)
    return opti, x, rho, rho


def exchange(problem, x0, mode='payload', margin=0.0):
    """Solve the payload NLP ('payload') or the least band use ('band') from x0 by exchange."""
    x = np.asarray(x0, dtype=float).copy()
    if mode == 'band':
        x[-1] = 0.0
    levels = 2 if mode == 'payload' else 1
    rows = problem.first_rows(x, levels)
    rounds, multipliers, other = [], np.zeros(rows.shape), None
    for _ in range(MAX_ROUNDS):
        band = problem.band(rows)
        constraints = ExactConstraints('fjr_band', band)
        opti, X, objective, limit = _opti_problem(problem, band, constraints, mode, margin)
        opti.set_initial(X, x)
        options = dict(IPOPT)
        count = band.constraint_count
        if other is not None:
            options.update(WARM)
            start = multipliers[rows] if mode == 'payload' else np.concatenate([
                np.maximum(multipliers[rows], 0.0), np.minimum(multipliers[rows], 0.0)])
            opti.set_initial(opti.lam_g, np.concatenate([start, other]))
        opti.solver('ipopt', options)
        start = time.perf_counter()
        try:
            values = opti.solve().value
        except RuntimeError:
            if not _solver_ran(opti):
                raise
            values = opti.debug.value  # IPOPT stopped: its last iterate and status are kept
        stats = opti.stats()
        wall = time.perf_counter() - start
        x = np.asarray(values(X), dtype=float).reshape(-1)
        lam = np.atleast_1d(np.asarray(values(opti.lam_g), dtype=float).reshape(-1))
        bound = 1.0 - margin if mode == 'payload' else float(values(limit))
        u = problem.utilization(x, levels)
        worst = float(np.max(np.abs(u)))
        status = stats['return_status']
        rounds.append(Round(count, int(stats['iter_count']), status, float(values(objective)),
                            worst, wall))
        multipliers = np.zeros(rows.shape)
        band_rows = 1 if mode == 'payload' else 2
        multipliers[rows] = lam[:count] if mode == 'payload' else (lam[:count]
                                                                   + lam[count:2 * count])
        other = lam[band_rows * count:]
        if status not in SOLVED:
            break
        new = local_maxima(u, bound - NEAR) & ~rows
        if worst <= bound + FEASIBILITY or not new.any():  # not new: IPOPT's own tolerance
            break
        rows = rows | new
    return Solution(x, rounds[-1].objective, rounds[-1].status in SOLVED, rounds[-1].status,
                    rounds, rows, multipliers, other, _history(stats))


def _solver_ran(opti):
    """Whether IPOPT ran (and failed) rather than the problem failing to build."""
    try:
        opti.stats()
    except RuntimeError:
        return False
    return True


def _history(stats):
    """IPOPT's per-iteration record of the last solve (plain lists)."""
    iterations = stats.get('iterations', {})
    return {key: [float(v) for v in iterations.get(key, [])]
            for key in ('obj', 'inf_pr', 'inf_du', 'mu')}


def kkt_residuals(problem, solution, margin):
    """Stationarity, primal infeasibility and complementarity of a payload solution [-].

    Over every period: the periods left out of the working set get zero multipliers. Signs as
    CasADi's: a positive multiplier pushes against the upper bound.
    """
    x = solution.x
    band = problem.band(solution.rows)
    rows, cols = band.sparsity()
    lam = solution.multipliers[solution.rows]
    gradient = np.zeros(band.x_size)
    gradient[-1] = -1.0  # of the objective −m
    gradient += np.bincount(cols, band.jacobian(x) * lam[rows], minlength=band.x_size)
    mu = float(solution.other_multipliers[0])  # of 0 ≤ m ≤ the holding torques' limit
    gradient[-1] += mu
    limit = 1.0 - margin
    top = problem.holding_limit(limit)
    u = problem.utilization(x, 2)
    primal = max(float(np.max(np.abs(u))) - limit, x[-1] - top, -x[-1], 0.0)
    values = band.value(x)
    slack = np.where(lam >= 0.0, limit - values, values + limit)
    complementarity = max(float(np.max(np.abs(lam) * np.abs(slack))),
                          abs(mu) * (top - x[-1] if mu > 0.0 else x[-1]))
    return {'stationarity': float(np.max(np.abs(gradient))), 'primal': primal,
            'complementarity': complementarity, 'band_rows': band.constraint_count}
