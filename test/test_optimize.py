"""The best path (fjr_dlcc.optimize): the largest payload of a rest-to-rest task, and its checks.

References, each independent of the code under test:
- the 9th-order rest-to-rest polynomial's payload, computed here by its own bisection on the
  flexible inverse dynamics (fjr_sim.arm.NumericArm), and the issue's independent figures;
- central finite differences for the transcription's Jacobian and Hessian;
- the returned torques replayed with fjr_sim.replay (its own RK4 loop, not the Plant);
- the analytic inverse kinematics for the shipped task's angles;
- the parameter vector at 0 and 1 kg for the affinity in the payload.
- the band of eq. 9 computed here from the replayed states.
The tasks run at 100 Hz (the infeasible one at 50 Hz; the paper's default arm and task
otherwise) and share one solve (the `solved` fixture) to keep the tests fast; the polynomial's
reference figures are at 1 kHz, and the 8 s task at 1 kHz is bench/optimize_speed.py's.
"""

from dataclasses import replace
import json
import math

from conftest import PAPER_YAML, REPO
import numpy as np
import pytest

from fjr_dlcc import open_loop, optimize
from fjr_dlcc.flat_band import FlatBand
from fjr_dlcc.payload_nlp import PayloadRange, Solution, kkt_residuals, unloaded
from fjr_sim import bspline
from fjr_sim import robot as robots
from fjr_sim.arm import param_layout
from fjr_sim.params import ConfigError, config_from_dict, load_config
from fjr_sim.params_yaml import dump_yaml, load_yaml
from fjr_sim.reference import desired_path
from fjr_sim.replay import replay
from fjr_sim.state import rotor_speeds

TASK_YAML = REPO / 'config' / 'paper_task.yaml'
VERTICAL_YAML = REPO / 'config' / 'planar3_vertical.yaml'
VERTICAL_TASK_YAML = REPO / 'config' / 'planar3_vertical_task.yaml'
RATE_HZ = 100.0


def paper_task(duration=8.0, rate_hz=RATE_HZ):
    """config/paper.yaml + config/paper_task.yaml at `rate_hz`, the task in `duration` [s]."""
    config = load_config(PAPER_YAML, TASK_YAML)
    return replace(config, task=replace(config.task, duration=duration),
                   controller=replace(config.controller, rate_hz=rate_hz))


def overlay(tmp_path, name, sections):
    """A parameters file in tmp_path with `sections` (a dict of sections)."""
    path = tmp_path / name
    path.write_text(dump_yaml({'/**': {'ros__parameters': sections}}))
    return path


# -- the payload in the parameter vector ------------------------------------------------------

@pytest.mark.parametrize('preset', ['paper.yaml', 'planar3_vertical.yaml', 'puma560.yaml'])
@pytest.mark.parametrize('gyration', [0.0, 0.05])
def test_the_parameter_vector_is_affine_in_the_payload(preset, gyration):
    """p(0.37) = p(0) + 0.37·(p(1) − p(0)) to 1e-15: the optimizer's p(m) (its assumption)."""
    config = load_config(REPO / 'config' / preset)
    robot = replace(config.robot, payload_gyration=gyration)
    p0, p1 = robots.parameters(robot, 0.0), robots.parameters(robot, 1.0)
    assert np.max(np.abs(robots.parameters(robot, 0.37) - (p0 + 0.37 * (p1 - p0)))) <= 1e-15


# -- the task section ------------------------------------------------------------------------

def test_the_paper_task_is_the_paper_paths_ends():
    """config/paper_task.yaml's angles are config/paper.yaml's path at t = 0 and T (1e-15 rad)."""
    config = load_config(PAPER_YAML, TASK_YAML)
    ends = desired_path(config.path, config.robot).jets(np.array([0.0, config.path.duration]))
    assert np.max(np.abs(ends[0][:, 0] - config.task.q_start)) <= 1e-15
    assert np.max(np.abs(ends[0][:, 1] - config.task.q_end)) <= 1e-15
    assert config.task.duration == 8.0


JOINT_TASK = {'q_start': [0.05, 1.47], 'q_end': [0.38, 1.57], 'duration': 8.0}
# config/paper_task.yaml's ends as tip poses: the paper path's start and end points [m].
TIP_TASK = {'tip_start': [1.05, 1.05], 'tip_end': [0.55, 1.30], 'seed_q': [0.0, 1.5],
            'duration': 8.0}


