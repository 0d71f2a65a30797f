"""Trade-off studies: what the gains and the cycle time cost or buy in payload.

* pole sweep: the DLCC, and the tip error left at it, against the controllers' pole location,
  with the binding constraint: slow poles leave error (accuracy binds), fast ones ask for torque
  (actuator binds).
* DLCC-optimal poles: per feedback controller, the pole location (every pole of its error
  dynamics at one real value p) in POLE_BOUNDS that maximizes its DLCC (robust DLCC when
  robust.draws > 0): a grid of GRID_POINTS poles, then scipy's bounded Brent search
  (`minimize_scalar(method='bounded')`) between the best grid point's neighbours.
* payload against duration: the DLCC against the path duration T with the path's geometry kept
  and its time scaled, and the shortest duration that carries a given payload (bisection on T
  between the swept durations, assuming that a slower path never carries less).

Searches run as fjr_dlcc.study tasks, on the study's executor (fjr_dlcc.parallel).
"""

from concurrent.futures import ThreadPoolExecutor
from contextlib import ExitStack
from dataclasses import replace
import itertools
import json
import logging
import math
from pathlib import Path

import numpy as np
from scipy.optimize import minimize_scalar

from fjr_controller.laws import law
from fjr_controller.trial import run_trial
from fjr_controller.verdict import evaluate
from fjr_dlcc import fingerprint, store
from fjr_dlcc.parallel import Serial
from fjr_dlcc.study import report_study, run_tasks, split_results, study_tasks
from fjr_sim import files
from fjr_sim.params import ConfigError
from fjr_sim.truth import draw_config

log = logging.getLogger(__name__)

POLE_BOUNDS = (-40.0, -2.0)  # [1/s]
GRID_POINTS = 8
POLE_XATOL = 0.05  # [1/s]
DURATION_TOLERANCE = 0.01  # [s]


def with_pole(config, pole):
    """`config` with every closed-loop pole at `pole` [1/s] (explicit gains dropped)."""
    return replace(config, controller=replace(config.controller, poles=(float(pole),), gains=()))


def with_duration(config, duration):
    """`config` with the path run in `duration` [s]: same geometry, time scaled by T0/T."""
    return replace(config, path=config.path.time_scaled(duration))


def study_many(configs, executor=None, show_progress=True, outs=None, desc='DLCC study'):
    """[(nominal MethodStudy list, {method: draw entries}) per config], every search in one run."""
    outs = outs or [''] * len(configs)
    tasks = [study_tasks(c, str(o) if o else '') for c, o in zip(configs, outs)]
    flat = [t for ts in tasks for t in ts]
    results = run_tasks(flat, executor=executor, show_progress=show_progress, desc=desc)
    out, start = [], 0
    for ts in tasks:
        out.append(split_results(ts, results[start:start + len(ts)]))
        start += len(ts)
    return out


def point_entry(result, draws=None):
    """One method at one sweep point: DLCC, binding, tip error and utilization at the DLCC."""
    s = result.search
    at = s.passing.verdict if s.passing is not None else None
    entry = {
        'search_dlcc_kg': s.dlcc,
        'binding': s.failing.verdict.binding.name if s.failing is not None else None,
        'coefficient_dlcc_kg': (None if result.coefficient is None or not math.isfinite(
            result.coefficient.dlcc) else result.coefficient.dlcc),
        'max_tip_error_at_dlcc_m': None if at is None else _finite(at.accuracy.worst),
        'max_utilization_at_dlcc': None if at is None else _finite(at.actuator.worst),
    }
    if draws:
        worst = min(draws, key=lambda d: d['dlcc_kg'])
        entry.update(robust_dlcc_kg=worst['dlcc_kg'], robust_binding=worst['binding'],
                     robust_worst_draw=worst['draw'])
    return entry


def _finite(value):
    return float(value) if math.isfinite(value) else None


# -- pole sweep -------------------------------------------------------------------------------

def run_pole_sweep(config, poles, out, executor=None, show_progress=True, fresh=False):
    """The study at each pole location, each in out/poles_<p>/ with its report; out/sweep.*."""
    from fjr_dlcc.tradeoff_report import write_sweep_report

    out = Path(out)
    configs = [with_pole(config, p) for p in poles]
    folders = [out / f'poles_{p:g}' for p in poles]
    with ExitStack() as held:
        held.enter_context(store.claim(out, config, fresh, kind='pole sweep ' + ','.join(
            f'{p:g}' for p in poles)))
        for cfg, folder in zip(configs, folders):
            held.enter_context(store.claim(folder, cfg, fresh))
        results = study_many(configs, executor, show_progress, folders, 'pole sweep')
        sweep = {'poles': list(poles), 'r_p': config.study.r_p, 'studies': {}}
        for p, cfg, folder, (nominal, draws) in zip(poles, configs, folders, results):
            report_study(cfg, nominal, draws, folder)
            sweep['studies'][f'{p:g}'] = {r.method: point_entry(r, draws.get(r.method))
                                          for r in nominal}
        files.write_text(out / 'sweep.json', json.dumps(sweep, indent=2) + '\n')
        write_sweep_report(sweep, out)
        return sweep


