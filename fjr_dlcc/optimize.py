r"""The best path: the largest payload of a rest-to-rest task by optimal control, then closed loop.

    python -m fjr_dlcc.optimize --config config/paper.yaml --config config/paper_task.yaml \
        --out results/optimal

From rest at the task's start (task.q_start, or the tip pose task.tip_start solved by inverse
kinematics from task.seed_q) to rest at its end in task.duration T, fjr picks the path: it
maximizes the payload m over the path and m together (m is a decision variable: no bisection
of an inner solve), subject to the flexible-joint dynamics with the payload, the motor band of
eq. 9 at every control period, at m and unloaded (so that every payload up to m fits), rest at
both ends (the springs' static deflection included, as a function of m) and the goal reached
(exactly: all of R_p is left to the open-loop replay). task.band_reserve leaves a share of the
band to the feedback.

Transcription: the links as flat outputs (fjr_dlcc.flat_band). q(t) is a clamped B-spline of
degree 9 on spans of SEGMENT_S; the dynamics then hold by construction (th, θ̇ and τ are
explicit functions of q's derivatives through the inverse dynamics), so the only constraints
are the band's, explicit at each period, and the decision vector is small (2 × 79 coefficients
and m for the paper's arm in 8 s). Direct collocation or multiple shooting would carry the
8,000 periods' states and torques as variables with the dynamics as 64,000 equality
constraints. Degree 9 also holds the 9th-order rest-to-rest polynomial exactly, so the solve
starts from it (fjr_dlcc.rest_polynomial) and its payload is a lower bound of the optimum.

The NLP (fjr_dlcc.payload_nlp) is solved by IPOPT through casadi.Opti with exact derivatives.
The returned torques (one row per control period from t = 0, held over the period) are then
replayed open loop in fjr's own plant (fjr_dlcc.open_loop); if a period leaves the band, the
band margin is raised and the NLP solved again; if the arm keeps the band but does not end at
rest within R_p of the goal, the run fails (a finer control period is the cure). A task no
path can do in T is reported as infeasible, with the smallest feasible duration found
(bisection on the duration of the least band use any path needs unloaded).

Writes DIR/optimal.json (payload, torques, states, solver statistics, the polynomial's payload,
the replay, the closed loop, the sweep), DIR/optimal_path.yaml (a config overlay: the optimal
path as `path.type: bspline`), DIR/optimal.md with its plots, DIR/closed_loop/ (the DLCC study
of every `--method` along the optimal path: fjr_dlcc.study on the overlay) and, with
--sweep-duration, DIR/payload_duration.png. docs/optimal_path.md has the details.

Exit codes: 0 the optimum, replayed and (unless --no-closed-loop) studied in closed loop;
1 the solver or the replay check failed (nothing claims a payload); 2 bad input, refused
before any work; 3 the task is infeasible in its duration (optimal.json says so, with the
smallest feasible duration found).
"""

import argparse
from dataclasses import replace
import json
import logging
import math
from pathlib import Path
import sys
import time
from typing import NamedTuple

import numpy as np

from fjr_controller.trial import floats
from fjr_dlcc import open_loop, rest_polynomial, store, task_poses
from fjr_dlcc.cli import names
from fjr_dlcc.payload_nlp import Problem, exchange, kkt_residuals
from fjr_dlcc.study import run_and_report
from fjr_dlcc.tradeoffs import check_durations, point_entry, study_many, with_duration
from fjr_sim import __version__, files
from fjr_sim import robot as robots
from fjr_sim.clock import sample_count
from fjr_sim.params import BSPLINE_MIN_DEGREE, ConfigError, PathSpec, load_config
from fjr_sim.params_yaml import dump_yaml
from fjr_sim.path import PathError
from fjr_sim.state import state_names

log = logging.getLogger(__name__)

SEGMENT_S = 0.1  # default span of the spline [s]
DEGREE = 9  # the spline's degree: holds the 9th-order polynomial exactly
MARGIN = 1e-6  # the first band margin δ [-]
MARGIN_ROUNDS = 6  # solves with a raised margin before the replay check gives up
SEARCH_RATE_HZ = 100.0  # the duration search samples the band at most this often [Hz]
HOLDING_REL = 1e-5  # a payload this close to the holding limit is bound by it [-]
OVERLAY = 'optimal_path.yaml'
CLOSED_LOOP = 'closed_loop'
EXIT_INFEASIBLE = 3