def _with_task(paper_config, base=JOINT_TASK, **task):
    """config/paper.yaml with the task `base` changed by `task` (a None value drops a key)."""
    data = paper_config.to_dict()
    data['task'] = {k: v for k, v in {**base, **task}.items() if v is not None}
    return config_from_dict(data)


@pytest.mark.parametrize(('task', 'message'), [
    ({'q_end': [0.05, 1.47]}, r'task\.q_end equals task\.q_start'),
    ({'duration': 0.0}, r'task\.duration = 0\.0 is outside the allowed range \(0, inf\]'),
    ({'duration': -8.0}, r'task\.duration = -8\.0 is outside'),
    ({'duration': math.inf}, r'task\.duration must be finite'),
    ({'q_start': [0.05, math.nan]}, r'task\.q_start\[1\] must be finite'),
    ({'q_end': [0.38]}, r'task\.q_end has 1 values, task\.q_start 2'),
    ({'q_start': [0.05, 'a']}, r'task\.q_start\[1\] must be a number'),
    ({'duration': None}, r'missing key\(s\) task\.duration'),
    ({'band_reserve': 1.0}, r'task\.band_reserve = 1\.0 is outside the allowed range \[0, 1\)'),
    ({'band_reserve': -0.1}, r'task\.band_reserve = -0\.1 is outside'),
])
def test_a_bad_task_is_refused_naming_its_key(paper_config, task, message):
    """The task section refuses what is no rest-to-rest motion, naming the key."""
    with pytest.raises(ConfigError, match=message):
        _with_task(paper_config, **task)


@pytest.mark.parametrize(('task', 'message'), [
    ({'q_start': [0.1, 0.2, 0.3], 'q_end': [0.3, 0.2, 0.1]},
     r'task\.q_start has 3 values; the arm has 2 joints'),
    ({'duration': 8.0005}, r'task\.duration = 8\.0005 s is not a whole number of control '
                           r'periods'),
])
def test_a_task_the_arm_cannot_take_is_refused_naming_its_key(paper_config, task, message):
    """The joint count and the control period are checked against the arm, before any work."""
    with pytest.raises(ConfigError, match=message):
        optimize.task_of(_with_task(paper_config, **task))


@pytest.mark.parametrize(('task', 'message'), [
    ({'tip_end': [0.55]}, r'task\.tip_end has 1 values for the 2 task\.tip_coordinates \(x, y\)'),
    ({'tip_end': [1.05, 1.05]}, r'task\.tip_end equals task\.tip_start'),
    ({'seed_q': None}, r'task\.seed_q is needed with task\.tip_start'),
    ({'q_start': [0.05, 1.47]}, r'task\.q_start and task\.tip_start are both given'),
    ({'tip_start': None}, r'missing key\(s\) task\.q_start or task\.tip_start'),
    ({'tip_coordinates': ['x', 'x']}, r'task\.tip_coordinates names a coordinate twice'),
    ({'tip_coordinates': ['x', 'up']}, r"task\.tip_coordinates\[1\] = 'up' is not one of"),
])
def test_a_bad_tip_task_is_refused_naming_its_key(paper_config, task, message):
    """Tip poses that do not match their coordinates, or come without seed_q, are refused."""
    with pytest.raises(ConfigError, match=message):
        _with_task(paper_config, TIP_TASK, **task)


def test_seed_q_is_for_tip_poses(paper_config):
    """A joint-angle task refuses task.seed_q rather than ignoring it."""
    with pytest.raises(ConfigError, match=r'task\.seed_q is for tip poses'):
        _with_task(paper_config, seed_q=[0.0, 1.5])


def test_tip_poses_solve_to_the_paper_tasks_angles(paper_config):
    """The paper path's end points as tip poses give config/paper_task.yaml's angles (1e-9 rad).

    Reference: those angles, the analytic inverse kinematics of the path's ends (checked to
    1e-15 above); here fjr_sim.ik's Newton from task.seed_q. Mixed ends (joint angles at the
    start, a pose at the end) too; a seed across the elbow takes the other branch.
    """
    shipped = load_config(PAPER_YAML, TASK_YAML).task
    for task in (TIP_TASK, {**TIP_TASK, 'tip_start': None, 'q_start': list(shipped.q_start)}):
        found = optimize.task_of(_with_task(paper_config, task))
        assert np.max(np.abs(found.q_start - shipped.q_start)) <= 1e-9
        assert np.max(np.abs(found.q_end - shipped.q_end)) <= 1e-9
    other = optimize.task_of(_with_task(paper_config, TIP_TASK, seed_q=[1.5, -1.5]))
    assert other.q_end[1] == pytest.approx(-shipped.q_end[1], abs=1e-9)  # elbow negative