# -- DLCC-optimal poles -----------------------------------------------------------------------

def check_bounds(bounds):
    """Refuse a pole range that is not two negative values, lower first."""
    lo, hi = bounds
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi < 0.0):
        raise ConfigError(f'--optimize-poles {lo:g},{hi:g}: the range must be two poles [1/s] '
                          'with lower < upper < 0, e.g. -40,-2')


def grid_poles(bounds, points=GRID_POINTS):
    """`points` poles spread evenly in log|p| over `bounds`, ascending (most negative first)."""
    lo, hi = bounds
    return [float(-v) for v in np.geomspace(-lo, -hi, points)]


class PoleObjective:
    """DLCC (robust when the config has draws) of one method at a pole, every value kept."""

    def __init__(self, config, method, executor, show_progress):
        self.config = replace(config, study=replace(config.study, methods=(method,)))
        self.method = method
        self.executor = executor
        self.show_progress = show_progress
        self.evaluations = {}  # pole -> point_entry

    def value(self, entry):
        """The DLCC being maximized [kg]."""
        return entry.get('robust_dlcc_kg', entry['search_dlcc_kg'])

    def evaluate(self, poles):
        """Point entries at `poles` (searched together, cached)."""
        todo = [p for p in dict.fromkeys(poles) if p not in self.evaluations]
        if todo:
            results = study_many([with_pole(self.config, p) for p in todo], self.executor,
                                 self.show_progress, desc=f'{self.method} poles')
            for p, (nominal, draws) in zip(todo, results):
                self.evaluations[p] = point_entry(nominal[0], draws.get(self.method))
        return [self.evaluations[p] for p in poles]

    def __call__(self, pole):
        """−DLCC at `pole`, for a minimizer."""
        return -self.value(self.evaluate([float(pole)])[0])


def optimize_method(config, method, bounds, executor, show_progress):
    """The DLCC-optimal pole of `method` in `bounds` and every pole evaluated on the way."""
    objective = PoleObjective(config, method, executor, show_progress)
    grid = grid_poles(bounds)
    values = [objective.value(e) for e in objective.evaluate(grid)]
    best = int(np.argmax(values))
    bracket = (grid[max(best - 1, 0)], grid[min(best + 1, len(grid) - 1)])
    refined = minimize_scalar(objective, bounds=bracket, method='bounded',
                              options={'xatol': POLE_XATOL})
    candidates = {p: objective.value(e) for p, e in objective.evaluations.items()}
    pole = max(candidates, key=lambda p: (candidates[p], p))  # ties: the slower pole
    default = config.controller.poles[0] if len(set(config.controller.poles)) == 1 else None
    at_default = None
    if default is not None and not config.controller.gains:
        at_default = objective.evaluate([float(default)])[0]
    evaluated = sorted(objective.evaluations.items())
    return {
        'method': method, 'optimal_pole': pole, 'dlcc_kg': candidates[pole],
        'at_optimum': objective.evaluations[pole], 'default_pole': default,
        'at_default': at_default, 'grid': grid, 'bracket': list(bracket),
        'optimizer': {'success': bool(refined.success), 'evaluations': int(refined.nfev),
                      'x': float(refined.x), 'message': str(refined.message)},
        'robust': config.robust.draws > 0,
        'evaluated': [{'pole': p, **e} for p, e in evaluated],
    }


def run_optimal_poles(config, bounds, out, executor=None, show_progress=True, fresh=False):
    """DLCC-optimal pole of every feedback method; writes out/optimal_poles.{json,md,png}."""
    from fjr_dlcc.tradeoff_report import write_optimal_poles_report

    check_bounds(bounds)
    out = Path(out)
    methods = [m for m in config.study.methods if law(m).relative_degree]
    if not methods:
        raise ConfigError('--optimize-poles: study.methods has no feedback controller '
                          '(feedforward has no poles)')
    with store.claim(out, config, fresh, kind=f'optimal poles {bounds[0]:g},{bounds[1]:g}'):
        executor = executor or Serial()
        serial = isinstance(executor, Serial)

        def one(method):
            # Concurrent methods would draw their progress bars over each other: a line each.
            found = optimize_method(config, method, bounds, executor, show_progress and serial)
            log.info('%s: DLCC-optimal pole %.3f 1/s (%d poles searched)', method,
                     found['optimal_pole'], len(found['evaluated']))
            return found

        if serial:
            found = [one(m) for m in methods]
        else:  # the methods' searches share the cluster
            with ThreadPoolExecutor(len(methods)) as pool:
                found = list(pool.map(one, methods))
        optimal = {'bounds': list(bounds), 'grid_points': GRID_POINTS, 'xatol': POLE_XATOL,
                   'r_p': config.study.r_p, 'methods': {f['method']: f for f in found}}
        files.write_text(out / 'optimal_poles.json', json.dumps(optimal, indent=2) + '\n')
        write_optimal_poles_report(optimal, out)
        return optimal