class OptimizeError(RuntimeError):
    """The solver failed or the replay check could not be made to pass: no payload claimed."""


class Task(NamedTuple):
    """A validated rest-to-rest task."""

    q_start: np.ndarray  # [rad]
    q_end: np.ndarray  # [rad]
    duration: float  # T [s]
    samples: int  # N control periods
    period_ns: int


def task_of(config, duration=None):
    """The task of `config` (its duration replaced by `duration` [s]); ConfigError if refused."""
    spec = config.task
    if duration is not None:
        spec = replace(spec, duration=float(duration))
    q_start, q_end = task_poses.joint_angles(config.robot, spec)
    period_ns = config.controller.period_ns
    samples = sample_count(spec.duration, period_ns, config.path.max_samples)
    if samples * period_ns != round(spec.duration * 1e9) or samples < 1:
        raise ConfigError(
            f'task.duration = {spec.duration:g} s is not a whole number of control periods '
            f'({period_ns / 1e6:g} ms at controller.rate_hz = {config.controller.rate_hz:g} '
            'Hz): the rest at T must start at a period')
    return Task(np.array(q_start), np.array(q_end), spec.duration, samples, period_ns)


def segments_for(duration, segments=None):
    """Spline spans for `duration` [s]: `segments`, or one per SEGMENT_S."""
    return segments if segments else max(1, round(duration / SEGMENT_S))


def check_settings(task, segments, degree):
    """Refuse a spline the task's samples cannot resolve, before any work."""
    if degree < BSPLINE_MIN_DEGREE:
        raise ConfigError(f'--degree {degree}: at least {BSPLINE_MIN_DEGREE} (the inverse '
                          'dynamics needs q⁗, and link_fl along the path a continuous one)')
    if not 1 <= segments <= task.samples:
        raise ConfigError(f"--segments {segments}: between 1 and the task's {task.samples} "
                          'control periods (each span must hold a sample)')


def problem_of(config, task, segments, degree, period_ns=None, samples=None):
    """The Problem (fjr_dlcc.payload_nlp) of `task`, optionally on another sample grid."""
    n = len(task.q_start)
    return Problem(robots.arm(config.robot), robots.parameters(config.robot, 0.0),
                   robots.parameters(config.robot, 1.0), robots.motor_vector(config.motor, n),
                   task.q_start, task.q_end, segments, degree, period_ns or task.period_ns,
                   samples or task.samples)


def polynomial_start(problem, task):
    """The spline coefficients of the 9th-order polynomial (payload slot 0)."""
    q = rest_polynomial.jets(task.q_start, task.q_end, task.duration, problem.full.times)[0]
    return problem.full.fit(q)


def holding_refusal(problem, task):
    """Why the motors cannot hold the arm at rest unloaded at either end, or ''."""
    g0, _ = problem.holding
    n = len(task.q_start)
    for end, name in enumerate(('q_start', 'q_end')):
        torque = g0[end * n:(end + 1) * n]
        over = np.flatnonzero(np.abs(torque) > problem.stall)
        if over.size:
            i = int(over[0])
            return (f'the motors cannot hold the unloaded arm at rest at task.{name}: joint '
                    f'{i + 1} needs {abs(torque[i]):.4g} N·m, the stall torque the path '
                    'may use (task.band_reserve taken off) is '
                    f'{problem.stall[i]:.4g} N·m')
    return ''


# -- the duration search of an infeasible task --------------------------------------------------

def search_grid(task):
    """(period_ns, samples at T) of the duration search: at most SEARCH_RATE_HZ."""
    step = max(1, round(1e9 / SEARCH_RATE_HZ / task.period_ns))
    period = step * task.period_ns
    return period, task.samples // step


def least_band_use(config, task, segments, degree, period_ns, samples, x):
    """(ρ, x): the least band use [-] any path needs unloaded in samples·period_ns."""
    duration = samples * period_ns / 1e9
    problem = problem_of(config, task._replace(duration=duration), segments, degree,
                         period_ns, samples)
    solution = exchange(problem, x, 'band')
    if not solution.success:
        raise OptimizeError(f'the least band use in {duration:g} s did not converge '
                            f'(IPOPT: {solution.status})')
    return solution.objective, solution.x


