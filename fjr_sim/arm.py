"""The n-joint elastic-joint arm as CasADi expressions, built once per robot from its URDF.

Spong's reduced model with diagonal stiffness K and rotor inertia Jr (docs/design.md §1):

    M(q)·q̈ + c(q, q̇) + g(q) = K·(th − q),      Jr·θ̈ + K·(th − q) = tau.

M and the bias c + g come from adam-robotics' rigid-body algorithms on the URDF (CRBA and RNEA,
CasADi backend); the flexible inverse dynamics s(q, q̇, q̈) = M·q̈ + c + g and its first and
second time derivatives along a jet (q, q̇, q̈, q⃛, q⁗) come from forward-mode differentiation
(casadi.jtimes), exactly. Every function takes the parameter vector p of `param_layout`, so a
payload, a stiffness or a drawn true plant changes numbers, never the expressions.

Why adam + CasADi (docs/design.md §3): they give s̈ exactly and compose with the control laws
and the integrator into one expression that compiles to C (fjr_sim.engine). Pinocchio is the
independent test reference; from Python it has no second-order RNEA derivatives.
"""

import functools

from adam.casadi import KinDynComputations
import casadi as ca
import numpy as np
from urdf_parser_py.urdf import URDF

from fjr_sim.payload import BODY_SIZE, inertia_matrix
from fjr_sim.state import state_slices


def param_layout(n):
    """Slices of p: end-effector mass, payload body, K, Jr, per link the mass, COM, inertia scales.

        p = [m_ee, payload (10), K (n), Jr (n), mass (n), com (n), inertia (n)]   length 11 + 5n

    m_ee [kg] is a point body at the tip frame's origin (the planar arm's end effector). The
    payload is a rigid body fixed to the tip frame, given by its inertial parameters about the
    tip frame's origin in the tip frame's axes, [m, m·c (3), m·J (6: xx, yy, zz, xy, xz, yz)]
    (fjr_sim.payload): linear in the payload mass m. Link i (the body joint i moves, fixed
    children included) has its URDF mass, centre-of-mass offset and inertia about the centre of
    mass each multiplied by its scale (1 for the model; 1 + error for a true plant).
    """
    names = ('m_ee', 'payload', 'K', 'Jr', 'mass', 'com', 'inertia')
    sizes = (1, BODY_SIZE, n, n, n, n, n)
    out, start = {}, 0
    for name, size in zip(names, sizes):
        out[name] = slice(start, start + size)
        start += size
    return out


def param_count(n):
    """Length of p for n joints."""
    return 1 + BODY_SIZE + 5 * n


def parameter_vector(n, m_ee, payload, K, Jr, mass=None, com=None, inertia=None):
    """P as a numpy array; `payload` is the body's 10 parameters (fjr_sim.payload); scales 1."""
    one = np.ones(n)
    parts = (np.atleast_1d(m_ee), payload, K, Jr,
             one if mass is None else mass, one if com is None else com,
             one if inertia is None else inertia)
    p = np.concatenate([np.asarray(v, dtype=float).reshape(-1) for v in parts])
    if p.shape != (param_count(n),):
        raise ValueError(f'parameter vector of length {p.shape[0]}, expected {param_count(n)}')
    return p


def _moving_link_of(description, joints):
    """{link name: index of the actuated joint that moves it} for every link below joint 1."""
    owner = {}
    child_joints = {}
    for joint in description.joints:
        child_joints.setdefault(joint.parent, []).append(joint)

    def visit(link, index):
        owner[link] = index
        for joint in child_joints.get(link, ()):
            visit(joint.child, joints.index(joint.name) if joint.name in joints else index)

    visit(description.get_root(), None)
    return owner


def _spatial_inertia(math, mass, com, rpy, inertia):
    return math.spatial_inertia(math.asarray(inertia), math.asarray(mass), math.asarray(com),
                                math.asarray(ca.DM(rpy)))


