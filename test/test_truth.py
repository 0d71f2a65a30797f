"""Truth against model: the plant's own parameters, the robust draws, and trials with model error.

References: the true parameters computed here by hand ((1 + e)·p); the documented draw
(numpy default_rng([robust.seed, i]): eight uniforms in [−1, 1), then the sensing seed); and, for
whole trials, a loop written here: Spong's model in matrix form from docs/design.md's formulas,
integrated over each control period by scipy's DOP853 (rtol 1e-12) with the clipped torque held,
the controller fed the documented delayed, noisy measurement. Only the control law itself is
fjr's (tested in test_laws).
"""

from dataclasses import replace

import numpy as np
from numpy.testing import assert_allclose
import pytest
from reference.planar2 import ArmModel
from scipy.integrate import solve_ivp

from fjr_controller.trial import run_trial, setup_trial
from fjr_controller.verdict import evaluate
from fjr_sim.params import ConfigError, PlantError, Robust, Sensing, joint_values
from fjr_sim.robot import numeric, parameters
from fjr_sim.truth import draw_config

# The uncertain parameters of the planar arm in the order of a draw's uniforms (n = 2): K and Jr
# once for both joints, then the mass, centre of mass and inertia of link 1 and link 2.
DRAWN = ('K', 'Jr', 'mass1', 'mass2', 'com1', 'com2', 'inertia1', 'inertia2')
ERRORS = {'K': (0.1, -0.2), 'Jr': -0.05, 'mass': (0.2, -0.1), 'com': (0.03, -0.02),
          'inertia': (0.5, -0.3)}


def hand_true_robot(robot, errors):
    """The planar robot with each uncertain value scaled by 1 + its error, by hand."""
    def e(name, i):
        value = errors.get(name, 0.0)
        return value[i] if isinstance(value, tuple) else value
    return replace(robot, K=robot.K, Jr=robot.Jr,
                   m1=(1 + e('mass', 0)) * robot.m1, m2=(1 + e('mass', 1)) * robot.m2,
                   lc1=(1 + e('com', 0)) * robot.lc1, lc2=(1 + e('com', 1)) * robot.lc2,
                   I1=(1 + e('inertia', 0)) * robot.I1, I2=(1 + e('inertia', 1)) * robot.I2)


def test_true_parameters_scale_each_uncertain_value(paper_config):
    """P of the true plant: K, Jr = (1 + e)·model, per joint; link scales 1 + e; tip exact.

    Reference: the layout of fjr_sim.arm.param_layout by hand; and the true plant's M(q) and
    c(q, q̇) against reference.planar2.ArmModel of the robot with m_i, lc_i, I_i scaled by hand
    (1e-13 relative; the model agrees with planar2 to ~1e-15 there).
    """
    robot = replace(paper_config.robot, payload_gyration=0.05)
    payload = 0.4
    p = parameters(robot, payload, PlantError(**ERRORS))
    j = payload * 0.05 ** 2  # the payload body: m, m·c = 0, m·J = m·ρ²·1 (fjr_sim.payload)
    assert_allclose(p, [0.0, payload, 0.0, 0.0, 0.0, j, j, j, 0.0, 0.0, 0.0, 1.1 * 20.0,
                        0.8 * 20.0, 0.95 * 3.0, 0.95 * 3.0, 1.2, 0.9, 1.03, 0.98, 1.5, 0.7],
                    rtol=1e-15, atol=0.0)
    assert np.array_equal(parameters(robot, payload, PlantError()), parameters(robot, payload))
    arm = numeric(robot)
    hand = ArmModel(hand_true_robot(robot, ERRORS), payload)
    rng = np.random.default_rng(3)
    for _ in range(50):
        q, dq = rng.uniform(-np.pi, np.pi, 2), rng.uniform(-2.0, 2.0, 2)
        d11, d12, d22 = hand.mass_matrix(q[1])
        assert_allclose(arm.mass_matrix(q, p), [[d11, d12], [d12, d22]], rtol=1e-13, atol=0)
        assert_allclose(arm.bias(q, dq, p), hand.bias(q[1], *dq), rtol=1e-13, atol=1e-13)