def polynomial_duration(config, task):
    """A duration [s] at which the 9th-order polynomial fits the band unloaded (doubling T)."""
    duration = task.duration
    while True:
        duration *= 1.25
        if rest_polynomial.utilization(config, task.q_start, task.q_end, duration,
                                       0.0) <= 1.0 - MARGIN:
            return duration


def smallest_duration(config, task, segments, degree, rho_at_task, x):
    """The smallest feasible duration found [s] and its search, for a task infeasible in T.

    Bisection on the search grid's sample count between T (infeasible: ρ > 1 − δ) and a
    duration at which the polynomial fits (feasible), each step solving the least band use
    warm from the last path (the coefficients do not depend on T); then the payload NLP at the
    control rate confirms the duration found (and, should it not, one search period more).
    """
    period, lo = search_grid(task)
    hi = math.ceil(polynomial_duration(config, task) * 1e9 / period)
    steps = [{'duration_s': lo * period / 1e9, 'least_band_use': rho_at_task}]
    x_hi = x
    while hi - lo > 1:
        mid = (lo + hi) // 2
        rho, x_mid = least_band_use(config, task, segments, degree, period, mid, x_hi)
        steps.append({'duration_s': mid * period / 1e9, 'least_band_use': rho})
        if rho <= 1.0 - MARGIN:
            hi, x_hi = mid, x_mid
        else:
            lo = mid
    for _ in range(3):
        duration = hi * period / 1e9
        confirm = task_of(config, duration)
        problem = problem_of(config, confirm, segments, degree)
        solution = exchange(problem, x_hi, 'payload', MARGIN)
        if solution.success and solution.objective >= 0.0:
            return duration, solution.objective, steps
        hi += 1
    raise OptimizeError(f'no payload found at {duration:g} s, the duration the search found '
                        'feasible')


# -- the payload -------------------------------------------------------------------------------

class Optimum(NamedTuple):
    """The verified optimum of a task."""

    task: Task
    problem: object  # fjr_dlcc.payload_nlp.Problem
    solution: object  # fjr_dlcc.payload_nlp.Solution
    margin: float  # the band margin the replay passed with [-]
    replay: object  # fjr_dlcc.open_loop.Replay
    solves: list  # per solve: margin, payload, IPOPT iterations, what the replay gave
    start: str  # what the solve started from


class Infeasible(NamedTuple):
    """A task no path does in its duration."""

    task: Task
    reason: str
    least_band_use: float  # ρ at T [-] (None if the arm cannot even be held)
    smallest_duration: float  # [s] or None
    payload_at_smallest: float  # [kg]
    search: list


def payload_with_replay(config, task, problem, x):
    """Solve, replay in the plant, raise the margin until the replay passes; the Optimum parts.

    The margin helps a command that leaves the band; a replay that keeps the band but does
    not end at rest within R_p is refused at once (a margin does not make the table follow
    the spline closer: a shorter control period does).
    """
    margin, solves = MARGIN, []
    r_p = config.study.r_p
    for _ in range(MARGIN_ROUNDS):
        solution = exchange(problem, x, 'payload', margin)
        if not solution.success:
            raise OptimizeError(f'IPOPT did not solve the payload NLP ({solution.status}, '
                                f'band margin {margin:g})')
        full = problem.full
        replay = open_loop.make_and_replay(
            config, solution.objective, task.q_start, task.q_end, full.torques(solution.x),
            full.states(solution.x), full.references(solution.x))
        solves.append({'margin': margin, 'payload_kg': solution.objective,
                       'iterations': solution.iterations,
                       'replay_max_utilization': replay.max_utilization,
                       'replay_end_tip_error_m': replay.end_tip_error,
                       'replay_end_speeds_rad_s': replay.end_speeds()})
        if replay.in_band() and not replay.at_rest(r_p):
            raise OptimizeError(
                f'the replayed torques keep the band but do not end at rest within R_p: at T '
                f'the tip is {replay.end_tip_error * 1e3:.4g} mm from the goal (R_p = '
                f'{r_p * 1e3:g} mm), speeds {_speeds(replay)} rad/s (at rest: at most '
                f'{open_loop.REST_SPEED:g}); the period commands follow the spline to O(h²), '
                f'h = {task.period_ns / 1e6:g} ms: raise controller.rate_hz '
                f'({config.controller.rate_hz:g} Hz)')
        if replay.passes(r_p):
            return solution, margin, replay, solves
        excess = max(replay.max_utilization - 1.0, 0.0)
        margin = max(2.0 * margin, margin + 2.0 * excess)
        x = solution.x
    raise OptimizeError(
        f'the replayed torques still leave the band after {MARGIN_ROUNDS} solves (band margin '
        f'{margin:g}: utilization {replay.max_utilization:.9f})')


