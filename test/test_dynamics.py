"""ArmModel against an independent Euler–Lagrange derivation made here with sympy.

Reference: the Lagrangian of the planar two-link arm built from geometry (link centres of mass,
inertias about them, the tip point mass mt = m_ee + payload, the payload's own inertia Ip about
the tip turning with link 2 (½·Ip·(q̇1 + q̇2)², Ip = payload·ρ²), rotors ½·Jr·θ̇², springs
½·K·(th − q)², no gravity, motor torques as generalized forces on th), differentiated by sympy.
Nothing here reuses docs/design.md's closed-form D, C. Random robots, payloads and states are drawn
with numpy.random.default_rng(seed). Tolerance 1e-10 relative (the model is scalar float64 math;
its rounding error is ~1e-15).
"""

from dataclasses import dataclass

import numpy as np
import pytest
import sympy as sp

from fjr_sim.dynamics import ArmModel
from fjr_sim.params import ConfigError, Robot

SAMPLES = 120
RTOL = 1e-10

PARAM_NAMES = ('l1', 'l2', 'm1', 'm2', 'lc1', 'lc2', 'I1', 'I2', 'mt', 'Jr', 'K', 'Ip')


@dataclass
class Lagrangian:
    """Numeric functions lambdified from the sympy derivation (arguments: params, then state)."""

    mass: object  # (params, q) -> 4×4 generalized mass matrix
    rest: object  # (params, q, dq, tau) -> terms of the equations without accelerations
    energy: object  # (params, q, dq) -> T + V
    spring_jet: object  # (params, q, q̇, q̈, q⃛, q⁗) -> (s, ṡ, s̈) of s = D·q̈ + c
    rigid: object  # (params, q, q̇, q̈) -> rigid-joint torques


def _derive():
    t = sp.symbols('t')
    p = sp.symbols(PARAM_NAMES, real=True)
    l1, l2, m1, m2, lc1, lc2, I1, I2, mt, Jr, K, Ip = p
    q1, q2, th1, th2 = (sp.Function(n)(t) for n in ('q1', 'q2', 'th1', 'th2'))
    coords = (q1, q2, th1, th2)
    tau = sp.symbols('tau1 tau2', real=True)

    def speed2(x, y):
        return sp.diff(x, t) ** 2 + sp.diff(y, t) ** 2

    # Positions from geometry; q2 is relative to link 1.
    c1 = (lc1 * sp.cos(q1), lc1 * sp.sin(q1))
    c2 = (l1 * sp.cos(q1) + lc2 * sp.cos(q1 + q2), l1 * sp.sin(q1) + lc2 * sp.sin(q1 + q2))
    tip = (l1 * sp.cos(q1) + l2 * sp.cos(q1 + q2), l1 * sp.sin(q1) + l2 * sp.sin(q1 + q2))
    w1, w2 = sp.diff(q1, t), sp.diff(q1 + q2, t)
    links = (m1 * speed2(*c1) / 2 + I1 * w1 ** 2 / 2 + m2 * speed2(*c2) / 2 + I2 * w2 ** 2 / 2
             + mt * speed2(*tip) / 2 + Ip * w2 ** 2 / 2)
    rotors = Jr * (sp.diff(th1, t) ** 2 + sp.diff(th2, t) ** 2) / 2
    springs = K * ((th1 - q1) ** 2 + (th2 - q2) ** 2) / 2
    forces = (0, 0, tau[0], tau[1])
    L = links + rotors - springs
    equations = [sp.diff(sp.diff(L, sp.diff(c, t)), t) - sp.diff(L, c) - f
                 for c, f in zip(coords, forces, strict=True)]

    # Plain symbols for the state and its derivatives.
    Q = sp.symbols('Q1 Q2 TH1 TH2', real=True)
    dQ = sp.symbols('dQ1 dQ2 dTH1 dTH2', real=True)
    ddQ = sp.symbols('ddQ1 ddQ2 ddTH1 ddTH2', real=True)
    d3Q = sp.symbols('d3Q1 d3Q2', real=True)
    d4Q = sp.symbols('d4Q1 d4Q2', real=True)

    # One structural replacement: xreplace swaps a derivative whole before looking inside it.
    names = {c: n for c, n in zip(coords, Q, strict=True)}
    for order, symbols in ((1, dQ), (2, ddQ), (3, d3Q), (4, d4Q)):
        names.update({sp.diff(c, t, order): n for c, n in zip(coords, symbols, strict=False)})

    def plain(expr):
        return expr.xreplace(names)

    eqs = [sp.expand(plain(e)) for e in equations]
    mass = sp.Matrix([[sp.diff(e, a) for a in ddQ] for e in eqs])
    rest = sp.Matrix([e.subs(dict.fromkeys(ddQ, 0)) for e in eqs])
    energy = plain(links + rotors + springs)

    # s = D(q)·q̈ + c(q, q̇) from the link rows with the springs and rotors removed, as a function
    # of time along an arbitrary link trajectory, then differentiated by sympy twice.
    link_eqs = [sp.diff(sp.diff(links, sp.diff(c, t)), t) - sp.diff(links, c) for c in coords[:2]]
    s = sp.Matrix(link_eqs)
    s_jet = [plain(s), plain(s.diff(t)), plain(s.diff(t, 2))]

    # Rigid joints: th = q, the rotor energy rides on the link coordinates, tau acts on q.
    rigid_L = links + Jr * (sp.diff(q1, t) ** 2 + sp.diff(q2, t) ** 2) / 2
    rigid = sp.Matrix([plain(sp.diff(sp.diff(rigid_L, sp.diff(c, t)), t) - sp.diff(rigid_L, c))
                       for c in coords[:2]])

    q_args = (Q,)
    return Lagrangian(
        mass=sp.lambdify((p, *q_args), mass, 'numpy'),
        rest=sp.lambdify((p, Q, dQ, tau), rest, 'numpy'),
        energy=sp.lambdify((p, Q, dQ), energy, 'numpy'),
        spring_jet=sp.lambdify((p, Q[:2], dQ[:2], ddQ[:2], d3Q, d4Q),
                               [list(m) for m in s_jet], 'numpy'),
        rigid=sp.lambdify((p, Q[:2], dQ[:2], ddQ[:2]), list(rigid), 'numpy'),
    )