def test_a_draw_is_the_documented_uniform_draw(paper_config):
    """Draw i: e = plant_error + half·u, u = default_rng([seed, i]).uniform(−1, 1, 8); seed.

    For two joints the 8 uniforms are K, Jr (one each for both joints), then mass, com and
    inertia of links 1 and 2: the stream of the old per-field draw (K, Jr, m1, m2, lc1, …, I2).
    """
    cfg = replace(paper_config, plant_error=PlantError(K=0.05),
                  robust=Robust(draws=4, seed=9, K=0.1, Jr=0.2, mass=0.05))
    half = {'K': 0.1, 'Jr': 0.2, 'mass1': 0.05, 'mass2': 0.05}
    for i in range(4):
        rng = np.random.default_rng([9, i])
        u = dict(zip(DRAWN, rng.uniform(-1.0, 1.0, 8).tolist(), strict=True))
        seed = int(rng.integers(0, 2 ** 63 - 1))
        drawn = draw_config(cfg, i).plant_error
        want = {name: (0.05 if name == 'K' else 0.0) + half.get(name, 0.0) * u[name]
                for name in DRAWN}
        assert drawn.K == (want['K'],) * 2 and drawn.Jr == (want['Jr'],) * 2
        for name in ('mass', 'com', 'inertia'):
            assert getattr(drawn, name) == (want[f'{name}1'], want[f'{name}2']), name
        assert draw_config(cfg, i).sensing.seed == seed
        assert draw_config(cfg, i).robust == cfg.robust
        assert draw_config(cfg, i).robot == cfg.robot
    assert draw_config(cfg, 1) != draw_config(cfg, 2)
    assert draw_config(cfg, 1) == draw_config(cfg, 1)
    other = replace(cfg, robust=replace(cfg.robust, seed=10))
    assert draw_config(other, 1).plant_error != draw_config(cfg, 1).plant_error


@pytest.mark.parametrize('index', [-1, 1.5, True, '2'])
def test_a_bad_draw_index_is_refused(paper_config, index):
    """A draw index is an integer ≥ 0."""
    with pytest.raises(ConfigError, match='draw'):
        draw_config(paper_config, index)


def _band(motor, tau, speed):
    drop = motor.tau_stall / motor.w_noload * speed
    return min(max(tau, -motor.tau_stall - drop), motor.tau_stall - drop)


def reference_states(config, payload, normals):
    """The trial's true states by the independent loop described in the module docstring."""
    setup = setup_trial(config, payload)
    r = config.robot
    e = config.plant_error
    K, Jr, m, lc, inertia = (1.0 + np.array(joint_values(name, getattr(e, name), 2))
                             for name in ('K', 'Jr', 'mass', 'com', 'inertia'))
    K, Jr = K * r.K, Jr * r.Jr
    m1, m2 = m * (r.m1, r.m2)
    lc1, lc2 = lc * (r.lc1, r.lc2)
    I1, I2 = inertia * (r.I1, r.I2)
    I2 = I2 + payload * r.payload_gyration ** 2
    mt = r.m_ee + payload
    l1, l2 = r.l1, r.l2

    def f(_, x, tau):
        q, th, dq, dth = x[0:2], x[2:4], x[4:6], x[6:8]
        c2, s2 = np.cos(q[1]), np.sin(q[1])
        D11 = (m1 * lc1 ** 2 + I1 + I2 + m2 * (l1 ** 2 + lc2 ** 2 + 2 * l1 * lc2 * c2)
               + mt * (l1 ** 2 + l2 ** 2 + 2 * l1 * l2 * c2))
        D12 = I2 + m2 * (lc2 ** 2 + l1 * lc2 * c2) + mt * (l2 ** 2 + l1 * l2 * c2)
        D22 = I2 + m2 * lc2 ** 2 + mt * l2 ** 2
        C = l1 * (m2 * lc2 + mt * l2) * s2
        bias = np.array([-C * dq[1] ** 2 - 2 * C * dq[0] * dq[1], C * dq[0] ** 2])
        ddq = np.linalg.solve([[D11, D12], [D12, D22]], K * (th - q) - bias)
        ddth = (np.asarray(tau) - K * (th - q)) / Jr
        return np.concatenate((dq, dth, ddq, ddth))

    s = config.sensing
    sigma = np.array([s.position_noise] * 4 + [s.velocity_noise] * 4)
    x = np.array(setup.x0, dtype=float)
    states, seen = [x], []
    period = setup.period_ns / 1e9
    for k in range(setup.steps + 1):
        seen.append(states[k] + sigma * normals[k])
        y = seen[max(k - s.delay_steps, 0)]
        if k == setup.steps:
            break
        tau = setup.law.torque(k * period, tuple(float(v) for v in y))
        applied = [_band(config.motor, t, x[6 + i]) for i, t in enumerate(tau)]
        x = solve_ivp(f, (0.0, period), x, method='DOP853', rtol=1e-12, atol=1e-14,
                      args=(applied,)).y[:, -1]
        states.append(x)
    return np.array(states)


