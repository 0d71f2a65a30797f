"""The four control laws against independent derivations (docs/design.md §1, Controllers).

The reference model is derived here from scratch: the link inertia matrix D(q) and bias c(q, q̇)
from the Lagrangian of the two links and the tip mass (sympy), the flexible plant
D·q̈ + c = K·(th − q), Jr·θ̈ + K·(th − q) = tau (paper eq. 17, state space eqs. 19–20), and the
link jerk and snap q⃛, q⁗ by differentiating q̈(x) along that vector field with sympy. Nothing
of fjr_sim.arm (spring_torque_jet, mass_matrix, …) is used to compute an expected value. The laws
under test are the compiled CasADi laws of fjr_controller.laws as the trial calls them
(fjr_controller.trial.Controller). The joint reference is an analytic function of t written here
(not the desired path), so the laws are checked apart from inverse kinematics.
"""

from dataclasses import replace
import functools
from pathlib import Path
import re

import numpy as np
from numpy.testing import assert_allclose
import pytest
import sympy as sp

from fjr_controller import laws
from fjr_controller.engine import design_state_function
from fjr_controller.laws import LAWS, law
from fjr_controller.trial import Controller, setup_trial
from fjr_sim.path import JointReference
from fjr_sim.robot import parameters, robot_chain

SAMPLES = 60  # random states per check (the brief asks for ≥ 50)
GAINS4 = (1.0e4, 4000.0, 600.0, 40.0)  # (s + 10)⁴, ascending k0 … k3
GAINS2 = (100.0, 20.0)  # (s + 10)², (kp, kd)

# ---------------------------------------------------------------------------------------------
# Independent symbolic model.

PARAMS = sp.symbols('l1 l2 m1 m2 lc1 lc2 I1 I2 mt Jr K', positive=True)
l1, l2, m1, m2, lc1, lc2, I1, I2, mt, Jr, K = PARAMS
t = sp.Symbol('t', real=True)


def _lagrangian_terms(q, dq):
    """Kinetic energy of links and tip mass: D(q) (Hessian in q̇) and c = Ḋ·q̇ − ∂T/∂q."""
    q1, q2 = q
    dq1, dq2 = dq
    # Positions of link 1's centre, link 2's centre and the tip; q2 is relative to link 1.
    p1 = sp.Matrix([lc1 * sp.cos(q1), lc1 * sp.sin(q1)])
    p2 = sp.Matrix([l1 * sp.cos(q1) + lc2 * sp.cos(q1 + q2),
                    l1 * sp.sin(q1) + lc2 * sp.sin(q1 + q2)])
    pt = sp.Matrix([l1 * sp.cos(q1) + l2 * sp.cos(q1 + q2),
                    l1 * sp.sin(q1) + l2 * sp.sin(q1 + q2)])
    qv, dqv = sp.Matrix([q1, q2]), sp.Matrix([dq1, dq2])

    def vel(p):
        return p.jacobian(qv) * dqv

    T = (m1 * vel(p1).dot(vel(p1)) + I1 * dq1 ** 2 + m2 * vel(p2).dot(vel(p2))
         + I2 * (dq1 + dq2) ** 2 + mt * vel(pt).dot(vel(pt))) / 2
    D = sp.hessian(T, dqv).applyfunc(lambda e: sp.fu(sp.expand(e)))  # T = ½·q̇ᵀ·D·q̇
    # Euler–Lagrange: d/dt ∂T/∂q̇ − ∂T/∂q = D·q̈ + Ḋ·q̇ − ½·q̇ᵀ·(∂D/∂q)·q̇.
    dD = sum((sp.diff(D, qi) * dqi for qi, dqi in zip(qv, dqv)), sp.zeros(2, 2))
    c = dD * dqv - sp.Matrix([(dqv.T * sp.diff(D, qi) * dqv)[0] / 2 for qi in qv])
    return D, c.applyfunc(sp.expand)


