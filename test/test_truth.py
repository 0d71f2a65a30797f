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
from scipy.integrate import solve_ivp

from fjr_controller.trial import run_trial, setup_trial
from fjr_dlcc.constraints import evaluate
from fjr_sim.params import ConfigError, PlantError, Robust, Sensing
from fjr_sim.truth import draw_config, true_robot

UNCERTAIN = ('K', 'Jr', 'm1', 'm2', 'lc1', 'lc2', 'I1', 'I2')


def test_true_robot_scales_each_uncertain_parameter(paper_config):
    """True p = (1 + e_p)·p for the eight uncertain fields; the others are the model's."""
    robot = paper_config.robot
    errors = dict(zip(UNCERTAIN, (0.1, -0.05, 0.2, -0.1, 0.03, -0.02, 0.5, -0.3), strict=True))
    truth = true_robot(robot, PlantError(**errors))
    for name, e in errors.items():
        assert getattr(truth, name) == (1.0 + e) * getattr(robot, name), name
    for name in ('l1', 'l2', 'm_ee', 'payload_gyration'):
        assert getattr(truth, name) == getattr(robot, name)
    assert true_robot(robot, PlantError()) is robot


def test_a_draw_is_the_documented_uniform_draw(paper_config):
    """Draw i: e = plant_error + half·u, u = default_rng([seed, i]).uniform(−1, 1, 8); seed."""
    cfg = replace(paper_config, plant_error=PlantError(K=0.05),
                  robust=Robust(draws=4, seed=9, K=0.1, Jr=0.2, m2=0.05))
    for i in range(4):
        rng = np.random.default_rng([9, i])
        u = rng.uniform(-1.0, 1.0, 8)
        seed = int(rng.integers(0, 2 ** 63 - 1))
        drawn = draw_config(cfg, i)
        half = {'K': 0.1, 'Jr': 0.2, 'm2': 0.05}
        for name, ui in zip(UNCERTAIN, u, strict=True):
            centre = 0.05 if name == 'K' else 0.0
            assert getattr(drawn.plant_error, name) == centre + half.get(name, 0.0) * float(ui)
        assert drawn.sensing.seed == seed
        assert drawn.robust == cfg.robust and drawn.robot == cfg.robot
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
    K, Jr = (1 + e.K) * r.K, (1 + e.Jr) * r.Jr
    m1, m2 = (1 + e.m1) * r.m1, (1 + e.m2) * r.m2
    lc1, lc2 = (1 + e.lc1) * r.lc1, (1 + e.lc2) * r.lc2
    I1, I2 = (1 + e.I1) * r.I1, (1 + e.I2) * r.I2 + payload * r.payload_gyration ** 2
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
    """K +8 %, Jr −6 % and m2 +5 % in the plant only, one period of delay, noise, ρ = 0.05 m.

    The controller's model does not know the payload (0.3 kg true, 0.2 kg in the model). States
    agree to 1e-9 rad (RK4 at 1 ms against DOP853 at 1e-12), over the path's first second.
    """
    cfg = replace(
        paper_config,
        robot=replace(paper_config.robot, payload_gyration=0.05),
        path=replace(paper_config.path, duration=1.0),
        controller=replace(paper_config.controller, method=method, model_knows_payload=False,
                           model_payload=0.2),
        plant_error=PlantError(K=0.08, Jr=-0.06, m2=0.05),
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
    tip = np.column_stack((np.cos(q1) + np.cos(q1 + q2), np.sin(q1) + np.sin(q1 + q2)))
    assert_allclose(stiff.tip, tip, rtol=0.0, atol=1e-15)
    v = evaluate(stiff, paper_config.study.r_p)
    assert v.accuracy.worst == float(np.max(np.hypot(*(tip - stiff.tip_d).T)))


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