@pytest.mark.parametrize('method', ['link_fl', 'rotor_fl', 'joint_fl', 'feedforward'])
def test_model_error_trial_matches_an_independent_loop(paper_config, method):
    """K1 +8 %, Jr −6 %, m2 +5 %, lc1 −3 % in the plant only, one period of delay, noise, ρ 5 cm.

    The controller's model does not know the payload (0.3 kg true, 0.2 kg in the model). States
    agree to 1e-9 rad (RK4 at 1 ms against DOP853 at 1e-12), over the path's first second.
    """
    cfg = replace(
        paper_config,
        robot=replace(paper_config.robot, payload_gyration=0.05),
        path=replace(paper_config.path, duration=1.0),
        controller=replace(paper_config.controller, method=method, model_knows_payload=False,
                           model_payload=0.2),
        plant_error=PlantError(K=(0.08, 0.0), Jr=-0.06, mass=(0.0, 0.05), com=(-0.03, 0.0)),
        sensing=Sensing(delay_steps=1, position_noise=1e-6, velocity_noise=1e-5, seed=5))
    trial = run_trial(cfg, 0.3)
    rng = np.random.default_rng(5)
    normals = rng.standard_normal((4096, 8))
    expected = reference_states(cfg, 0.3, normals)
    assert trial.complete and len(trial.t) == len(expected)
    assert_allclose(trial.state, expected, rtol=0.0, atol=1e-9)
    # What the controller saw at sample k is the noisy sample k − 1.
    assert_allclose(trial.measured[1:], trial.state[:-1] + np.array(
        [1e-6] * 4 + [1e-5] * 4) * normals[:len(expected) - 1], rtol=0.0, atol=1e-15)


def test_the_truth_changes_the_trial_and_the_verdict_uses_it(paper_config):
    """A stiffer true plant moves the arm differently; the tip error is the true tip's.

    Reference: the tip of trial.state by forward kinematics written here.
    """
    base = replace(paper_config, controller=replace(paper_config.controller, method='rotor_fl'))
    exact = run_trial(base, 0.5)
    stiff = run_trial(replace(base, plant_error=PlantError(K=0.2)), 0.5)
    assert not np.array_equal(exact.state, stiff.state)
    q1, q2 = stiff.state[:, 0], stiff.state[:, 1]
    tip = np.column_stack((np.cos(q1) + np.cos(q1 + q2), np.sin(q1) + np.sin(q1 + q2),
                           np.zeros_like(q1)))
    assert_allclose(stiff.tip, tip, rtol=0.0, atol=1e-15)
    v = evaluate(stiff, paper_config.study.r_p)
    assert not np.any(stiff.tip_d[:, 2])
    worst = float(np.max(np.hypot(*(tip - stiff.tip_d)[:, :2].T)))
    assert v.accuracy.worst == pytest.approx(worst, rel=0.0, abs=1e-15)  # the tips' 1e-15 m


def test_the_noise_stream_does_not_depend_on_the_payload(paper_config):
    """Measured − true is σ·n_k with the same n_k at 0.2 kg and at 0.6 kg (common random numbers).

    Reference: the documented stream, default_rng(seed).standard_normal((4096, 8)).
    """
    cfg = replace(paper_config, sensing=Sensing(position_noise=1e-6, velocity_noise=1e-5,
                                                seed=21),
                  controller=replace(paper_config.controller, method='rotor_fl'))
    normals = np.concatenate([b for b in (np.random.default_rng(21).standard_normal((4096, 8)),
                                          np.random.default_rng(21).standard_normal(
                                              (8192, 8))[4096:])])
    sigma = np.array([1e-6] * 4 + [1e-5] * 4)
    for payload in (0.2, 0.6):
        trial = run_trial(cfg, payload)
        n = len(trial.t)
        assert_allclose((trial.measured - trial.state) / sigma, normals[:n], rtol=0.0,
                        atol=1e-6)


def test_same_seed_same_trial_other_seed_other_trial(paper_config):
    """Identical seeds give identical arrays; another sensing seed gives another trial."""
    cfg = replace(paper_config, sensing=Sensing(velocity_noise=1e-4, seed=1))
    a, b = run_trial(cfg, 0.4), run_trial(cfg, 0.4)
    assert np.array_equal(a.state, b.state) and np.array_equal(a.tau_cmd, b.tau_cmd)
    c = run_trial(replace(cfg, sensing=replace(cfg.sensing, seed=2)), 0.4)
    assert not np.array_equal(a.tau_cmd, c.tau_cmd)