@pytest.mark.parametrize(('task', 'message'), [
    ({'tip_end': [3.0, 0.0]}, r'task\.tip_end = \(x = 3 m, y = 0 m\) is out of reach: no joint '
                              r'angles near task\.seed_q'),
    ({'tip_start': [0.0, 2.01]}, r'task\.tip_start = \(x = 0 m, y = 2\.01 m\) is out of reach'),
    ({'tip_coordinates': ['x', 'y', 'z'], 'tip_start': [1.05, 1.05, 0.0],
      'tip_end': [0.55, 1.30, 0.1]},
     r'task\.tip_end: z = 0\.1 m, but the arm cannot move its tip frame in z: it stays at 0 m'),
    ({'tip_coordinates': ['x', 'y', 'yaw'], 'tip_start': [1.05, 1.05, 0.0],
      'tip_end': [0.55, 1.30, 0.0]},
     r'task\.tip_coordinates constrains 3 coordinates the arm can move \(x, y, yaw\) but the '
     r'arm has 2 joints'),
    ({'seed_q': [0.0, 1.5, 0.0]}, r'task\.seed_q has 3 values; the arm has 2 joints'),
    ({'tip_start': None, 'q_start': [0.3832825019689152, 1.5745463355840146]},
     r'the task starts and ends at the same joint angles'),
])
def test_a_tip_pose_the_arm_cannot_take_is_refused_naming_its_key(paper_config, task, message):
    """Unreachable or impossible tip poses are refused before any work, naming the key.

    The paper's arm reaches l1 + l2 = 2 m: (3, 0) m is far beyond, (0, 2.01) m 1 cm beyond.
    """
    with pytest.raises(ConfigError, match=message):
        optimize.task_of(_with_task(paper_config, TIP_TASK, **task))


def test_no_task_is_refused_and_a_study_needs_none(paper_config):
    """A config without a task still loads (studies need none); the optimizer names the keys."""
    assert not paper_config.task.given
    with pytest.raises(ConfigError, match=r'no task: set task\.q_start, task\.q_end'):
        optimize.task_of(paper_config)


def test_the_command_refuses_bad_input_before_any_work(tmp_path, capsys):
    """Exit code 2, the key named on stderr, nothing written."""
    bad = overlay(tmp_path, 'bad.yaml', {'task': {'duration': -1.0}})
    out = tmp_path / 'out'
    code = optimize.main(['--config', str(PAPER_YAML), '--config', str(TASK_YAML),
                          '--config', str(bad), '--out', str(out)])
    assert code == 2
    assert 'task.duration = -1.0 is outside the allowed range' in capsys.readouterr().err
    assert not out.exists()
    code = optimize.main(['--config', str(PAPER_YAML), '--config', str(TASK_YAML),
                          '--out', str(out), '--degree', '4'])
    assert code == 2 and '--degree 4: at least 5' in capsys.readouterr().err
    assert not out.exists()
    for option, message in (('--duration', 'task.duration = 0.0 is outside the allowed range'),
                            ('--band-reserve', 'task.band_reserve = 1.0 is outside')):
        value = '0' if option == '--duration' else '1'
        code = optimize.main(['--config', str(PAPER_YAML), '--config', str(TASK_YAML),
                              '--out', str(out), option, value])
        assert code == 2 and message in capsys.readouterr().err
        assert not out.exists()
    far = overlay(tmp_path, 'far.yaml', {'task': {**TIP_TASK, 'tip_end': [3.0, 0.0]}})
    code = optimize.main(['--config', str(PAPER_YAML), '--config', str(far), '--out', str(out)])
    error = capsys.readouterr().err
    assert code == 2 and 'task.tip_end = (x = 3 m, y = 0 m) is out of reach' in error
    assert 'Traceback' not in error and not out.exists()


# -- the 9th-order polynomial ---------------------------------------------------------------