@functools.lru_cache(maxsize=1)
def flexible_model():
    """Lambdified q̈(x), q⃛(x) and q⁗(x, tau) of the flexible arm; also D(q) and c(q, q̇)."""
    xs = sp.symbols('q1 q2 th1 th2 dq1 dq2 dth1 dth2', real=True)
    q1, q2, th1, th2, dq1, dq2, dth1, dth2 = xs
    tau = sp.symbols('tau1 tau2', real=True)
    D, c = _lagrangian_terms((q1, q2), (dq1, dq2))
    spring = K * sp.Matrix([th1 - q1, th2 - q2])
    ddq = D.LUsolve(spring - c)
    ddth = (sp.Matrix(tau) - spring) / Jr
    field = sp.Matrix([dq1, dq2, dth1, dth2, ddq[0], ddq[1], ddth[0], ddth[1]])
    xv = sp.Matrix(xs)
    d3q = ddq.jacobian(xv) * field  # q̈ does not depend on θ̇, so tau does not enter q⃛
    d4q = d3q.jacobian(xv) * field
    args = (*xs, *tau, *PARAMS)
    return {
        'ddq': sp.lambdify(args, list(ddq), cse=True),
        'd3q': sp.lambdify(args, list(d3q), cse=True),
        'd4q': sp.lambdify(args, list(d4q), cse=True),
        'D': sp.lambdify((q1, q2, *PARAMS), D.tolist(), cse=True),
        'c': sp.lambdify((q1, q2, dq1, dq2, *PARAMS), list(c), cse=True),
    }


# An analytic joint reference, and everything the laws need of it, as functions of t.
Q_D = (sp.Rational(3, 10)
       + sp.Rational(2, 5) * sp.sin(sp.Rational(13, 10) * t + sp.Rational(1, 5)),
       sp.Rational(6, 5) + sp.Rational(1, 2) * sp.cos(sp.Rational(7, 10) * t))


@functools.lru_cache(maxsize=1)
def reference_functions():
    """Lambdified q_d⁽ⁿ⁾(t), n = 0 … 4, and th_d(t), θ̇_d(t), θ̈_d(t) with params."""
    jets = [[sp.diff(qi, t, n) for qi in Q_D] for n in range(5)]
    qs = sp.symbols('q1 q2 dq1 dq2', real=True)
    D, c = _lagrangian_terms(qs[:2], qs[2:])
    on_path = dict(zip(qs, (*jets[0], *jets[1])))
    D, c = D.subs(on_path), c.subs(on_path)
    # Flexible inverse dynamics: K·(th_d − q_d) = D(q_d)·q̈_d + c(q_d, q̇_d).
    th_d = sp.Matrix(Q_D) + (D * sp.Matrix(jets[2]) + c) / K
    rotor = [list(th_d), list(th_d.diff(t)), list(th_d.diff(t, 2))]
    return ([sp.lambdify(t, j) for j in jets],
            [sp.lambdify((t, *PARAMS), r, cse=True) for r in rotor])


def analytic_reference(time):
    """JointReference of Q_D at time [s] (exact derivatives)."""
    jets, _ = reference_functions()
    return JointReference(*(tuple(float(v) for v in f(time)) for f in jets))


class AnalyticJets:
    """The analytic reference as the laws consume it: column(t) is the 5n jet at t."""

    def column(self, time):
        """[q_d, q̇_d, q̈_d, q⃛_d, q⁗_d] at time [s]."""
        return np.concatenate(analytic_reference(time))


def make_law(method, robot, payload, gains, reference=None):
    """The compiled law `method` on the model of `robot` carrying `payload` [kg]."""
    return Controller(robot_chain(robot), robot.gravity, method, reference or AnalyticJets(),
                      parameters(robot, float(payload)), gains)


def design_state(method, robot, payload, r0):
    """The law's design initial state (fjr_controller.engine) for the jet r0 at t = 0."""
    f = design_state_function(robot_chain(robot), robot.gravity, method)
    return np.asarray(f(np.concatenate(r0), parameters(robot, payload)).full()).reshape(-1)


def params_of(robot, payload):
    """Numeric values of PARAMS for a robot and payload."""
    r = robot
    return (r.l1, r.l2, r.m1, r.m2, r.lc1, r.lc2, r.I1, r.I2, r.m_ee + payload, r.Jr, r.K)


