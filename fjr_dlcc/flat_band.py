r"""The motor band along a B-spline joint path, the links as flat outputs (fjr_dlcc.optimize).

The link angles are flat outputs of the reduced elastic-joint model (docs/design.md §1): along
q(t), the spring torque the motion needs is s = M(q)·q̈ + c(q, q̇) + g(q) = K·(th − q)
(fjr_sim.arm), so th = q + s/K, θ̇ = q̇ + ṡ/K and the motor torque τ = Jr·θ̈ + s are explicit
functions of q's derivatives: no dynamics to integrate, none to impose as constraints.

    q(t) = Σ_i N_i(t)·c_i       clamped B-spline of degree p ≥ 5 on S equal spans of [0, T]

The first and the last five coefficients of each joint are q_start and q_end, so q̇ … q⁗ vanish
at both ends: the arm rests there with the springs at their static deflection g(q, m)/K, and
the torque joins the holding torque g(q, m) continuously. The others and the payload m are the
decision variables x = [c (n × (ncp − 10), joint by joint), m].

The band is imposed where the plant meets it: per control period k (samples t_j = j·h, j =
0 … N) the command is held over [t_k, t_{k+1}) (zero-order hold) and clipped at the rotor speed
of sample k. The command that gives the rotor the spline's change of speed over the period is
Jr·(θ̇_{k+1} − θ̇_k)/h + (1/h)·∫ s dt; the integral by the trapezoid rule with its end correction
(Euler–Maclaurin, error O(h⁵) per period):

    τ_k = Jr·(θ̇_{k+1} − θ̇_k)/h + (s_k + s_{k+1})/2 + h·(ṡ_k − ṡ_{k+1})/12
    u_k = (τ_k + (τs/ω0)·θ̇_k)/τs ∈ [−1, 1]                      (paper eq. 9, per joint)

so replayed open loop the torques keep the motion on the spline to O(h²) instead of the O(h)
of sampling τ(t_k). u is linear in (s, ṡ, q̇) at two samples; the payload enters the parameter
vector affinely, p(m) = p(0) + m·(p(1) − p(0)) (fjr_sim.robot.parameters).

Derivatives are exact: per sample, compiled Functions give y = (s, ṡ), its Jacobian and the
Hessian of μ·y with respect to w = (q, q̇, q̈, q⃛, m); the chain rule through the (linear) basis
and the sum over samples are numpy here. IPOPT gets them through fjr_dlcc.nlp_callbacks.
"""

import functools

import casadi as ca
import numpy as np

from fjr_sim import bspline
from fjr_sim.arm import param_layout
from fjr_sim.clock import sample_time
from fjr_sim.compiled import BufferedCall, compiled

REST_POINTS = 5  # coefficients fixed at each end: q̇ … q⁗ vanish there
ORDERS = 4  # q, q̇, q̈, q⃛: what s and ṡ need


@functools.lru_cache(maxsize=16)
def sample_functions(arm, p0, dp):
    """Compiled (y, ∂y/∂w, ∇²(μ·y)) of one sample for the arm and p(m) = p0 + m·dp.

    w = [q, q̇, q̈, q⃛ (n each), m], y = [s, ṡ] [N·m, N·m/s]; p0 and dp are tuples.
    """
    n = arm.n
    w, mu = ca.SX.sym('w', 4 * n + 1), ca.SX.sym('mu', 2 * n)
    p = ca.DM(p0) + w[-1] * ca.DM(dp)
    q, dq, ddq, d3q = (w[i * n:(i + 1) * n] for i in range(ORDERS))
    y = ca.vertcat(arm.substitute(arm.s, q=q, dq=dq, ddq=ddq, p=p),
                   arm.spring_torque_rate(q, dq, ddq, d3q, p))
    jac = ca.densify(ca.jacobian(y, w))
    hess = ca.densify(ca.hessian(ca.dot(mu, y), w)[0])
    options = {'cse': True}
    return tuple(compiled(ca.Function(name, inputs, [out], options)) for name, inputs, out in (
        ('fjr_flat_y', [w], y), ('fjr_flat_jac', [w], jac), ('fjr_flat_hess', [w, mu], hess)))