def polynomial_payload(config, q_start, q_end, duration, tolerance=1e-4):
    """The 9th-order polynomial's largest payload [kg] (None if infeasible unloaded), here.

    At every control sample: τ = Jr·(q̈ + s̈/K) + s must satisfy |τ + (τs/ω0)·θ̇| ≤ τs with
    θ̇ = q̇ + ṡ/K (eq. 9), s and its derivatives from NumericArm's inverse dynamics.
    """
    period = config.controller.period_ns / 1e9
    t = np.arange(round(duration / period) + 1) * period
    s = t / duration
    P = [126 * s ** 5 - 420 * s ** 6 + 540 * s ** 7 - 315 * s ** 8 + 70 * s ** 9,
         (630 * s ** 4 - 2520 * s ** 5 + 3780 * s ** 6 - 2520 * s ** 7 + 630 * s ** 8),
         (2520 * s ** 3 - 12600 * s ** 4 + 22680 * s ** 5 - 17640 * s ** 6 + 5040 * s ** 7),
         (7560 * s ** 2 - 50400 * s ** 3 + 113400 * s ** 4 - 105840 * s ** 5 + 35280 * s ** 6),
         (15120 * s - 151200 * s ** 2 + 453600 * s ** 3 - 529200 * s ** 4 + 211680 * s ** 5)]
    dq = np.asarray(q_end) - np.asarray(q_start)
    jets = np.array([(np.asarray(q_start) if k == 0 else 0.0) + np.outer(P[k], dq)
                     / duration ** k for k in range(5)]).transpose(1, 0, 2)
    numeric = robots.numeric(config.robot)
    n = len(q_start)
    stall, no_load = np.array([config.motor.tau_stall] * n), np.array([config.motor.w_noload] * n)

    def fits(m):
        p = robots.parameters(config.robot, m)
        K, Jr = p[param_layout(n)['K']], p[param_layout(n)['Jr']]
        sp, dsp, ddsp = numeric.inverse_dynamics_jets(jets, p)
        tau = Jr * (jets[:, 2] + ddsp / K) + sp
        return np.all(np.abs(tau + stall / no_load * (jets[:, 1] + dsp / K)) <= stall)

    if not fits(0.0):
        return None
    lo, hi = 0.0, 1.0
    while fits(hi):
        lo, hi = hi, 2 * hi
    while hi - lo > tolerance:
        lo, hi = ((lo + hi) / 2, hi) if fits((lo + hi) / 2) else (lo, (lo + hi) / 2)
    return lo


def test_the_polynomial_reproduces_the_independent_reference():
    """The issue's reference figures for the paper's task at 1 kHz, to their 0.005 kg.

    Infeasible unloaded at 5 s; 0.12 kg at 6 s, 1.77 kg at 8 s, 3.76 kg at 10 s:
    fjr_dlcc.rest_polynomial and the bisection here alike.
    """
    from fjr_dlcc.rest_polynomial import largest_payload

    config = paper_task(rate_hz=1000.0)
    task = config.task
    for duration, expected in ((5.0, None), (6.0, 0.12), (8.0, 1.77), (10.0, 3.76)):
        found = largest_payload(config, task.q_start, task.q_end, duration).payload
        here = polynomial_payload(config, task.q_start, task.q_end, duration)
        if expected is None:
            assert found is None and here is None
        else:
            assert found == pytest.approx(expected, abs=0.005)
            assert here == pytest.approx(found, abs=2e-4)


# -- the transcription ------------------------------------------------------------------------

def _band(config, duration, segments, periods=None, joints=None):
    task = optimize.task_of(config, duration)
    n = len(task.q_start)
    return FlatBand(robots.arm(config.robot), robots.parameters(config.robot, 0.0),
                    robots.parameters(config.robot, 1.0), robots.motor_vector(config.motor, n),
                    task.q_start, task.q_end, bspline.clamped_knots(duration, segments, 9), 9,
                    task.period_ns, task.samples, periods, joints), task