def random_states(rng, n):
    """Random states (n × 8) near a plausible operating region (any q2: D is never singular)."""
    q = rng.uniform([-np.pi, 0.1], [np.pi, np.pi - 0.1], size=(n, 2))
    th = q + rng.uniform(-0.3, 0.3, size=(n, 2))
    dq = rng.uniform(-1.5, 1.5, size=(n, 2))
    dth = dq + rng.uniform(-1.0, 1.0, size=(n, 2))
    return np.column_stack((q, th, dq, dth))


@pytest.fixture(params=['paper', 'other'])
def robot(request, paper_config):
    """The default robot and one whose every parameter differs (catches swapped fields)."""
    r = paper_config.robot
    if request.param == 'paper':
        return r
    return replace(r, l1=0.9, l2=1.15, m1=1.3, m2=0.8, lc1=0.42, lc2=0.61, I1=0.07, I2=0.095,
                   m_ee=0.15, Jr=2.4, K=37.0)


# ---------------------------------------------------------------------------------------------
# The laws.


def test_link_fl_gives_q4_equal_to_v(robot):
    """link_fl: q⁗ under the law's torque equals v = q_d⁗ − k3·e⃛ − k2·ë − k1·ė − k0·e.

    Reference: q⁗(x, tau) from differentiating the sympy Lagrangian model twice along its vector
    field; e⁽ⁿ⁾ from q̈(x), q⃛(x) of the same model and the analytic reference. 60 seeded random
    states, times and payloads. Tolerance: 1e-9 relative to the size of the terms of v.
    """
    m = flexible_model()
    rng = np.random.default_rng(20240601)
    for x, time, payload in zip(random_states(rng, SAMPLES), rng.uniform(0.0, 5.0, SAMPLES),
                                rng.uniform(0.0, 2.0, SAMPLES)):
        p = params_of(robot, payload)
        law = make_law('link_fl', robot, payload, GAINS4)
        tau = law.torque(float(time), tuple(x))
        r = analytic_reference(time)
        ddq = np.array(m['ddq'](*x, 0.0, 0.0, *p))
        d3q = np.array(m['d3q'](*x, 0.0, 0.0, *p))
        d4q = np.array(m['d4q'](*x, *tau, *p))
        e = np.array([x[0:2] - r.q, x[4:6] - r.dq, ddq - r.ddq, d3q - r.d3q])
        k0, k1, k2, k3 = GAINS4
        terms = np.array([r.d4q, -k3 * e[3], -k2 * e[2], -k1 * e[1], -k0 * e[0]])
        v = terms.sum(axis=0)
        assert_allclose(d4q, v, rtol=0.0, atol=1e-9 * np.abs(terms).max())


def test_link_fl_is_not_trivially_satisfied(paper_config):
    """A wrong torque (the law's plus 1e-3 N·m) breaks q⁗ = v: the check above can fail.

    Reference: the same sympy q⁗, affine in tau through D⁻¹·K/Jr (order 10 (rad/s⁴)/(N·m) here),
    so 1e-3 N·m moves q⁗ by ~1e-2 rad/s⁴, far more than the 1e-9 relative tolerance.
    """
    robot = paper_config.robot
    m = flexible_model()
    x = random_states(np.random.default_rng(7), 1)[0]
    p = params_of(robot, 0.5)
    law = make_law('link_fl', robot, 0.5, GAINS4)
    tau = law.torque(1.0, tuple(x))
    good = np.array(m['d4q'](*x, *tau, *p))
    bad = np.array(m['d4q'](*x, tau[0] + 1e-3, tau[1], *p))
    assert np.max(np.abs(bad - good)) > 1e-5