def _speeds(replay):
    """'links 0.0019, rotors 0.0011' at T."""
    dq, dth = replay.end_speeds()
    return f'links {dq:.3g}, rotors {dth:.3g}'


def prepare(config, segments=None, degree=DEGREE):
    """(task, segments): `config`'s task and spline checked; ConfigError before any work."""
    task = task_of(config)
    segments = segments_for(task.duration, segments)
    check_settings(task, segments, degree)
    return task, segments


def reserved(config):
    """`config` with the motors the path may use: τs and ω0 times 1 − task.band_reserve.

    Eq. 9's line τ = τs − (τs/ω0)·θ̇ moved in by band_reserve·τs at both edges, its slope kept:
    what the optimizer and the polynomial plan on. The replay and the closed loop keep the
    configured motors.
    """
    keep = 1.0 - config.task.band_reserve
    if keep == 1.0:
        return config

    def scaled(value):
        return tuple(keep * v for v in value) if isinstance(value, tuple) else keep * value

    return replace(config, motor=replace(config.motor, tau_stall=scaled(config.motor.tau_stall),
                                         w_noload=scaled(config.motor.w_noload)))


def optimize(config, segments=None, degree=DEGREE):
    """(Optimum or Infeasible, the polynomial's PolynomialPayload) of `config`'s task.

    Planned on reserved(config)'s motors, replayed on config's.
    """
    plant, config = config, reserved(config)
    task, segments = prepare(config, segments, degree)
    problem = problem_of(config, task, segments, degree)
    polynomial = rest_polynomial.largest_payload(config, task.q_start, task.q_end,
                                                 task.duration)
    refusal = holding_refusal(problem, task)
    if refusal:
        return Infeasible(task, refusal, None, None, None, []), polynomial
    x = polynomial_start(problem, task)
    if polynomial.payload is not None:
        x[-1] = polynomial.payload
        start = f'the 9th-order polynomial, feasible with {polynomial.payload:.4f} kg'
    else:
        period, samples = search_grid(task)
        rho, x_rho = least_band_use(config, task, segments, degree, period, samples, x)
        if rho > 1.0 - MARGIN:
            duration, payload, search = smallest_duration(config, task, segments, degree,
                                                          rho, x_rho)
            return Infeasible(task, f'no path keeps the band unloaded: the least band use in '
                              f'{task.duration:g} s is {rho:.4f}', rho, duration, payload,
                              search), polynomial
        x = x_rho
        start = ('no feasible start: the polynomial uses the motors '
                 f'{polynomial.utilization_unloaded:.4f} times their band unloaded; started '
                 f'from the least band use path (ρ = {rho:.4f})')
    solution, margin, replay, solves = payload_with_replay(plant, task, problem, x)
    return Optimum(task, problem, solution, margin, replay, solves, start), polynomial


# -- outputs ---------------------------------------------------------------------------------

def optimal_path(config, optimum):
    """The PathSpec of the optimal joint trajectory (path.type bspline)."""
    problem = optimum.problem
    joints = robots.robot_chain(config.robot).joints
    c = problem.full.control_points(optimum.solution.x)
    return PathSpec(type='bspline', duration=optimum.task.duration,
                    knots=tuple(float(k) for k in problem.knots),
                    q=tuple((j, tuple(float(v) for v in c[i])) for i, j in enumerate(joints)),
                    singularity_margin=config.path.singularity_margin,
                    max_samples=config.path.max_samples)