@pytest.mark.parametrize('preset', ['paper', 'vertical'])
def test_the_transcriptions_derivatives_are_its_finite_differences(preset):
    """∂u/∂x and ∇²(λ·u) are central differences' (step 1e-6) to 1e-6 of their size.

    On every period, on a working set of some rows (period, joint), and on a PayloadRange (the
    rows of one working set at the payload, the others unloaded: no derivative in m); the
    Jacobian's nonzeros in CSC order, and the Hessian has no nonzero outside its sparsity.
    """
    if preset == 'paper':
        config = paper_task(2.0)
    else:
        base = load_config(VERTICAL_YAML, VERTICAL_TASK_YAML)
        config = replace(base, controller=replace(base.controller, rate_hz=RATE_HZ))
    rng = np.random.default_rng(7)
    full, _ = _band(config, 2.0, 4)
    joints = rng.random((full.N, full.n)) < 0.5
    some, others = (_band(config, 2.0, 4, np.arange(full.N), rows)[0]
                    for rows in (joints, ~joints))
    for band in (full, some, PayloadRange(some, others)):
        x = rng.normal(scale=0.3, size=band.x_size)
        x[-1] = 0.8
        rows, cols = band.sparsity()
        assert np.array_equal(np.lexsort((rows, cols)), np.arange(len(rows)))
        J = np.zeros((band.constraint_count, band.x_size))
        J[rows, cols] = band.jacobian(x)
        step = 1e-6 * rng.normal(size=band.x_size)
        central = (band.value(x + step) - band.value(x - step)) / 2.0
        assert np.max(np.abs(central - J @ step)) <= 1e-6 * np.max(np.abs(J @ step))
        lam = rng.normal(size=band.constraint_count)
        central = (_gradient(band, x + step, lam) - _gradient(band, x - step, lam)) / 2.0
        H = band.hessian(x, lam)
        assert np.max(np.abs(central - H @ step)) <= 1e-6 * np.max(np.abs(H @ step))
        h_rows, h_cols = band.hessian_sparsity()
        outside = np.ones(H.shape, dtype=bool)
        outside[h_rows, h_cols] = False
        assert not np.any(H[outside])


def _gradient(band, x, lam):
    """(∂u/∂x)ᵀ·λ, densely."""
    rows, cols = band.sparsity()
    J = np.zeros((band.constraint_count, band.x_size))
    J[rows, cols] = band.jacobian(x)
    return J.T @ lam


def test_the_rest_states_hold_the_static_deflection_of_the_payload():
    """Vertical arm: the spline's state at t = 0 and T is rest with th = q + g(q, m)/K (1e-12)."""
    base = load_config(VERTICAL_YAML, VERTICAL_TASK_YAML)
    config = replace(base, controller=replace(base.controller, rate_hz=RATE_HZ))
    band, task = _band(config, 5.0, 10)
    x = band.fit(np.zeros((3, len(band.samples))))
    for m in (0.0, 1.7):
        x[-1] = m
        states = band.states(x)
        for k, q in ((0, task.q_start), (-1, task.q_end)):
            assert np.max(np.abs(states[k] - open_loop.rest_state(config, q, m))) <= 1e-12
        assert np.abs(states[0, 3:6] - task.q_start).min() > 1e-3  # the springs are deflected


# -- the optimum ----------------------------------------------------------------------------

@pytest.fixture(scope='module')
def solved(tmp_path_factory):
    """The paper's task in 8 s at 100 Hz (default spans), run into a folder, no closed loop."""
    config = paper_task()
    out = tmp_path_factory.mktemp('optimal')
    document = optimize.run(config, out, closed=False, show_progress=False)
    return config, out, document


def test_the_optimum_carries_at_least_the_polynomials_payload(solved):
    """The optimum ≥ the polynomial's payload computed here (1.772 kg; the optimum ≈ 7.25)."""
    config, _, document = solved
    task = config.task
    here = polynomial_payload(config, task.q_start, task.q_end, task.duration)
    assert here == pytest.approx(1.77, abs=0.01)
    assert document['payload_kg'] >= here
    assert document['polynomial']['payload_kg'] == pytest.approx(here, abs=2e-4)


def test_the_torques_replayed_in_the_plant_keep_the_band_and_end_at_rest(solved):
    """optimal.json's torques replayed from rest by fjr_sim.replay keep the band, end at rest.

    Every period's torque in the band at the replayed rotor speed; at T the tip within R_p of
    the goal and the speeds below 1e-3 rad/s.
    """
    config, _, document = solved
    torques = np.array(document['torques']['rows'])
    period = document['torques']['period_s']
    N, n = torques.shape
    assert N == round(config.task.duration / period)
    rows = [(k * period, *tau) for k, tau in enumerate(torques)] + [(N * period, 0.0, 0.0)]
    payload = document['payload_kg']
    x0 = open_loop.rest_state(config, config.task.q_start, payload)
    states = np.array(replay(config, payload, x0, rows))
    stall, no_load = config.motor.tau_stall, config.motor.w_noload
    speeds = states[:-1, 3 * n:]
    assert np.all(torques <= stall - stall / no_load * speeds + 1e-12)
    assert np.all(torques >= -stall - stall / no_load * speeds - 1e-12)
    numeric = robots.numeric(config.robot)
    tip = numeric.tip(states[-1, :n]) - numeric.tip(np.array(config.task.q_end))
    assert np.linalg.norm(tip) <= config.study.r_p
    assert np.max(np.abs(states[-1, 2 * n:])) <= 1e-3