@pytest.fixture(scope='module')
def lagrangian():
    """The sympy derivation, lambdified once for this module."""
    return _derive()


def _random_robot(rng):
    l1, l2 = rng.uniform(0.3, 1.5, 2)
    return Robot(l1=l1, l2=l2, m1=rng.uniform(0.2, 3.0), m2=rng.uniform(0.2, 3.0),
                 lc1=rng.uniform(0.1, 0.9) * l1, lc2=rng.uniform(0.1, 0.9) * l2,
                 I1=rng.uniform(0.01, 0.3), I2=rng.uniform(0.01, 0.3), m_ee=rng.uniform(0.0, 0.5),
                 Jr=rng.uniform(0.1, 5.0), K=10.0 ** rng.uniform(0.5, 4.0),
                 payload_gyration=rng.uniform(0.0, 0.3))


def _cases(seed, paper_robot):
    """Seeded (robot, payload, state, tau); the first quarter uses the paper's robot."""
    rng = np.random.default_rng(seed)
    for i in range(SAMPLES):
        robot = paper_robot if i < SAMPLES // 4 else _random_robot(rng)
        payload = float(rng.uniform(0.0, 5.0))
        q = rng.uniform(-np.pi, np.pi, 2)
        x = (*q, *(q + rng.normal(0.0, 0.3, 2)), *rng.uniform(-3.0, 3.0, 4))
        yield robot, payload, tuple(float(v) for v in x), tuple(rng.uniform(-2.0, 2.0, 2))


def _params(model):
    r = model.robot
    return (r.l1, r.l2, r.m1, r.m2, r.lc1, r.lc2, r.I1, r.I2, model.mt, r.Jr, r.K,
            model.payload * r.payload_gyration ** 2)


def _close(actual, expected, rtol=RTOL):
    """|actual − expected|∞ ≤ rtol·max(1, |expected|∞)."""
    actual, expected = np.asarray(actual, dtype=float), np.asarray(expected, dtype=float)
    scale = max(1.0, float(np.max(np.abs(expected))))
    return float(np.max(np.abs(actual - expected))) <= rtol * scale


def test_derivative_matches_euler_lagrange(lagrangian, paper_config):
    """Ẋ of ArmModel.derivative = the Euler–Lagrange solution M⁻¹·(−rest), 1e-10 relative."""
    worst = 0.0
    for robot, payload, x, tau in _cases(1, paper_config.robot):
        model = ArmModel(robot, payload)
        p = _params(model)
        q, dq = x[:4], x[4:]
        acc = np.linalg.solve(np.array(lagrangian.mass(p, q), dtype=float),
                              -np.array(lagrangian.rest(p, q, dq, tau), dtype=float).ravel())
        expected = np.concatenate((dq, acc))
        actual = np.array(model.derivative(x, *tau))
        worst = max(worst, float(np.max(np.abs(actual - expected)) / max(1.0, np.max(
            np.abs(expected)))))
        assert _close(actual, expected), (robot, payload, x, tau, actual, expected)
    assert worst < RTOL