def test_rotor_fl_gives_rotor_acceleration_v(robot):
    """rotor_fl: θ̈ = (tau − K·(th − q))/Jr equals v = θ̈_d − kd·(θ̇ − θ̇_d) − kp·(th − th_d).

    Reference: th_d(t) = q_d + K⁻¹·(D(q_d)·q̈_d + c) built with sympy from the Lagrangian D, c and
    the analytic q_d(t), differentiated twice in t with sympy. 60 seeded random states, times,
    payloads; kp, kd distinct (100, 20). Tolerance 1e-9 relative to the terms of v.
    """
    _, rotor = reference_functions()
    rng = np.random.default_rng(314)
    kp, kd = GAINS2
    for x, time, payload in zip(random_states(rng, SAMPLES), rng.uniform(0.0, 5.0, SAMPLES),
                                rng.uniform(0.0, 2.0, SAMPLES)):
        p = params_of(robot, payload)
        law = make_law('rotor_fl', robot, payload, GAINS2)
        tau = np.array(law.torque(float(time), tuple(x)))
        th, dth, q = x[2:4], x[6:8], x[0:2]
        th_d, dth_d, ddth_d = (np.array(f(time, *p)) for f in rotor)
        ddth = (tau - robot.K * (th - q)) / robot.Jr
        terms = np.array([ddth_d, -kd * (dth - dth_d), -kp * (th - th_d)])
        assert_allclose(ddth, terms.sum(axis=0), rtol=0.0, atol=1e-9 * np.abs(terms).max())


def test_joint_fl_formula(robot):
    """joint_fl: tau_i = Jr·D_ii·v_i/K + Jr·q̈_i + K·(th_i − q_i), docs/design.md's formula.

    Reference: recomputed here with D_ii from the sympy Lagrangian at the current q2,
    q̈_i = K·(th_i − q_i)/D_ii, q⃛_i = K·(θ̇_i − q̇_i)/D_ii and the 4th-order v_i; also the design
    property it encodes: on the decoupled model D_ii·q̈_i = K·(th_i − q_i) with D_ii constant,
    q⁗_i = K·(θ̈_i − q̈_i)/D_ii = v_i. 60 seeded random states. Tolerance 1e-9 relative.
    """
    m = flexible_model()
    rng = np.random.default_rng(2718)
    k0, k1, k2, k3 = GAINS4
    Kr, Jr_ = robot.K, robot.Jr
    for x, time, payload in zip(random_states(rng, SAMPLES), rng.uniform(0.0, 5.0, SAMPLES),
                                rng.uniform(0.0, 2.0, SAMPLES)):
        p = params_of(robot, payload)
        law = make_law('joint_fl', robot, payload, GAINS4)
        tau = np.array(law.torque(float(time), tuple(x)))
        r = analytic_reference(time)
        D = np.array(m['D'](x[0], x[1], *p))
        dii = np.diag(D)
        q, th, dq, dth = x[0:2], x[2:4], x[4:6], x[6:8]
        a = Kr * (th - q) / dii
        j = Kr * (dth - dq) / dii
        v = (np.array(r.d4q) - k3 * (j - r.d3q) - k2 * (a - r.ddq) - k1 * (dq - r.dq)
             - k0 * (q - r.q))
        expected = Jr_ * dii * v / Kr + Jr_ * a + Kr * (th - q)
        assert_allclose(tau, expected, rtol=1e-12, atol=1e-12 * np.abs(expected).max())
        ddth = (tau - Kr * (th - q)) / Jr_
        d4q_decoupled = Kr * (ddth - a) / dii
        assert_allclose(d4q_decoupled, v, rtol=0.0, atol=1e-9 * np.abs(v).max() + 1e-9)


def test_feedforward_is_rigid_inverse_dynamics(robot):
    """Feedforward: tau = (D(q_d) + Jr·I)·q̈_d + c(q_d, q̇_d), whatever the state.

    Reference: Euler–Lagrange equations of the rigid arm (links, tip mass and rotors turning with
    the links, ½·Jr·(q̇1² + q̇2²)) derived with sympy, at the analytic reference. 60 seeded times
    and payloads, each at a different random state. Tolerance 1e-12 relative.
    """
    m = flexible_model()
    rng = np.random.default_rng(99)
    for x, time, payload in zip(random_states(rng, SAMPLES), rng.uniform(0.0, 5.0, SAMPLES),
                                rng.uniform(0.0, 2.0, SAMPLES)):
        p = params_of(robot, payload)
        law = make_law('feedforward', robot, payload, ())
        tau = np.array(law.torque(float(time), tuple(x)))
        r = analytic_reference(time)
        D = np.array(m['D'](*r.q, *p)) + robot.Jr * np.eye(2)
        expected = D @ np.array(r.ddq) + np.array(m['c'](*r.q, *r.dq, *p))
        assert_allclose(tau, expected, rtol=1e-12, atol=1e-12)
        assert law.torque(float(time), tuple(x + 0.1)) == tuple(tau)


