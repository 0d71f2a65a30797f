"""Reference: Lagrangian (sympy) of a planar n-link arm, and an RK4 replay of its elastic joints.

Link i (length l_i, mass m_i, COM at lc_i along it, inertia I_i about the COM) turns about z by
the relative angle q_i in the x–y plane; gravity g0 points along −y. The payload is a body of
mass mp [kg] fixed to the last link: its centre of mass at com = (cx, cy) [m] from the link's
end, in the link's axes (x along the link), with inertia mp·ρ² [kg·m²] about it (ρ its radius
of gyration about z). From L = T − V and the total time derivative D (which maps q⁽ᵏ⁾ to q⁽ᵏ⁺¹⁾):
    s = D(∂L/∂q̇) − ∂L/∂q = M(q)·q̈ + c(q, q̇) + g(q),   ṡ = D(s),   s̈ = D(ṡ).
Elastic joints (Spong's reduced model), state x = [q, θ, q̇, θ̇] (4n):
    M·q̈ + c + g = K·(θ − q),   Jr·θ̈ + K·(θ − q) = τ.
No URDF, CasADi, adam or Pinocchio here: the parameters come from the caller.
"""

from dataclasses import dataclass
import functools

import numpy as np
import sympy as sp


@dataclass(frozen=True)
class PlanarLinks:
    """Parameters of the planar chain, root to tip (tuples of equal length n)."""

    lengths: tuple  # [m]
    masses: tuple  # [kg]
    coms: tuple  # joint i to the COM of link i, along the link [m]
    inertias: tuple  # about the COM, axis z [kg·m²]
    g0: float = 9.81  # gravity along −y [m/s²]

    def __post_init__(self):
        n = len(self.lengths)
        for name in ('masses', 'coms', 'inertias'):
            if len(getattr(self, name)) != n:
                raise ValueError(f'{name} has {len(getattr(self, name))} entries, lengths {n}')