def test_the_kkt_residuals_are_below_tolerance(solved):
    """IPOPT converged and the KKT residuals over every period are below 1e-6."""
    _, _, document = solved
    solver = document['solver']
    assert solver['status'] == 'Solve_Succeeded'
    assert solver['kkt']['stationarity'] <= 1e-6
    assert solver['kkt']['primal'] <= 1e-9
    assert solver['kkt']['complementarity'] <= 1e-6


def test_a_replay_that_does_not_end_at_rest_is_refused_not_tightened(monkeypatch):
    """The band margin is raised for the band only: a replay still moving at T fails at once.

    The solve is the 9th-order polynomial carrying 1 kg in 8 s (inside the band: its largest
    payload is 1.77 kg), whose replay passes; the replay's last state then gets 0.01 rad/s on
    every speed (above open_loop.REST_SPEED): one solve, and OptimizeError naming the cure
    (the command's exit code 1).
    """
    config = paper_task()
    task, segments = optimize.prepare(config)
    problem = optimize.problem_of(config, task, segments, 9)
    x = optimize.polynomial_start(problem, task)
    x[-1] = 1.0
    solves = []

    def polynomial(problem, x0, mode, margin):
        solves.append(margin)
        return Solution(x, 1.0, True, 'Solve_Succeeded', [], None, None, None, {})

    real, replays = open_loop.make_and_replay, []

    def still_moving(*args):
        replay = real(*args)
        replays.append(replay)
        states = replay.states.copy()
        states[-1, 4:] += 0.01  # q̇ and θ̇ of the 2 joints
        return replay._replace(states=states)

    monkeypatch.setattr(optimize, 'exchange', polynomial)
    monkeypatch.setattr(open_loop, 'make_and_replay', still_moving)
    with pytest.raises(optimize.OptimizeError, match=r'keep the band but do not end at rest .*'
                                                     r'raise controller\.rate_hz \(100 Hz\)'):
        optimize.payload_with_replay(config, task, problem, x)
    assert solves == [optimize.MARGIN] and replays[0].passes(config.study.r_p)


def test_every_payload_up_to_the_optimum_fits_the_band():
    """Vertical arm (gravity), NLP alone at 100 Hz, 10 spans: the band holds at 0 … m* (11 m).

    Reference: FlatBand's u at each payload, computed here on the optimum's path; within the
    solve's 1e-8 feasibility tolerance. Gravity is what makes this fail without the unloaded
    rows (the payload's weight can help the motors; at 1 kHz the optimum without them used
    1.51 of the band unloaded).
    """
    base = load_config(VERTICAL_YAML, VERTICAL_TASK_YAML)
    config = replace(base, controller=replace(base.controller, rate_hz=RATE_HZ))
    task, segments = optimize.prepare(config, 10)
    problem = optimize.problem_of(config, task, segments, 9)
    x = optimize.polynomial_start(problem, task)
    solution = optimize.exchange(problem, x, 'payload', 1e-6)
    assert solution.success and solution.objective > 3.0
    path = unloaded(solution.x)
    for m in np.linspace(0.0, solution.objective, 11):
        path[-1] = m
        assert np.max(np.abs(problem.full.utilization(path))) <= 1.0 - 1e-6 + 1e-8


def test_kkt_residuals_would_see_a_point_that_is_not_optimal():
    """The residuals are not vacuous: a feasible point that is not optimal fails them.

    The same computation as the solution's (the paper's task in 6 s, 15 spans), at the
    polynomial without payload (inside the band: it carries 0.12 kg).
    """
    config = paper_task(6.0)
    task, segments = optimize.prepare(config, 15)
    problem = optimize.problem_of(config, task, segments, 9)
    x = optimize.polynomial_start(problem, task)
    assert np.max(np.abs(problem.utilization(x, 2))) < 1.0
    solution = optimize.exchange(problem, x, 'payload', 1e-6)
    worse = solution._replace(x=x)
    assert kkt_residuals(problem, worse, 1e-6)['stationarity'] > 0.1
    assert kkt_residuals(problem, solution, 1e-6)['stationarity'] <= 1e-6