def overlay_text(path_spec, source):
    """The optimal_path.yaml overlay of `path_spec` (written by `source`)."""
    path = {'type': 'bspline', 'duration': path_spec.duration,
            'knots': list(path_spec.knots), 'q': {j: list(c) for j, c in path_spec.q}}
    header = (f'# The optimal rest-to-rest path of {source} (fjr_dlcc.optimize): a config '
              'overlay.\n#   python -m fjr_dlcc.study --config <config> --config '
              f'{OVERLAY} --out <dir>\n# path.q: B-spline coefficients per joint [rad]; '
              'path.knots [s]; degree = len(knots) − len(q.<joint>) − 1.\n')
    return header + dump_yaml({'/**': {'ros__parameters': {'path': path}}}, sort_keys=False)


def _floats(a):
    return np.asarray(a, dtype=float).tolist()


def optimum_entry(config, optimum, polynomial, timing):
    """The optimal.json document of a feasible task (closed loop added by the caller)."""
    task, problem, solution, replay = (optimum.task, optimum.problem, optimum.solution,
                                       optimum.replay)
    n = len(task.q_start)
    kkt = kkt_residuals(problem, solution, optimum.margin)
    numeric = robots.numeric(config.robot)
    return {
        'fjr_version': __version__, 'config': config.to_dict(), 'feasible': True,
        'payload_kg': solution.objective,
        'binding': _binding(problem, solution.objective, optimum.margin),
        'task': _task_entry(task, numeric),
        'polynomial': _polynomial_entry(polynomial),
        'start': optimum.start,
        'transcription': {
            'kind': 'flat outputs: q(t) a clamped B-spline, band at every control period',
            'degree': problem.degree, 'segments': problem.segments,
            'knots_s': _floats(problem.knots), 'control_period_s': task.period_ns / 1e9,
            'periods': task.samples, 'band_reserve': config.task.band_reserve,
            'band_margin': optimum.margin,
            'coefficients_rad': _floats(problem.full.control_points(solution.x))},
        'solver': {
            'name': 'ipopt (casadi.Opti), exact derivatives', 'status': solution.status,
            'iterations': solution.iterations, 'kkt': kkt,
            'rounds': [r._asdict() for r in solution.rounds], 'solves': optimum.solves,
            'last_round_iterates': solution.history, **timing},
        'torques': {'period_s': task.period_ns / 1e9, 'names': [f'tau{i}' for i in
                                                                 range(1, n + 1)],
                    'rows': _floats(replay.commands)},
        'states': {'t_s': _floats(problem.full.times), 'names': list(state_names(n)),
                   'rows': _floats(problem.full.states(solution.x))},
        'open_loop': _replay_entry(replay, problem.full.states(solution.x), config.study.r_p),
    }


def _binding(problem, payload, margin):
    """What stops a heavier payload: the holding torque at rest, or the band during the motion.

    The holding torque when the payload is within HOLDING_REL of its limit (the band of the
    periods next to the rest binds there as well: their commands are the holding torque's).
    """
    if payload >= problem.holding_limit(1.0 - margin) * (1.0 - HOLDING_REL):
        return 'the holding torque at rest (a static limit: no path carries more)'
    return 'the motor band during the motion'


def _task_entry(task, numeric):
    return {'q_start_rad': _floats(task.q_start), 'q_end_rad': _floats(task.q_end),
            'duration_s': task.duration, 'start_tip_m': _floats(numeric.tip(task.q_start)),
            'goal_tip_m': _floats(numeric.tip(task.q_end))}


def _polynomial_entry(polynomial):
    return {'payload_kg': polynomial.payload, 'feasible': polynomial.payload is not None,
            'utilization_unloaded': polynomial.utilization_unloaded,
            'bisection_tolerance_kg': rest_polynomial.TOLERANCE}


def _replay_entry(replay, planned, r_p):
    n = replay.commands.shape[1]
    dq, dth = replay.end_speeds()
    deviation = np.max(np.abs(replay.states - planned), axis=0)
    return {'passed': replay.passes(r_p), 'max_utilization': replay.max_utilization,
            'end_tip_error_m': replay.end_tip_error, 'end_link_speed_rad_s': dq,
            'end_rotor_speed_rad_s': dth, 'rest_speed_rad_s': open_loop.REST_SPEED,
            'max_correction_nm': replay.correction,
            'max_deviation_from_plan': dict(zip(state_names(n), _floats(deviation))),
            'r_p_m': r_p}