class PlanarModel:
    """numpy functions lambdified from the Lagrangian of `links`; payload mp, ρ, com are inputs.

    The absolute angles φ_i = q_1 + … + q_i enter as symbols c_i = cos φ_i, s_i = sin φ_i, with
    ∂/∂q_i = Σ_{k≥i} ∂/∂φ_k and D(c_k) = −s_k·φ̇_k, D(s_k) = c_k·φ̇_k; expanding after each D keeps
    the expressions small (3 links: ~5 s instead of ~18 s with sin and cos of sums).
    """

    def __init__(self, links):
        n = len(links.lengths)
        self.n = n
        jet = [sp.symbols(f'q{k}_0:{n}') for k in range(5)]  # q, q̇, q̈, q⃛, q⁗
        c, s = sp.symbols(f'c0:{n}'), sp.symbols(f's0:{n}')
        mp, rho, cx, cy = sp.symbols('mp rho cx cy')
        dq = jet[1]
        w = [sum(dq[:i + 1]) for i in range(n)]  # φ̇_i

        def turn(f, k):  # ∂f/∂φ_k
            return -s[k] * sp.diff(f, c[k]) + c[k] * sp.diff(f, s[k])

        def D(f):  # total time derivative along the jet
            return sp.expand(sum(w[k] * turn(f, k) for k in range(n))
                             + sum(sp.diff(f, jet[k][j]) * jet[k + 1][j]
                                   for k in range(1, 4) for j in range(n)))

        T = V = x = y = 0
        for i in range(n):
            xc, yc = x + links.coms[i] * c[i], y + links.coms[i] * s[i]
            T += (links.masses[i] * (D(xc) ** 2 + D(yc) ** 2) + links.inertias[i] * w[i] ** 2) / 2
            V += links.masses[i] * links.g0 * yc
            x, y = x + links.lengths[i] * c[i], y + links.lengths[i] * s[i]
        xp, yp = x + cx * c[-1] - cy * s[-1], y + cx * s[-1] + cy * c[-1]
        T += mp * (D(xp) ** 2 + D(yp) ** 2 + rho ** 2 * w[-1] ** 2) / 2
        V += mp * links.g0 * yp
        L = sp.expand(T - V)
        tau = [D(sp.diff(L, dq[i])) - sp.expand(sum(turn(L, k) for k in range(i, n)))
               for i in range(n)]
        dtau = [D(e) for e in tau]
        ddtau = [D(e) for e in dtau]
        rest = {v: 0 for v in jet[2]}
        g = [e.subs({**rest, **{v: 0 for v in dq}}) for e in tau]
        bias = [e.subs(rest) - gi for e, gi in zip(tau, g)]
        M = [[sp.diff(e, jet[2][j]) for j in range(n)] for e in tau]
        cs, p = (c, s), (mp, rho, cx, cy)
        self._mass = sp.lambdify([cs, p], M, 'numpy', cse=True)
        self._bias = sp.lambdify([cs, dq, p], bias, 'numpy', cse=True)
        self._gravity = sp.lambdify([cs, p], g, 'numpy', cse=True)
        self._jet = sp.lambdify([cs, *jet[1:], p], [tau, dtau, ddtau], 'numpy', cse=True)
        self._energy = sp.lambdify([cs, dq, p], T + V, 'numpy', cse=True)

    @staticmethod
    def _cs(q):
        phi = np.cumsum(np.asarray(q, dtype=float))
        return np.cos(phi), np.sin(phi)

    def mass_matrix(self, q, mp=0.0, rho=0.0, com=(0.0, 0.0)):
        """M(q) [kg·m²]."""
        return np.array(self._mass(self._cs(q), (mp, rho, *com)), dtype=float)

    def bias(self, q, dq, mp=0.0, rho=0.0, com=(0.0, 0.0)):
        """Velocity terms c(q, q̇) [N·m]."""
        return np.array(self._bias(self._cs(q), dq, (mp, rho, *com)), dtype=float)

    def gravity(self, q, mp=0.0, rho=0.0, com=(0.0, 0.0)):
        """Gravity torques g(q) [N·m]."""
        return np.array(self._gravity(self._cs(q), (mp, rho, *com)), dtype=float)

    def jet(self, q, dq, ddq, d3q, d4q, mp=0.0, rho=0.0, com=(0.0, 0.0)):
        """(s, ṡ, s̈) of s = M·q̈ + c + g along the jet [N·m, N·m/s, N·m/s²]."""
        values = self._jet(self._cs(q), dq, ddq, d3q, d4q, (mp, rho, *com))
        return tuple(np.array(v, dtype=float) for v in values)

    def energy(self, q, dq, mp=0.0, rho=0.0, com=(0.0, 0.0)):
        """Link kinetic plus gravitational potential energy T + V [J] (V = 0 at y = 0)."""
        return float(self._energy(self._cs(q), dq, (mp, rho, *com)))


@functools.lru_cache(maxsize=8)
def planar_model(links):
    """The PlanarModel of `links`, derived once per process (3 links take ~5 s)."""
    return PlanarModel(links)


def elastic_derivative(model, x, tau, K, Jr, mp=0.0, rho=0.0, com=(0.0, 0.0)):
    """ẋ of x = [q, θ, q̇, θ̇] under motor torques τ [N·m]; K [N·m/rad], Jr [kg·m²] per joint."""
    n = model.n
    q, th, dq, dth = x[:n], x[n:2 * n], x[2 * n:3 * n], x[3 * n:]
    spring = np.asarray(K) * (th - q)
    ddq = np.linalg.solve(model.mass_matrix(q, mp, rho, com), spring
                          - model.bias(q, dq, mp, rho, com) - model.gravity(q, mp, rho, com))
    return np.concatenate((dq, dth, ddq, (np.asarray(tau) - spring) / np.asarray(Jr)))


def replay(model, x0, torques, period, K, Jr, mp=0.0, rho=0.0, substeps=1, com=(0.0, 0.0)):
    """States (N+1, 4n) from x0 under `torques` (N, n) held over each `period` [s] (ZOH), RK4."""
    h = period / substeps
    states = [np.asarray(x0, dtype=float)]
    for tau in np.asarray(torques, dtype=float):
        x = states[-1]
        for _ in range(substeps):
            k1 = elastic_derivative(model, x, tau, K, Jr, mp, rho, com)
            k2 = elastic_derivative(model, x + h / 2 * k1, tau, K, Jr, mp, rho, com)
            k3 = elastic_derivative(model, x + h / 2 * k2, tau, K, Jr, mp, rho, com)
            k4 = elastic_derivative(model, x + h * k3, tau, K, Jr, mp, rho, com)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        states.append(x)
    return np.array(states)