def test_the_registry_holds_the_four_laws():
    """LAWS lists docs/design.md §1's four controllers in the study's order; law() looks them up.

    Every module of fjr_controller/laws that defines a NAME is among them. An unknown name is
    refused naming the known ones.
    """
    assert list(LAWS) == ['link_fl', 'rotor_fl', 'joint_fl', 'feedforward']
    folder = Path(laws.__file__).parent  # every law module there is registered, none forgotten
    assert {p.stem for p in folder.glob('*.py')
            if re.search(r'^NAME = ', p.read_text(), re.M)} == set(LAWS)
    for name, entry in LAWS.items():
        assert law(name) is entry and entry.name == name and entry.summary
    message = "unknown controller.method 'pid'; known: link_fl, rotor_fl, joint_fl, feedforward"
    with pytest.raises(ValueError, match=re.escape(message)):
        law('pid')


def test_the_laws_differ(paper_config):
    """At one state the four laws give four different torques (no law is wired to another)."""
    x = tuple(random_states(np.random.default_rng(8), 1)[0])
    gains = {'link_fl': GAINS4, 'rotor_fl': GAINS2, 'joint_fl': GAINS4, 'feedforward': ()}
    torques = {m: make_law(m, paper_config.robot, 0.5, g).torque(1.0, x) for m, g in gains.items()}
    assert len(set(torques.values())) == 4, torques


# ---------------------------------------------------------------------------------------------
# Initial state and the controller's model.

METHODS = ('link_fl', 'rotor_fl', 'joint_fl', 'feedforward')


@pytest.mark.parametrize('method', METHODS)
def test_initial_state_design_rule(robot, method):
    """'design': springs as the controller's own design model predicts (docs/design.md §1).

    Reference: link_fl, rotor_fl: th = th_d(0), θ̇ = θ̇_d(0) from the sympy flexible inverse
    dynamics; joint_fl: th_i = q_i + D_ii·q̈_d,i/K, θ̇_i = q̇_i + D_ii·q⃛_d,i/K with the sympy D;
    feedforward: th = q, θ̇ = q̇. Links on the reference: q = q_d(0), q̇ = q̇_d(0) (nonzero here).
    Tolerance 1e-12 rad.
    """
    m = flexible_model()
    _, rotor = reference_functions()
    payload = 0.7
    p = params_of(robot, payload)
    r = analytic_reference(0.0)
    x = design_state(method, robot, payload, r)
    assert_allclose(x[[0, 1, 4, 5]], [*r.q, *r.dq], rtol=0.0, atol=1e-15)
    if method in ('link_fl', 'rotor_fl'):
        th, dth = rotor[0](0.0, *p), rotor[1](0.0, *p)
    elif method == 'joint_fl':
        dii = np.diag(np.array(m['D'](*r.q, *p)))
        th = np.array(r.q) + dii * np.array(r.ddq) / robot.K
        dth = np.array(r.dq) + dii * np.array(r.d3q) / robot.K
    else:
        th, dth = r.q, r.dq
    assert_allclose(x[[2, 3, 6, 7]], [*th, *dth], rtol=0.0, atol=1e-12)


def test_design_state_starts_link_fl_without_error(paper_config):
    """On the link_fl design state the link errors e, ė, ë, e⃛ are all zero at t = 0.

    Reference: q̈(x0), q⃛(x0) of the sympy flexible model against the analytic reference. This is
    what 'the springs start as the design model predicts' means for a relative-degree-4 output.
    Tolerance 1e-12.
    """
    m = flexible_model()
    robot = paper_config.robot
    p = params_of(robot, 0.3)
    r = analytic_reference(0.0)
    x = design_state('link_fl', robot, 0.3, r)
    assert_allclose(m['ddq'](*x, 0.0, 0.0, *p), r.ddq, rtol=0.0, atol=1e-12)
    assert_allclose(m['d3q'](*x, 0.0, 0.0, *p), r.d3q, rtol=0.0, atol=1e-12)