# -- payload against duration -----------------------------------------------------------------

def check_durations(durations):
    """Refuse durations that are not positive and increasing."""
    if not durations or any(not (math.isfinite(d) and d > 0.0) for d in durations) or any(
            b <= a for a, b in itertools.pairwise(durations)):
        raise ConfigError(f'--sweep-duration {",".join(f"{d:g}" for d in durations)}: give '
                          'positive durations [s] in increasing order, e.g. 3,4,5,6,8,10')


def carries(config, method, duration, payload, executor):
    """Whether `method` carries `payload` [kg] along the path run in `duration` [s].

    With robust draws: on every draw (each trial run on the executor).
    """
    cfg = with_duration(replace(config, controller=replace(config.controller, method=method)),
                        duration)
    if config.robust.draws:
        configs = [draw_config(cfg, d) for d in range(config.robust.draws)]
    else:
        configs = [cfg]
    robot = fingerprint.robot_sha256(config.robot)
    trials = (executor or Serial()).map(_trial_passes, [(c, payload, robot) for c in configs])
    return all(trials)


def _trial_passes(task):
    cfg, payload, robot = task
    if robot:  # as fjr_dlcc.study.run_task: the worker models the study's URDF
        fingerprint.check_robot(cfg.robot, robot)
    return evaluate(run_trial(cfg, payload), cfg.study.r_p).passed


def shortest_duration(config, method, durations, dlcc, payload, executor):
    """The shortest duration in the swept range that carries `payload` [kg], by bisection.

    `dlcc` are the method's DLCC at `durations`: the bracket is the last duration below that
    does not carry it and the first that does. None if no swept duration carries it.
    """
    first = next((i for i, m in enumerate(dlcc) if m >= payload), None)
    if first is None:
        return None, 'no swept duration carries it'
    if first == 0:
        return durations[0], 'the shortest swept duration already carries it'
    lo, hi = durations[first - 1], durations[first]
    steps = 0
    while hi - lo > DURATION_TOLERANCE:
        mid = 0.5 * (lo + hi)
        steps += 1
        if carries(config, method, mid, payload, executor):
            hi = mid
        else:
            lo = mid
    return hi, f'bisection between {durations[first - 1]:g} s and {durations[first]:g} s, ' \
               f'{steps} steps, tolerance {DURATION_TOLERANCE:g} s'


def run_duration_sweep(config, durations, out, carry=None, executor=None, show_progress=True,
                       fresh=False):
    """DLCC against path duration (and the shortest duration carrying `carry` kg).

    Writes out/duration.{json,md} and out/duration_dlcc.png.
    """
    from fjr_dlcc.tradeoff_report import write_duration_report

    check_durations(durations)
    if carry is not None and not (math.isfinite(carry) and carry >= 0.0):
        raise ConfigError(f'--carry {carry!r}: the payload must be ≥ 0 kg')
    out = Path(out)
    kind = 'duration sweep ' + ','.join(f'{d:g}' for d in durations) + (
        '' if carry is None else f' carry {carry:g}')
    with store.claim(out, config, fresh, kind=kind):
        results = study_many([with_duration(config, d) for d in durations], executor,
                             show_progress, desc='duration sweep')
        sweep = {'durations_s': list(durations), 'base_duration_s': config.path.duration,
                 'r_p': config.study.r_p, 'carry_kg': carry, 'studies': {}, 'shortest': {}}
        for d, (nominal, draws) in zip(durations, results):
            sweep['studies'][f'{d:g}'] = {r.method: point_entry(r, draws.get(r.method))
                                          for r in nominal}
        if carry is not None:
            for method in config.study.methods:
                key = 'robust_dlcc_kg' if config.robust.draws else 'search_dlcc_kg'
                dlcc = [sweep['studies'][f'{d:g}'][method][key] for d in durations]
                duration, how = shortest_duration(config, method, durations, dlcc, carry,
                                                  executor)
                sweep['shortest'][method] = {'duration_s': duration, 'how': how}
        files.write_text(out / 'duration.json', json.dumps(sweep, indent=2) + '\n')
        write_duration_report(sweep, out)
        return sweep