class SymbolicArm:
    """Symbolic model of one arm: a validated fjr_sim.urdf.Chain and the gravity [m/s², base]."""

    def __init__(self, chain, gravity):
        n = len(chain.joints)
        self.n, self.chain = n, chain
        self.gravity = tuple(float(g) for g in gravity)
        kd = KinDynComputations(chain.text, list(chain.joints),
                                gravity=np.array([*self.gravity, 0.0, 0.0, 0.0]))
        q, dq, ddq = ca.SX.sym('q', n), ca.SX.sym('dq', n), ca.SX.sym('ddq', n)
        d3q, d4q = ca.SX.sym('d3q', n), ca.SX.sym('d4q', n)
        p = ca.SX.sym('p', param_count(n))
        self.sym = {'q': q, 'dq': dq, 'ddq': ddq, 'd3q': d3q, 'd4q': d4q, 'p': p}
        self._set_inertias(kd, p)
        base, base_velocity = ca.SX.eye(4), ca.SX.zeros(6)
        self.M = kd.mass_matrix(base, q)[6:, 6:]
        self.g = kd.gravity_term(base, q)[6:]
        self.c = kd.bias_force(base, q, base_velocity, dq)[6:] - self.g
        self.tip = kd.forward_kinematics(chain.tip_frame, base, q)[:3, 3]
        self.poses = {link: kd.forward_kinematics(link, base, q) for link in chain.links}
        self.s = self.M @ ddq + self.c + self.g
        self.ds = ca.jtimes(self.s, ca.vertcat(q, dq, ddq), ca.vertcat(dq, ddq, d3q))
        self.dds = ca.jtimes(self.ds, ca.vertcat(q, dq, ddq, d3q), ca.vertcat(dq, ddq, d3q, d4q))

    def _set_inertias(self, kd, p):
        """Give adam's tree symbolic link inertias (scaled by p) and the tip body.

        Writes adam 0.5's RBDAlgorithms._spatial_inertias (pinned in requirements.txt; the
        Pinocchio tests check the result): each tree node's spatial inertia at its link origin.
        """
        layout = param_layout(self.n)
        algorithms = kd.rbdalgos
        math, tree = algorithms.math, algorithms.model.tree
        description = URDF.from_xml_string(self.chain.text)
        owner = _moving_link_of(description, self.chain.joints)
        for link in description.links:
            if link.inertial is None or owner.get(link.name) is None:
                continue
            try:
                idx = tree.get_idx_from_name(link.name)
            except (ValueError, KeyError, IndexError):
                continue  # a massless frame adam keeps out of its tree
            i = owner[link.name]
            inertial = link.inertial
            t = inertial.inertia
            tensor = ca.DM([[t.ixx, t.ixy, t.ixz], [t.ixy, t.iyy, t.iyz], [t.ixz, t.iyz, t.izz]])
            origin = inertial.origin
            xyz = ca.DM(origin.xyz if origin is not None else [0.0] * 3)
            rpy = origin.rpy if origin is not None else [0.0] * 3
            algorithms._spatial_inertias[idx] = _spatial_inertia(
                math, p[layout['mass']][i] * inertial.mass, p[layout['com']][i] * xyz, rpy,
                p[layout['inertia']][i] * tensor)
        tip = tree.get_idx_from_name(self.chain.tip_link)
        end_effector = _spatial_inertia(math, p[layout['m_ee']], ca.DM(self.chain.tip_offset),
                                        [0.0] * 3, ca.SX.zeros(3, 3))
        payload = math.asarray(payload_inertia(self.chain, p[layout['payload']]))
        algorithms._spatial_inertias[tip] = (algorithms._spatial_inertias[tip] + end_effector
                                             + payload)

    def substitute(self, expr, **values):
        """`expr` with the named symbols (q, dq, ddq, d3q, d4q, p) replaced by expressions."""
        names = list(values)
        return ca.substitute([expr], [self.sym[k] for k in names], [values[k] for k in names])[0]

    # --- building blocks for the laws and the integrator (SX in, SX out) ---
    def parts(self, p):
        """(K, Jr) of the parameter vector p."""
        layout = param_layout(self.n)
        return p[layout['K']], p[layout['Jr']]

    def mass_matrix(self, q, p):
        """M(q) [kg·m²]."""
        return self.substitute(self.M, q=q, p=p)

    def gravity_torque(self, q, p):
        """g(q) [N·m]."""
        return self.substitute(self.g, q=q, p=p)

    def link_bias(self, q, dq, p):
        """c(q, q̇) + g(q) [N·m]."""
        return self.substitute(self.c + self.g, q=q, dq=dq, p=p)

    def spring_torque_jet(self, q, dq, ddq, d3q, d4q, p):
        """(s, ṡ, s̈) [N·m, N·m/s, N·m/s²]: the spring torque K·(th − q) the motion needs."""
        values = {'q': q, 'dq': dq, 'ddq': ddq, 'd3q': d3q, 'd4q': d4q, 'p': p}
        return tuple(self.substitute(e, **values) for e in (self.s, self.ds, self.dds))

    def spring_torque_rate(self, q, dq, ddq, d3q, p):
        """ṡ [N·m/s] along (q, q̇, q̈, q⃛)."""
        return self.substitute(self.ds, q=q, dq=dq, ddq=ddq, d3q=d3q, p=p)

    def link_acceleration(self, x, p):
        """q̈ = M⁻¹·(K·(th − q) − c − g) [rad/s²] of state x (fjr_sim.state layout)."""
        sq, sth, sdq, _ = state_slices(self.n)
        K, _ = self.parts(p)
        q = x[sq]
        return spd_solve(self.mass_matrix(q, p), K * (x[sth] - q) - self.link_bias(q, x[sdq], p))

    def derivative(self, x, tau, p):
        """ẋ of the reduced model under rotor torques tau [N·m]."""
        sq, sth, sdq, sdth = state_slices(self.n)
        K, Jr = self.parts(p)
        return ca.vertcat(x[sdq], x[sdth], self.link_acceleration(x, p),
                          (tau - K * (x[sth] - x[sq])) / Jr)

    def rk4(self, x, tau, p, h, substeps):
        """Classical RK4 over h [s] in `substeps` steps with tau held (zero-order hold)."""
        step = h / substeps
        for _ in range(substeps):
            half = 0.5 * step
            k1 = self.derivative(x, tau, p)
            k2 = self.derivative(x + half * k1, tau, p)
            k3 = self.derivative(x + half * k2, tau, p)
            k4 = self.derivative(x + step * k3, tau, p)
            x = x + (step / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
        return x

    def energy(self, x, p):
        """Link and rotor kinetic energy plus spring potential [J] (no gravity potential)."""
        sq, sth, sdq, sdth = state_slices(self.n)
        K, Jr = self.parts(p)
        q, dq, dth = x[sq], x[sdq], x[sdth]
        spring = x[sth] - q
        return 0.5 * (ca.dot(dq, self.mass_matrix(q, p) @ dq) + ca.dot(Jr * dth, dth)
                      + ca.dot(K * spring, spring))


def payload_inertia(chain, body):
    """The payload's 6 × 6 spatial inertia at tip_link's origin, in adam's block order.

    `body` = [m, h = m·c, m·J] about the tip frame's origin in its axes (fjr_sim.payload). With
    R and o the tip frame's rotation and origin in tip_link: h' = R·h, J' = R·(m·J)·Rᵀ, and
    about tip_link's origin the first moment H = m·o + h' and the inertia
    I = J' + m·(|o|²·1 − o·oᵀ) + 2·(o·h')·1 − o·h'ᵀ − h'·oᵀ (the parallel-axis shift from o,
    with the first moment's terms: exact wherever the centre of mass is). Returns
    [[m·1, S(H)ᵀ], [S(H), I]] (S: the cross-product matrix), as adam's spatial_inertia lays out
    m, m·c and the inertia about the origin.
    """
    m, h = body[0], body[1:4]
    R, o = ca.DM(chain.tip_rotation), ca.DM(chain.tip_offset)
    h_link = R @ h
    J = R @ ca.SX(ca.blockcat(inertia_matrix(body[4:10]))) @ R.T
    eye = ca.DM.eye(3)
    inertia = (J + m * (ca.dot(o, o) * eye - o @ o.T) + 2.0 * ca.dot(o, h_link) * eye
               - o @ h_link.T - h_link @ o.T)
    first = m * o + h_link
    skew = ca.vertcat(ca.horzcat(0.0, -first[2], first[1]),
                      ca.horzcat(first[2], 0.0, -first[0]),
                      ca.horzcat(-first[1], first[0], 0.0))
    return ca.blockcat([[m * eye, skew.T], [skew, inertia]])


def spd_solve(A, b):
    """A⁻¹·b for a symmetric positive definite SX matrix: Cholesky, unrolled (n is small)."""
    n = A.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        acc = A[j, j]
        for k in range(j):
            acc = acc - L[j][k] * L[j][k]
        L[j][j] = ca.sqrt(acc)
        for i in range(j + 1, n):
            acc = A[i, j]
            for k in range(j):
                acc = acc - L[i][k] * L[j][k]
            L[i][j] = acc / L[j][j]
    y = [None] * n
    for i in range(n):
        acc = b[i]
        for k in range(i):
            acc = acc - L[i][k] * y[k]
        y[i] = acc / L[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        acc = y[i]
        for k in range(i + 1, n):
            acc = acc - L[k][i] * x[k]
        x[i] = acc / L[i][i]
    return ca.vertcat(*x)


MAPS_KEPT = 64  # mapped tip Functions a NumericArm keeps, one per sample count


@functools.lru_cache(maxsize=16)
def symbolic_arm(chain, gravity):
    """The SymbolicArm of a chain and gravity, built once per process."""
    return SymbolicArm(chain, gravity)


class NumericArm:
    """The model's functions evaluated on numbers (numpy in, numpy out), for setup and tests."""

    def __init__(self, arm):
        s = arm.sym
        self.arm, self.n = arm, arm.n
        q, dq, ddq, d3q, d4q, p = (s[k] for k in ('q', 'dq', 'ddq', 'd3q', 'd4q', 'p'))
        x, tau = ca.SX.sym('x', 4 * arm.n), ca.SX.sym('tau', arm.n)
        self._maps = {}  # (function, sample count) -> the Function mapped over it
        self._f = {
            'mass_matrix': ca.Function('mass_matrix', [q, p], [arm.M]),
            'bias': ca.Function('bias', [q, dq, p], [arm.c]),
            'gravity': ca.Function('gravity', [q, p], [arm.g]),
            'inverse_dynamics': ca.Function('inverse_dynamics', [q, dq, ddq, p], [arm.s]),
            'jet': ca.Function('jet', [q, dq, ddq, d3q, d4q, p], [arm.s, arm.ds, arm.dds]),
            'tip': ca.Function('tip', [q], [arm.tip]),
            'derivative': ca.Function('derivative', [x, tau, p], [arm.derivative(x, tau, p)]),
            'energy': ca.Function('energy', [x, p], [arm.energy(x, p)]),
            # q̈ and q⃛ of a state: q̈ does not depend on θ̇, so any tau gives ẋ for d/dt.
            'link_motion': ca.Function('link_motion', [x, p], [
                arm.link_acceleration(x, p),
                ca.jtimes(arm.link_acceleration(x, p), x, arm.derivative(x, 0 * tau, p))]),
        }

    def _call(self, name, *args):
        out = self._f[name](*[np.asarray(a, dtype=float) for a in args])
        if isinstance(out, (list, tuple)):
            return tuple(np.asarray(o.full()).reshape(-1) for o in out)
        full = np.asarray(out.full())
        return full if full.shape[1] > 1 else full.reshape(-1)

    def mass_matrix(self, q, p):
        """M(q) (n × n) [kg·m²]."""
        return self._call('mass_matrix', q, p)

    def bias(self, q, dq, p):
        """c(q, q̇) [N·m]."""
        return self._call('bias', q, dq, p)

    def gravity(self, q, p):
        """g(q) [N·m]."""
        return self._call('gravity', q, p)

    def gravities(self, qs, p):
        """g(q) (k × n) [N·m] at link angles qs (k × n), one mapped call."""
        qs = np.asarray(qs, dtype=float)
        return np.asarray(self._mapped('gravity', len(qs))(qs.T, p).full()).T

    def inverse_dynamics(self, q, dq, ddq, p):
        """S = M·q̈ + c + g [N·m]."""
        return self._call('inverse_dynamics', q, dq, ddq, p)

    def inverse_dynamics_jet(self, q, dq, ddq, d3q, d4q, p):
        """(s, ṡ, s̈) along the jet."""
        return self._call('jet', q, dq, ddq, d3q, d4q, p)

    def inverse_dynamics_jets(self, jets, p):
        """(s, ṡ, s̈), each k × n, along k jets (k × 5 × n: q, q̇, q̈, q⃛, q⁗): one mapped call."""
        jets = np.asarray(jets, dtype=float)
        out = self._mapped('jet', len(jets))(*[jets[:, i, :].T for i in range(5)], p)
        return tuple(np.asarray(o.full()).T for o in out)

    def _mapped(self, name, count):
        """Function `name` mapped over `count` columns (kept for a few counts)."""
        key = (name, count)
        mapped = self._maps.get(key)
        if mapped is None:
            if len(self._maps) >= MAPS_KEPT:  # diverged trials have lengths of their own
                self._maps.clear()
            mapped = self._maps[key] = self._f[name].map(count)
        return mapped

    def tip(self, q):
        """Tip frame origin (3) [m] in the base frame."""
        return self._call('tip', q)

    def derivative(self, x, tau, p):
        """ẋ (4n)."""
        return self._call('derivative', x, tau, p)

    def energy(self, x, p):
        """Energy [J] without gravity potential."""
        return float(self._call('energy', x, p)[0])

    def link_motion(self, x, p):
        """(q̈, q⃛) of state x: what the springs make of it, whatever the motors do."""
        return self._call('link_motion', x, p)

    def tips(self, qs):
        """Tip positions (k × 3) of link angles qs (k × n), one mapped call."""
        qs = np.asarray(qs, dtype=float)
        if len(qs) == 0:
            return np.zeros((0, 3))
        return np.asarray(self._mapped('tip', len(qs))(qs.T).full()).T


@functools.lru_cache(maxsize=16)
def numeric_arm(chain, gravity):
    """The NumericArm of a chain and gravity, built once per process."""
    return NumericArm(symbolic_arm(chain, gravity))