@pytest.mark.parametrize('finer', ['rate', 'segments'])
def test_the_payload_is_stable_under_a_finer_grid(solved, finer):
    """Twice the control rate (the band's grid) or twice the spline spans: within 1 %.

    The NLP on the finer grid (its replay is like the others'), started from the optimum's
    path (the finer spline holds it exactly) at the polynomial's payload; its KKT residuals
    below 1e-6 too.
    """
    config, _, document = solved
    transcription = document['transcription']
    segments = transcription['segments']
    if finer == 'rate':
        config = replace(config, controller=replace(config.controller, rate_hz=2 * RATE_HZ))
    else:
        segments *= 2
    task, segments = optimize.prepare(config, segments)
    problem = optimize.problem_of(config, task, segments, 9)
    q = bspline.evaluate(transcription['knots_s'], 9, transcription['coefficients_rad'],
                         problem.full.times, 0)[0]
    x = problem.full.fit(q)
    x[-1] = document['polynomial']['payload_kg']
    solution = optimize.exchange(problem, x, 'payload', transcription['band_margin'])
    assert solution.success
    assert solution.objective == pytest.approx(document['payload_kg'], rel=0.01)
    assert kkt_residuals(problem, solution, transcription['band_margin'])['stationarity'] <= 1e-6


def test_a_band_reserve_leaves_that_share_of_the_band_to_the_feedback(solved):
    """task.band_reserve = 0.2: the replayed torques keep |τ + (τs/ω0)·θ̇| ≤ 0.8·τs (eq. 9).

    Reference: the band computed here from the replay (fjr_sim.replay) and the configured
    motor, to 1e-4·τs (the plan keeps 0.8·τs exactly on its own rotor speeds; the replay's
    differ by O(h²): 7e-5 of τs here, at 100 Hz; without the reserve they reach τs); the payload is
    at least the polynomial's on the same reduced band (computed here: the motor of 0.8·τs
    and 0.8·ω0 has that band) and below the optimum without a reserve.
    """
    config, _, document = solved
    reserve = 0.2
    config = replace(config, task=replace(config.task, band_reserve=reserve))
    outcome, polynomial = optimize.optimize(config)
    payload = outcome.solution.objective
    torques = outcome.replay.commands
    rows = [(k * config.controller.period_ns / 1e9, *tau) for k, tau in enumerate(torques)]
    x0 = open_loop.rest_state(config, config.task.q_start, payload)
    states = np.array(replay(config, payload, x0, [*rows, (config.task.duration, 0.0, 0.0)]))
    stall, no_load = config.motor.tau_stall, config.motor.w_noload
    used = np.abs(torques + stall / no_load * rotor_speeds(states[:-1]))
    assert np.max(used) <= (1.0 - reserve + 1e-4) * stall
    smaller = replace(config, motor=replace(config.motor, tau_stall=0.8 * stall,
                                            w_noload=0.8 * no_load))
    task = config.task
    here = polynomial_payload(smaller, task.q_start, task.q_end, task.duration)
    assert polynomial.payload == pytest.approx(here, abs=2e-4)
    assert here <= payload < document['payload_kg']


def test_the_outputs(solved):
    """optimal.json holds what the issue lists; optimal_path.yaml is the optimal path."""
    config, out, document = solved
    on_disk = json.loads((out / 'optimal.json').read_text())
    assert on_disk['payload_kg'] == document['payload_kg']
    for key in ('torques', 'states', 'solver', 'polynomial', 'open_loop', 'transcription'):
        assert key in on_disk
    assert on_disk['solver']['iterations'] > 0 and on_disk['solver']['rounds']
    assert on_disk['open_loop']['passed']
    assert (out / 'optimal.md').is_file() and (out / 'optimal_torque.png').is_file()
    overlay_config = load_config(PAPER_YAML, out / optimize.OVERLAY)
    path = desired_path(overlay_config.path, overlay_config.robot)
    ends = path.jets(np.array([0.0, config.task.duration]))
    assert np.max(np.abs(ends[0][:, 0] - config.task.q_start)) <= 1e-12
    assert np.max(np.abs(ends[0][:, 1] - config.task.q_end)) <= 1e-12
    planned = np.array(document['states']['rows'])[:, :2]
    t = np.array(document['states']['t_s'])
    jets = path.jets(t)
    for order in range(1, 5):  # rest at both ends, up to q⁗ (to rounding: 1e-7 of its range)
        assert np.max(np.abs(ends[order])) <= 1e-7 * np.max(np.abs(jets[order]))
    assert np.max(np.abs(jets[0].T - planned)) <= 1e-12