def _kron_identity(B, n):
    """kron(B[k], I_n) for each k of B (k × a × b): (k × a·n × b·n)."""
    eye = np.eye(n)
    return np.einsum('kab,ij->kaibj', B, eye).reshape(B.shape[0], B.shape[1] * n,
                                                      B.shape[2] * n)


class FlatBand:
    """The band constraints u of a rest-to-rest B-spline path, with exact derivatives.

    `arm` fjr_sim.arm.SymbolicArm; `p0`, `p1` the parameter vectors at 0 and 1 kg; `motor`
    [tau_stall (n), w_noload (n)]; `q_start`, `q_end` [rad]; `knots` [s] of degree `degree`;
    `period_ns` the control period h [ns] and `samples` N: the samples t_j = j·h, j = 0 … N,
    with t_N = T, the last knot. `periods` (default all, 0 … N − 1) are the periods k it
    computes: u has one row per period listed, one column per joint; `joints` (a boolean mask
    of u's shape, default all) picks the rows (period, joint) the NLP constrains (`value`).
    """

    def __init__(self, arm, p0, p1, motor, q_start, q_end, knots, degree, period_ns, samples,
                 periods=None, joints=None):
        n = self.n = arm.n
        self.N, self.h, self.degree = samples, period_ns / 1e9, degree
        self.knots = np.asarray(knots, dtype=float)
        self.ncp = ncp = len(self.knots) - degree - 1
        self.free = ncp - 2 * REST_POINTS
        if self.free < 1:
            raise ValueError(f'{ncp} coefficients leave none free (need > {2 * REST_POINTS})')
        self.x_size = n * self.free + 1
        self.periods = np.arange(samples) if periods is None else np.unique(periods)
        self.rows = (np.ones((len(self.periods), n), dtype=bool) if joints is None
                     else np.asarray(joints, dtype=bool))
        self.constraint_count = int(self.rows.sum())
        self.samples = np.union1d(self.periods, self.periods + 1)  # the samples j it reads
        self._side = (np.searchsorted(self.samples, self.periods),
                      np.searchsorted(self.samples, self.periods + 1))  # samples k and k + 1
        layout = param_layout(n)
        self.K, self.Jr = p0[layout['K']], p0[layout['Jr']]
        self.q_start, self.q_end = np.asarray(q_start, dtype=float), np.asarray(q_end, float)
        self.p0, self.dp = np.asarray(p0, dtype=float), np.asarray(p1) - np.asarray(p0)
        self.stall, self.no_load = motor[:n], motor[n:]
        self.times = sample_time(self.samples.astype(float), period_ns)  # [s]
        if self.samples[-1] == samples and self.times[-1] != self.knots[-1]:
            raise ValueError(f'the last sample t = {self.times[-1]!r} s is not the last knot '
                             f'{self.knots[-1]!r} s')
        span, B = bspline.basis(self.knots, degree, self.times, ORDERS - 1)
        self.first = span - degree  # first coefficient of each sample's window
        self.B = B.transpose(1, 0, 2)  # (samples, 4, p + 1)
        self._shift = self.first[self._side[1]] - self.first[self._side[0]]
        if self._shift.max() > 1:
            raise ValueError('a span of the knots holds no control sample: use fewer segments')
        self._coefficients()
        self._functions = sample_functions(arm, tuple(self.p0), tuple(self.dp))
        self._calls = tuple(BufferedCall(f.map(len(self.samples))) for f in self._functions)
        self._memo = {}
        self._structure = None

    # -- the constraint -------------------------------------------------------------------

    def _coefficients(self):
        """u_k = Σ_{side 0, 1} (cs·s + cds·ṡ + cv·q̇) at sample k + side, per joint."""
        h, K, Jr, stall = self.h, self.K, self.Jr, self.stall
        a0 = stall / self.no_load - Jr / h  # θ̇_k's coefficient in τs·u_k
        a1 = Jr / h
        self.cs = (0.5 / stall, 0.5 / stall)
        self.cds = ((a0 / K + h / 12.0) / stall, (a1 / K - h / 12.0) / stall)
        self.cv = (a0 / stall, a1 / stall)

    def control_points(self, x):
        """The coefficients c (n × ncp) [rad] of x."""
        c = np.empty((self.n, self.ncp))
        c[:, :REST_POINTS] = self.q_start[:, None]
        c[:, -REST_POINTS:] = self.q_end[:, None]
        c[:, REST_POINTS:-REST_POINTS] = np.asarray(x[:-1]).reshape(self.n, self.free)
        return c

    def _samples(self, x):
        """(w (4n + 1 × samples), y = [s; ṡ] (2n × samples)) at x, kept for the last x."""
        key = np.asarray(x, dtype=float).tobytes()
        if self._memo.get('key') != key:
            c = self.control_points(x)
            window = c[:, self.first[:, None] + np.arange(self.degree + 1)]  # (n, J, p + 1)
            jets = np.matmul(window.transpose(1, 0, 2), self.B.transpose(0, 2, 1))  # (J, n, 4)
            w = np.empty((4 * self.n + 1, len(self.samples)))
            w[:-1] = jets.transpose(2, 1, 0).reshape(4 * self.n, -1)
            w[-1] = x[-1]
            y = self._calls[0](w)[0].copy()
            self._memo = {'key': key, 'w': w, 'y': y}
        return self._memo['w'], self._memo['y']

    def utilization(self, x):
        """The band u (periods × n) each period's command uses at its rotor speed [-]."""
        w, y = self._samples(x)
        n = self.n
        s, ds, dq = y[:n], y[n:], w[n:2 * n]
        u = sum(cs[:, None] * s[:, j] + cds[:, None] * ds[:, j] + cv[:, None] * dq[:, j]
                for j, cs, cds, cv in zip(self._side, self.cs, self.cds, self.cv))
        return u.T

    def value(self, x):
        """The constrained rows of u, period by period, then joint: what the NLP constrains."""
        return self.utilization(x)[self.rows]

    # -- derivatives ----------------------------------------------------------------------

    def _structures(self):
        """The sparsity of ∂u/∂x and where the Hessian's windows land in x (built once)."""
        if self._structure is not None:
            return
        n, p, rows = self.n, self.degree, len(self.periods)
        E = np.zeros((2, rows, ORDERS, p + 2))  # each side's basis on the row's p + 2 window
        E[0, :, :, :p + 1] = self.B[self._side[0]]
        for s in (0, 1):
            on = self._shift == s
            E[1, on, :, s:s + p + 1] = self.B[self._side[1][on]]
        self._E = [_kron_identity(E[s], n) for s in (0, 1)]  # (rows, 4n, (p + 2)·n)
        column = -np.ones((n, self.ncp + 1), dtype=int)
        column[:, REST_POINTS:self.ncp - REST_POINTS] = np.arange(n * self.free).reshape(
            n, self.free)
        cps = self.first[self._side[0]][:, None] + np.arange(p + 2)  # (rows, p + 2)
        used = np.ones((rows, p + 2), dtype=bool)
        used[:, -1] = self._shift == 1
        cols = column[:, np.minimum(cps, self.ncp)].transpose(1, 2, 0)  # (rows, p + 2, n)
        cols = np.where(used[:, :, None], cols, -1).reshape(rows, 1, (p + 2) * n)
        cols = np.broadcast_to(cols, (rows, n, (p + 2) * n))
        row = np.broadcast_to((np.arange(rows)[:, None] * n + np.arange(n))[:, :, None],
                              cols.shape)
        keep = cols.reshape(-1) >= 0
        all_rows = np.concatenate([row.reshape(-1)[keep], np.arange(rows * n)])
        all_cols = np.concatenate([cols.reshape(-1)[keep], np.full(rows * n, self.x_size - 1)])
        source = np.concatenate([np.flatnonzero(keep), cols.size + np.arange(rows * n)])
        number = np.cumsum(self.rows.reshape(-1)) - 1  # a constrained row's index in `value`
        constrained = self.rows.reshape(-1)[all_rows]
        all_rows, all_cols = number[all_rows[constrained]], all_cols[constrained]
        source = source[constrained]
        order = np.lexsort((all_rows, all_cols))
        self.jacobian_rows, self.jacobian_cols = all_rows[order], all_cols[order]
        self._jacobian_source = source[order]
        self._P = _kron_identity(self.B, n)  # (samples, 4n, (p + 1)·n): the window's jets
        self._runs = np.flatnonzero(np.diff(self.first, prepend=-1))  # first sample of a span
        index = -np.ones((n, self.ncp), dtype=int)
        index[:, REST_POINTS:-REST_POINTS] = np.arange(n * self.free).reshape(n, self.free)
        window = self.first[self._runs][:, None] + np.arange(p + 1)  # (spans, p + 1)
        self._hessian_index = index[:, window].transpose(1, 2, 0).reshape(len(self._runs), -1)
        self._structure = True

    def sparsity(self):
        """(rows, cols) of ∂u/∂x's nonzeros in CSC order."""
        self._structures()
        return self.jacobian_rows, self.jacobian_cols

    def hessian_sparsity(self):
        """(rows, cols) in CSC order of the Hessian's possible nonzeros.

        Coefficients whose windows overlap (at most `degree` apart, of any joints) and the
        payload with everything.
        """
        n, free = self.n, self.free
        index = np.arange(n * free)
        cp = index % free
        near = np.abs(cp[:, None] - cp[None, :]) <= self.degree
        pattern = np.ones((self.x_size, self.x_size), dtype=bool)
        pattern[:-1, :-1] = near
        cols, rows = np.nonzero(pattern.T)  # column by column: CSC order
        return rows, cols

    def jacobian(self, x):
        """∂u/∂x: its nonzeros in CSC order of `sparsity()` (kept for the last x)."""
        self._structures()
        w, _ = self._samples(x)
        if 'jacobian' not in self._memo:
            self._memo['jacobian'] = self._jacobian(w)
        return self._memo['jacobian']

    def _jacobian(self, w):
        n = self.n
        J = self._calls[1](w)[0].reshape(2 * n, 4 * n + 1, -1, order='F')
        dz = np.zeros((len(self.periods), n, self._E[0].shape[2]))
        dm = np.zeros((len(self.periods), n))
        for side, j in enumerate(self._side):
            part = J[:, :, j]
            G = (self.cs[side][:, None, None] * part[:n] + self.cds[side][:, None, None]
                 * part[n:])  # (n, 4n + 1, rows)
            G[np.arange(n), n + np.arange(n)] += self.cv[side][:, None]  # ∂u/∂q̇ of its joint
            dz += np.matmul(G[:, :-1].transpose(2, 0, 1), self._E[side])
            dm += G[:, -1].T
        return np.concatenate([dz.reshape(-1), dm.reshape(-1)])[self._jacobian_source]

    def _multipliers(self, lam):
        """μ_j (2n × samples): the weights of (s, ṡ) of sample j in λ·u."""
        n = self.n
        L = np.zeros(self.rows.shape)
        L[self.rows] = lam
        L = L.T
        mu = np.zeros((2 * n, len(self.samples)))
        for side, j in enumerate(self._side):
            np.add.at(mu, (slice(0, n), j), self.cs[side][:, None] * L)
            np.add.at(mu, (slice(n, 2 * n), j), self.cds[side][:, None] * L)
        return mu

    def hessian(self, x, lam):
        """∇²_x (λ·value) (x_size × x_size, dense) for multipliers λ of `value`'s rows (kept)."""
        self._structures()
        w, _ = self._samples(x)
        key = np.asarray(lam, dtype=float).tobytes()
        if self._memo.get('lam') != key:
            self._memo.update(lam=key, hessian=self._hessian(w, lam))
        return self._memo['hessian']

    def _hessian(self, w, lam):
        """∇²_x (λ·u) at the samples' jets w."""
        n, size = self.n, self.x_size
        H = self._calls[2](w, self._multipliers(lam))[0]
        H = H.reshape(4 * n + 1, 4 * n + 1, -1, order='F').transpose(2, 0, 1)
        P = self._P
        zz = np.matmul(np.matmul(P.transpose(0, 2, 1), H[:, :-1, :-1]), P)
        zm = np.matmul(P.transpose(0, 2, 1), H[:, :-1, -1:])[:, :, 0]
        zz = np.add.reduceat(zz.reshape(len(zz), -1), self._runs).reshape(-1, *zz.shape[1:])
        zm = np.add.reduceat(zm, self._runs)
        out = np.zeros((size + 1, size + 1))  # index −1 (fixed coefficients) lands in the spare
        idx = self._hessian_index
        np.add.at(out, (idx[:, :, None], idx[:, None, :]), zz)
        np.add.at(out, (idx, size - 1), zm)
        np.add.at(out, (size - 1, idx), zm)
        out[size - 1, size - 1] += H[:, -1, -1].sum()
        return out[:size, :size]

    # -- the motion the spline describes --------------------------------------------------

    def states(self, x):
        """The state at each sample read (samples × 4n; fjr_sim.state layout): q, th, q̇, θ̇."""
        w, y = self._samples(x)
        n = self.n
        q, dq = w[:n], w[n:2 * n]
        return np.vstack([q, q + y[:n] / self.K[:, None], dq,
                          dq + y[n:] / self.K[:, None]]).T

    def torques(self, x):
        """τ_k (periods × n) [N·m]: each period's command, to be held from t_k to t_{k+1}."""
        w, y = self._samples(x)
        n, h = self.n, self.h
        s, ds = y[:n], y[n:]
        dth = w[n:2 * n] + ds / self.K[:, None]
        k0, k1 = self._side
        tau = (self.Jr[:, None] * (dth[:, k1] - dth[:, k0]) / h + 0.5 * (s[:, k0] + s[:, k1])
               + h * (ds[:, k0] - ds[:, k1]) / 12.0)
        return tau.T

    def references(self, x):
        """The jets [q, q̇, q̈, q⃛, q⁗] (samples × 5n) of the spline, what a law's reference is."""
        jets = bspline.evaluate(self.knots, self.degree, self.control_points(x), self.times, 4)
        return jets.transpose(2, 0, 1).reshape(len(self.samples), -1)

    def holding_torque(self, q, payload):
        """g(q, m) [N·m] at rest at q (s with q̇ = q̈ = q⃛ = 0)."""
        w = np.concatenate([q, np.zeros(3 * self.n), [payload]])
        return np.asarray(self._functions[0](w).full()).reshape(-1)[:self.n]

    def fit(self, q):
        """The x (payload 0) whose spline fits q (n × samples) [rad] at the samples, least squares.

        Exact when q lies in the spline space (a polynomial of degree ≤ p with the same rest
        conditions at both ends).
        """
        A = np.zeros((len(self.samples), self.ncp))
        np.put_along_axis(A, self.first[:, None] + np.arange(self.degree + 1), self.B[:, 0],
                          axis=1)
        fixed = (A[:, :REST_POINTS].sum(axis=1)[:, None] * self.q_start
                 + A[:, -REST_POINTS:].sum(axis=1)[:, None] * self.q_end)
        free = np.linalg.lstsq(A[:, REST_POINTS:-REST_POINTS], np.asarray(q).T - fixed,
                               rcond=None)[0]
        return np.concatenate([free.T.reshape(-1), [0.0]])