@pytest.mark.parametrize('method', METHODS)
def test_initial_state_rest_rule(paper_config, method):
    """'rest': unloaded springs for every method, th = q_d(0), θ̇ = q̇_d(0) (docs/design.md §1).

    Reference: the trial's reference jet at t = 0; exact equality.
    """
    cfg = replace(paper_config, controller=replace(paper_config.controller, method=method,
                                                   initial_state='rest'))
    setup = setup_trial(cfg, 1.0)
    r = setup.reference.column(0.0)
    assert setup.x0 == (*r[:2], *r[:2], *r[2:4], *r[2:4])


@pytest.mark.parametrize('method', METHODS)
def test_setup_trial_uses_the_rule_and_model_payload(paper_config, method):
    """setup_trial's x0 is initial_state of the controller's model, on the path at t = 0.

    Reference: the design state of the model with model_payload (0.4 kg, not the true 1.2 kg) at
    the trial's own reference at t = 0, exact equality (rest: th = q); q(0) from the closed-form
    inverse kinematics of the tip at t = 0 (x = y = 1.05 m, elbow up), to 1e-12 rad; q̇(0) = 0
    since ẋ_d(0) = 0.
    """
    cfg = paper_config
    for rule in ('design', 'rest'):
        c = replace(cfg, controller=replace(cfg.controller, method=method, initial_state=rule,
                                            model_knows_payload=False, model_payload=0.4))
        setup = setup_trial(c, 1.2)
        r0 = setup.reference.column(0.0)
        if rule == 'design':
            expected = design_state(method, cfg.robot, 0.4, np.split(r0, 5))
            assert setup.x0 == tuple(expected)
            if method != 'feedforward':  # gravity-free plane: feedforward starts unloaded
                other = design_state(method, cfg.robot, 1.2, np.split(r0, 5))
                assert np.max(np.abs(other - expected)) > 1e-6
        else:
            assert setup.x0 == (*r0[:2], *r0[:2], *r0[2:4], *r0[2:4])
        q2 = np.arccos((2 * 1.05 ** 2 - 2.0) / 2.0)
        q1 = np.arctan2(1.05, 1.05) - np.arctan2(np.sin(q2), 1.0 + np.cos(q2))
        assert_allclose(setup.x0[:2], (q1, q2), rtol=0.0, atol=1e-12)
        assert setup.x0[4:6] == (0.0, 0.0)


@pytest.mark.parametrize('method', METHODS)
def test_model_payload_differs_from_true_payload(paper_config, method):
    """model_knows_payload False: the law runs on model_payload, not the true payload.

    Reference: the same law built directly on the model with payload 0 gives identical torques
    at 60 seeded states; the law on the true payload (1.5 kg) gives different ones (by more than
    1e-6 N·m somewhere), so the option changes the torque.
    """
    cfg = paper_config
    spec = replace(cfg.controller, method=method)
    blind = setup_trial(replace(cfg, controller=replace(spec, model_knows_payload=False,
                                                        model_payload=0.0)), 1.5)
    knows = setup_trial(replace(cfg, controller=spec), 1.5)
    assert (blind.payload, blind.model_payload) == (1.5, 0.0)
    assert (knows.payload, knows.model_payload) == (1.5, 1.5)
    direct = make_law(method, cfg.robot, 0.0, blind.gains, blind.reference)
    rng = np.random.default_rng(5)
    differences = []
    for x, time in zip(random_states(rng, SAMPLES), rng.uniform(0.0, 5.0, SAMPLES)):
        state, time = tuple(x), float(time)
        assert blind.law.torque(time, state) == direct.torque(time, state)
        differences.append(np.subtract(blind.law.torque(time, state),
                                       knows.law.torque(time, state)))
    assert np.max(np.abs(differences)) > 1e-6