def infeasible_entry(config, infeasible, polynomial):
    """The optimal.json document of a task no path does in its duration."""
    return {
        'fjr_version': __version__, 'config': config.to_dict(), 'feasible': False,
        'payload_kg': None, 'reason': infeasible.reason,
        'task': _task_entry(infeasible.task, robots.numeric(config.robot)),
        'polynomial': _polynomial_entry(polynomial),
        'least_band_use_unloaded': infeasible.least_band_use,
        'smallest_feasible_duration_s': infeasible.smallest_duration,
        'payload_at_smallest_duration_kg': infeasible.payload_at_smallest,
        'duration_search': infeasible.search,
    }


# -- closed loop and the duration sweep -------------------------------------------------------

def closed_loop(config, path_spec, methods, out, show_progress, fresh):
    """The DLCC study of `methods` along the optimal path, in out/closed_loop; its entries."""
    cfg = replace(config, path=path_spec, study=replace(config.study, methods=tuple(methods)))
    summary = run_and_report(cfg, Path(out) / CLOSED_LOOP, show_progress=show_progress,
                             fresh=fresh)
    return {'folder': CLOSED_LOOP, 'methods': {
        method: {'dlcc_kg': c['search']['dlcc_kg'], 'binding': c['search']['binding'],
                 'joint': c['search']['joint'], 'time_s': c['search']['time_s'],
                 'coefficient_dlcc_kg': c['coefficient']['dlcc_kg'],
                 'robust_dlcc_kg': c.get('robust', {}).get('dlcc_kg')}
        for method, c in summary['controllers'].items()}}


def sweep_durations(config, durations, segments, degree, methods):
    """Per duration [s]: the optimum, the polynomial and the configured path's DLCC per method.

    An infeasible duration gets the smallest feasible duration found; the path's DLCC is that
    of config.path run in the duration (fjr_dlcc.tradeoffs.with_duration).
    """
    rows = []
    for duration in durations:
        cfg = replace(config, task=replace(config.task, duration=float(duration)))
        start = time.perf_counter()
        outcome, polynomial = optimize(cfg, segments, degree)
        row = {'duration_s': duration, 'polynomial_kg': polynomial.payload,
               'wall_s': time.perf_counter() - start}
        if isinstance(outcome, Infeasible):
            row.update(optimum_kg=None, smallest_feasible_duration_s=outcome.smallest_duration)
        else:
            row.update(optimum_kg=outcome.solution.objective,
                       iterations=outcome.solution.iterations)
        rows.append(row)
    path_cfg = replace(config, study=replace(config.study, methods=tuple(methods)))
    studies = study_many([with_duration(path_cfg, d) for d in durations], show_progress=False,
                         desc='path DLCC against duration')
    for row, (nominal, draws) in zip(rows, studies):
        row['path_dlcc_kg'] = {r.method: point_entry(r, draws.get(r.method))['search_dlcc_kg']
                               for r in nominal}
    return {'durations_s': list(durations), 'path_duration_s': config.path.duration,
            'rows': rows}


# -- the command ------------------------------------------------------------------------------

def check_sweep(config, durations, segments, degree):
    """Refuse a sweep whose durations are not increasing or not whole control periods."""
    check_durations(durations)
    for duration in durations:
        prepare(replace(config, task=replace(config.task, duration=float(duration))),
                segments, degree)


def run(config, out, methods=None, sweep=(), segments=None, degree=DEGREE, closed=True,
        show_progress=True, fresh=False, source='the configuration'):
    """Optimize `config`'s task into folder `out`; returns the optimal.json document.

    The folder is claimed as a study's is (fjr_dlcc.store: fingerprint and lock).
    """
    from fjr_dlcc.optimize_report import write_report

    out = Path(out)
    methods = tuple(methods or config.study.methods)
    prepare(config, segments, degree)
    if sweep:
        check_sweep(config, sweep, segments, degree)
    kind = (f'optimize degree {degree} segments {segments or "auto"}'
            + (f' sweep {",".join(f"{d:g}" for d in sweep)}' if sweep else ''))
    with store.claim(out, config, fresh, kind=kind):
        wall, cpu = time.perf_counter(), time.process_time()
        outcome, polynomial = optimize(config, segments, degree)
        timing = {'wall_s': time.perf_counter() - wall, 'cpu_s': time.process_time() - cpu}
        if isinstance(outcome, Infeasible):
            document = infeasible_entry(config, outcome, polynomial)
            document['solver'] = timing
        else:
            document = optimum_entry(config, outcome, polynomial, timing)
            spec = optimal_path(config, outcome)
            files.write_text(out / OVERLAY, overlay_text(spec, source))
            if closed:
                document['closed_loop'] = closed_loop(config, spec, methods, out,
                                                      show_progress, fresh)
        if sweep:
            document['sweep'] = sweep_durations(config, sweep, segments, degree, methods)
        files.write_text(out / 'optimal.json', json.dumps(document, indent=1) + '\n')
        write_report(config, document, outcome, polynomial, out)
    return document