def test_link_acceleration_is_the_derivative(lagrangian, paper_config):
    """link_acceleration equals the link rows of the Euler–Lagrange solution, 1e-10 relative."""
    for robot, payload, x, _ in _cases(2, paper_config.robot):
        model = ArmModel(robot, payload)
        p = _params(model)
        q, dq = x[:4], x[4:]
        rest = np.array(lagrangian.rest(p, q, dq, (0.0, 0.0)), dtype=float).ravel()
        acc = np.linalg.solve(np.array(lagrangian.mass(p, q), dtype=float), -rest)
        assert _close(model.link_acceleration(*x[:6]), acc[:2])


def test_mass_matrix_coriolis_bias_and_energy(lagrangian, paper_config):
    """D, C, c and the energy equal the sympy ones (1e-10 relative); the rotor block is Jr·I."""
    for robot, payload, x, _ in _cases(3, paper_config.robot):
        model = ArmModel(robot, payload)
        p = _params(model)
        q, dq = x[:4], x[4:]
        mass = np.array(lagrangian.mass(p, q), dtype=float)
        d11, d12, d22 = model.mass_matrix(q[1])
        assert _close((d11, d12, d22), (mass[0, 0], mass[0, 1], mass[1, 1]))
        assert _close(mass[2:, 2:], np.eye(2) * robot.Jr)
        assert _close(mass[:2, 2:], np.zeros((2, 2)))
        # Velocity terms: the link rows of `rest` with the springs relaxed (th = q).
        relaxed = (q[0], q[1], q[0], q[1])
        rest = np.array(lagrangian.rest(p, relaxed, dq, (0.0, 0.0)), dtype=float).ravel()
        assert _close(model.bias(q[1], dq[0], dq[1]), rest[:2])
        # C is the coefficient of q̇1² in the second link row.
        rest_unit = np.array(lagrangian.rest(p, relaxed, (1.0, 0.0, 0.0, 0.0), (0.0, 0.0)),
                             dtype=float).ravel()
        assert _close(model.coriolis(q[1]), rest_unit[1])
        assert _close(model.energy(x), lagrangian.energy(p, q, dq))


def _polynomial_jet(rng, t0):
    """Jets (q, q̇, q̈, q⃛, q⁗) at t0 of a random quintic q_i(t) per joint."""
    jets = []
    for _ in range(2):
        poly = np.polynomial.Polynomial(rng.uniform(-1.0, 1.0, 6) * (1.0, 2.0, 1.0, 1.0, 0.5, 0.2))
        jets.append([float(poly.deriv(n)(t0)) if n else float(poly(t0)) for n in range(5)])
    return tuple(zip(*jets, strict=True))


def test_spring_torque_jet_is_the_time_derivative(lagrangian, paper_config):
    """(s, ṡ, s̈) of s = D(q)·q̈ + c(q, q̇) along random quintic trajectories q(t).

    Reference: sympy's d/dt of the Euler–Lagrange link rows (without springs or rotors), chain
    rule through q(t); tolerance 1e-10 relative.
    """
    rng = np.random.default_rng(4)
    for robot, payload, _, _ in _cases(5, paper_config.robot):
        model = ArmModel(robot, payload)
        p = _params(model)
        jet = _polynomial_jet(rng, float(rng.uniform(-2.0, 2.0)))
        expected = np.array(lagrangian.spring_jet(p, *jet), dtype=float)
        actual = np.array(model.spring_torque_jet(*jet), dtype=float)
        assert _close(actual, expected), (robot, payload, jet, actual, expected)


def test_rigid_inverse_dynamics(lagrangian, paper_config):
    """(D + Jr·I)·q̈ + c against the sympy rigid-joint Lagrangian (rotor on the link coordinate)."""
    rng = np.random.default_rng(6)
    for robot, payload, x, _ in _cases(7, paper_config.robot):
        model = ArmModel(robot, payload)
        p = _params(model)
        q, dq, ddq = x[:2], x[4:6], tuple(rng.uniform(-5.0, 5.0, 2))
        expected = np.array(lagrangian.rigid(p, q, dq, ddq), dtype=float)
        assert _close(model.rigid_inverse_dynamics(q, dq, ddq), expected)


@pytest.mark.parametrize('payload', [-0.1, float('nan'), float('inf'), True, '1'])
def test_bad_payload_is_refused(paper_config, payload):
    """A negative, non-finite or non-numeric payload is a ConfigError naming the payload."""
    with pytest.raises(ConfigError, match='payload'):
        ArmModel(paper_config.robot, payload)