def test_the_study_runs_on_the_optimal_path(solved, tmp_path):
    """fjr_dlcc.study on config + optimal_path.yaml runs; link_fl carries most of the optimum.

    One method, a coarse search, at 100 Hz: link_fl commands τ(t_k) where the optimum holds
    each period's average, so the band binds a little earlier (92 % of it here; 1 kHz is
    README's), and it never carries more than the optimum (beyond the search's tolerance).
    """
    from fjr_dlcc import cli

    _, out, document = solved
    rate = overlay(tmp_path, 'coarse.yaml', {
        'controller': {'rate_hz': RATE_HZ},
        'study': {'name': 'optimal', 'tolerance': 0.02, 'payload_step': 2.0,
                  'max_payload': 20.0}})
    study_out = tmp_path / 'study'
    code = cli.main(['--config', str(PAPER_YAML), '--config', str(rate), '--config',
                     str(out / optimize.OVERLAY), '--methods', 'link_fl', '--out',
                     str(study_out), '--workers', '1', '--no-progress'])
    assert code == 0
    summary = json.loads((study_out / 'summary.json').read_text())
    dlcc = summary['controllers']['link_fl']['search']['dlcc_kg']
    assert summary['config']['path']['type'] == 'bspline'
    assert summary['controllers']['link_fl']['search']['binding'] == 'actuator'
    assert 0.85 * document['payload_kg'] <= dlcc <= document['payload_kg'] + 0.02


# -- an infeasible task ---------------------------------------------------------------------

def test_an_infeasible_task_is_reported_with_the_smallest_feasible_duration(tmp_path, capsys):
    """The paper's task in 3.5 s is infeasible: exit code 3 and the smallest duration found.

    At 50 Hz (the search's grid then 20 ms): 'feasible': false and no payload; one search
    period less is infeasible in the search (least band use > 1) and a payload is found at
    it. (At 4 s, the issue's example, the task is feasible: least band use ≈ 0.97, 0.050 kg at
    1 kHz; the smallest duration found at 1 kHz is 3.95 s, README's, 3.96 s here.)
    """
    rate_hz = 50.0
    fast = overlay(tmp_path, 'fast.yaml', {'task': {'duration': 3.5},
                                           'controller': {'rate_hz': rate_hz}})
    out = tmp_path / 'out'
    code = optimize.main(['--config', str(PAPER_YAML), '--config', str(TASK_YAML),
                          '--config', str(fast), '--out', str(out), '--no-closed-loop',
                          '--no-progress'])
    assert code == optimize.EXIT_INFEASIBLE
    assert 'smallest feasible duration found' in capsys.readouterr().out
    document = json.loads((out / 'optimal.json').read_text())
    assert document['feasible'] is False and document['payload_kg'] is None
    assert document['least_band_use_unloaded'] > 1.0
    smallest = document['smallest_feasible_duration_s']
    assert 3.5 < smallest < 4.0
    assert document['payload_at_smallest_duration_kg'] >= 0.0
    below = [s for s in document['duration_search']
             if s['duration_s'] == pytest.approx(smallest - 1.0 / rate_hz)]
    assert below and below[0]['least_band_use'] > 1.0
    assert not (out / optimize.OVERLAY).exists()


def test_a_task_the_motors_cannot_hold_is_infeasible_at_any_duration():
    """Vertical arm with 1 N·m motors: they cannot hold it at rest, whatever T (no search)."""
    base = load_config(VERTICAL_YAML, VERTICAL_TASK_YAML)
    config = replace(base, motor=replace(base.motor, tau_stall=1.0),
                     controller=replace(base.controller, rate_hz=RATE_HZ))
    outcome, _ = optimize.optimize(config)
    assert isinstance(outcome, optimize.Infeasible)
    assert 'cannot hold the unloaded arm at rest at task.q_start' in outcome.reason
    assert outcome.smallest_duration is None


def test_the_shipped_overlays_load():
    """Both task overlays load on their presets and name tasks the arms can take."""
    for base, task in ((PAPER_YAML, TASK_YAML), (VERTICAL_YAML, VERTICAL_TASK_YAML)):
        config = load_config(base, task)
        found = optimize.task_of(config)
        assert found.samples * found.period_ns == round(config.task.duration * 1e9)
    assert load_yaml(TASK_YAML.read_text())['/**']['ros__parameters']['task']['duration'] == 8.0