def with_task_options(config, args):
    """`config` with --duration and --band-reserve (validated as the task's keys)."""
    changes = {name: float(value) for name, value in (
        ('duration', args.duration), ('band_reserve', args.band_reserve)) if value is not None}
    return replace(config, task=replace(config.task, **changes)) if changes else config


def parser():
    """The optimizer's argument parser."""
    p = argparse.ArgumentParser(prog='python -m fjr_dlcc.optimize', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--config', required=True, action='append',
                   help='ROS 2 parameters YAML with a task section (config/paper.yaml, then '
                        'config/paper_task.yaml); again: overrides on top')
    p.add_argument('--out', required=True, help='output folder')
    p.add_argument('--duration', type=float, metavar='T',
                   help='the task in T [s] (overrides task.duration)')
    p.add_argument('--band-reserve', type=float, metavar='R',
                   help="share of each motor's band left to the feedback, in [0, 1) "
                        '(overrides task.band_reserve)')
    p.add_argument('--method', type=names,
                   help='comma-separated controllers of the closed-loop verification '
                        '(default: study.methods)')
    p.add_argument('--sweep-duration', type=floats, metavar='T1,T2,…',
                   help='also the optimum against the task duration [s], e.g. 5,6,8,10')
    p.add_argument('--segments', type=int,
                   help=f'spline spans (default: one per {SEGMENT_S:g} s of the task)')
    p.add_argument('--degree', type=int, default=DEGREE,
                   help=f'spline degree, at least {BSPLINE_MIN_DEGREE} (default {DEGREE})')
    p.add_argument('--no-closed-loop', action='store_true',
                   help='skip the closed-loop DLCC study along the optimal path')
    p.add_argument('--fresh', action='store_true',
                   help="remove this folder's earlier outputs and start over")
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    return p


def main(argv=None):
    """Exit code 0 (optimum), 1 (solver or replay failed), 2 (bad input), 3 (infeasible)."""
    args = parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format='%(message)s')
    try:
        config = with_task_options(load_config(*args.config), args)
        document = run(config, args.out, args.method, args.sweep_duration or (), args.segments,
                       args.degree, not args.no_closed_loop, not args.no_progress, args.fresh,
                       ' + '.join(args.config))
    except (ConfigError, PathError, OSError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    except OptimizeError as error:
        print(f'failed: {error}', file=sys.stderr)
        return 1
    out = Path(args.out)
    if not document['feasible']:
        smallest = document['smallest_feasible_duration_s']
        print(f"infeasible: {document['reason']}"
              + (f'; smallest feasible duration found: {smallest:.3f} s' if smallest else ''))
        print(f"report: {out / 'optimal.md'}")
        return EXIT_INFEASIBLE
    poly = document['polynomial']['payload_kg']
    print(f"largest payload {document['payload_kg']:.4f} kg in {document['task']['duration_s']:g}"
          f" s (9th-order polynomial: {'infeasible' if poly is None else f'{poly:.4f} kg'}); "
          f"IPOPT {document['solver']['iterations']} iterations, "
          f"{document['solver']['wall_s']:.2f} s")
    for method, entry in document.get('closed_loop', {}).get('methods', {}).items():
        robust = entry['robust_dlcc_kg']
        print(f"  closed loop {method}: DLCC {entry['dlcc_kg']:.3f} kg ({entry['binding']})"
              + ('' if robust is None else f', robust {robust:.3f} kg'))
    print(f"report: {out / 'optimal.md'}   overlay: {out / OVERLAY}")
    return 0


if __name__ == '__main__':
    sys.exit(main())
