r"""The DLCC study: every method of a config, by search and by the coefficient method, a report.

    python -m fjr_dlcc.study --config config/paper.yaml --out results/paper
    python -m fjr_dlcc.study --config config/paper.yaml --config config/robust.yaml \
        --out results/robust --workers 2

Each method gets a search and the coefficient method on the configured truth (plant_error,
sensing); with robust.draws > 0 also a search on each drawn true plant and noise stream
(fjr_dlcc.robust). Writes DIR/summary.json, DIR/report.md and its plots, each nominal trial's
samples under DIR/trials/<method>/ and each finished draw under DIR/draws/<method>/ (or, run by
the ROS supervisor, a rosbag2 recording per trial under bags/). A rerun into the same folder
resumes (fjr_dlcc.store). The trial runner is pluggable: in one process it is
fjr_controller.trial.run_trial; the ROS supervisor passes one that runs the trial over the plant
and controller nodes. The trade-off studies (pole sweep, DLCC-optimal poles, payload against
duration) are options of the same command (fjr_dlcc.tradeoffs).
"""

from dataclasses import dataclass, field, replace
import functools
import json
import logging
import math
from pathlib import Path
import sys
from typing import NamedTuple

import numpy as np

from fjr_controller.laws import law
from fjr_controller.trial import run_trial, setup_trial
from fjr_controller.verdict import evaluate, summary
from fjr_dlcc import fingerprint, store
from fjr_dlcc.coefficient import CoefficientError, load_coefficients
from fjr_dlcc.parallel import Serial
from fjr_dlcc.progress import Progress
from fjr_dlcc.robust import draw_entry, robust_summary
from fjr_dlcc.search import search
from fjr_dlcc.static_capacity import static_capacity
from fjr_sim import __version__, files
from fjr_sim import robot as robots
from fjr_sim.params import ConfigError, default_config_path, joint_values, load_config
from fjr_sim.truth import draw_config

log = logging.getLogger(__name__)

# Published DLCC of the paper's case study (§6) [kg].
PAPER_DLCC_KG = {'link_fl': 1.73, 'rotor_fl': 1.70, 'joint_fl': 1.57, 'feedforward': 0.67}


@dataclass
class TrialRecord:
    """One trial of a study, its verdict and where it was recorded."""

    index: int  # order within its search
    payload: float  # [kg]
    purpose: str  # 'search' | 'coefficient'
    trial: object  # fjr_controller.trial.Trial
    verdict: object  # fjr_controller.verdict.Verdict
    recording: str = ''  # path of its recording
    draw: int = None  # robust draw, None for the nominal truth

    @property
    def passed(self):
        """Both constraints hold along the whole path."""
        return self.verdict.passed


@dataclass
class MethodStudy:
    """Search and coefficient results of one controller on one truth."""

    method: str
    config: object  # the Config this method ran with
    records: list = field(default_factory=list)
    search: object = None  # fjr_dlcc.search.SearchResult of TrialRecords
    coefficient: object = None  # fjr_dlcc.coefficient.CoefficientResult or None
    coefficient_error: str = ''
    draw: int = None

    def record_at(self, payload):
        """The first recorded trial at exactly `payload` [kg], or None."""
        return next((r for r in self.records if r.payload == payload), None)


def method_config(config, method):
    """`config` with its controller switched to `method`."""
    return replace(config, controller=replace(config.controller, method=method))


def study_method(config, method, runner=run_trial, on_trial=None, progress=None, trials=None,
                 draw=None):
    """Search (and, for the nominal truth, coefficient) DLCC of `method`.

    `trials` (a store.NpzStore or the supervisor's recordings) gives back trials a previous run
    kept and keeps new ones; `on_trial(record)` sees each new trial once it is kept, `progress`
    each trial. `draw` marks a robust draw: its config is already the draw's, and it gets no
    coefficient method.
    """
    cfg = method_config(config, method)
    study = cfg.study
    result = MethodStudy(method, cfg, draw=draw)

    def trial_at(payload, purpose):
        index = len(result.records)
        trial, recording = (None, '') if trials is None else trials.load(
            setup_trial(cfg, payload), method, index, payload, draw)
        fresh = trial is None
        if fresh:
            trial = runner(cfg, payload)
        record = TrialRecord(index, payload, purpose, trial, evaluate(trial, study.r_p),
                             recording, draw)
        if fresh:
            if trials is not None:
                record.recording = trials.save(record)
            if on_trial is not None:
                on_trial(record)
        result.records.append(record)
        if progress is not None:
            progress(record)
        return record

    result.search = search(lambda m: trial_at(m, 'search'), study.payload_step, study.tolerance,
                           study.max_payload, study.probe_steps)
    if draw is not None:
        return result
    no_load = result.record_at(0.0) or trial_at(0.0, 'coefficient')
    reference = result.record_at(study.m_ref) or trial_at(study.m_ref, 'coefficient')
    try:
        result.coefficient = load_coefficients(no_load.trial, reference.trial, cfg.motor,
                                               study.r_p, study.m_ref)
    except CoefficientError as error:
        result.coefficient_error = str(error)
    return result


# -- tasks: one search each, what a worker runs -----------------------------------------------

class SearchTask(NamedTuple):
    """One search of a study: `method` on the nominal truth (draw None) or on robust `draw`."""

    config: object
    method: str
    draw: int = None
    out: str = ''  # study folder whose trials/ keeps the nominal trials; '' keeps none
    robot_sha256: str = ''  # of the URDF text the study models the arm from; '' planar


def run_task(task, runner=run_trial, on_trial=None, progress=None, trials=None):
    """The MethodStudy of a nominal task, or the summary entry of a robust draw (small).

    Refused (ConfigError) if the process running it models another URDF than the study's.
    """
    if task.robot_sha256:
        fingerprint.check_robot(task.config.robot, task.robot_sha256)
    if trials is None and task.out:
        trials = store.NpzStore(Path(task.out) / store.TRIALS)
    if task.draw is None:
        return study_method(task.config, task.method, runner, on_trial, progress, trials)
    cfg = draw_config(task.config, task.draw)
    return draw_entry(study_method(cfg, task.method, runner, on_trial, progress, trials,
                                   task.draw), task.config)


def study_tasks(config, out=''):
    """Every search of `config`'s study: each method nominal, then each method's draws."""
    methods = config.study.methods
    robot = fingerprint.robot_sha256(config.robot)
    nominal = [SearchTask(config, m, None, out, robot) for m in methods]
    draws = [SearchTask(config, m, d, out, robot)
             for m in methods for d in range(config.robust.draws)]
    return nominal + draws


def trial_count(result):
    """Trials a task ran."""
    return len(result.records) if isinstance(result, MethodStudy) else result['trials']


def run_tasks(tasks, runner=run_trial, on_trial=None, executor=None, show_progress=True,
              draws=None, trials=None, desc='DLCC study'):
    """Results of `tasks` in order: in process with `runner`, or on `executor` (fjr_dlcc.parallel).

    A custom runner (the ROS supervisor's) always runs serially here. `draws` (a
    store.DrawStore) gives back finished robust draws and keeps new ones as they end.
    """
    executor = executor or Serial()
    local = isinstance(executor, Serial) or runner is not run_trial
    results = [None] * len(tasks)
    pending = []
    for i, task in enumerate(tasks):
        kept = None if draws is None or task.draw is None else draws.load(task.method, task.draw)
        if kept is not None:
            results[i] = kept
        else:
            pending.append(i)
    bar = Progress(len(pending), show_progress, desc)

    def done(j, result):
        task = tasks[pending[j]]
        results[pending[j]] = result
        if task.draw is not None and draws is not None:
            draws.save(task.method, task.draw, result)
        bar.task(trial_count(result), counted=local)

    try:
        if local:
            for j, i in enumerate(pending):
                done(j, run_task(tasks[i], runner, on_trial, bar.trial, trials))
        else:
            executor.map(run_task, [tasks[i] for i in pending], done)
    finally:
        bar.close()
    return results


# -- summary --------------------------------------------------------------------------------

def _finite_or_none(value):
    return value if math.isfinite(value) else None


def trial_entry(record):
    """The summary.json entry of one trial: fjr_controller.verdict.summary, and where it is."""
    entry = {'index': record.index, 'purpose': record.purpose, 'recording': record.recording}
    for key, value in summary(record.trial, record.verdict).items():
        entry[key] = _finite_or_none(value) if isinstance(value, float) else value
    return entry


def search_entry(result):
    """The search part of a method's summary: DLCC, what binds where, margin, every trial."""
    s = result.search
    entry = {
        'dlcc_kg': s.dlcc, 'binding': None, 'joint': None, 'time_s': None, 'margin': None,
        'max_tip_error_at_dlcc_m': None, 'max_utilization_at_dlcc': None,
        'failing_payload_kg': s.failing_payload,
        'trials': [trial_entry(r) for r in result.records],
        'non_monotonic_kg': s.non_monotonic, 'notes': s.notes,
    }
    if s.passing is not None:
        v = s.passing.verdict
        entry.update(max_tip_error_at_dlcc_m=_finite_or_none(v.accuracy.worst),
                     max_utilization_at_dlcc=_finite_or_none(v.actuator.worst))
    if s.failing is not None:
        bound = s.failing.verdict.binding
        entry.update(binding=bound.name, joint=bound.joint, time_s=bound.time_s)
        if s.passing is not None:
            at_dlcc = (s.passing.verdict.actuator if bound.name == 'actuator'
                       else s.passing.verdict.accuracy)
            entry['margin'] = at_dlcc.margin
    return entry


def method_summary(result, draws=None):
    """The summary.json entry of one method: search, coefficient, trials, robust draws."""
    s = result.search
    coefficient = {'dlcc_kg': None, 'error': result.coefficient_error}
    c = result.coefficient
    if c is not None:
        dlcc = _finite_or_none(c.dlcc)
        coefficient = {
            'dlcc_kg': dlcc, 'c': _finite_or_none(c.c),
            'c_actuator': _finite_or_none(c.c_actuator),
            'c_accuracy': _finite_or_none(c.c_accuracy), 'extra_load_kg': _finite_or_none(
                c.extra_load), 'm_ref_kg': c.m_ref, 'binding': c.binding, 'joint': c.joint,
            'time_s': c.time_s, 'error': '',
            'relative_difference': (None if dlcc is None or s.dlcc == 0.0
                                    else (dlcc - s.dlcc) / s.dlcc),
        }
    cfg = result.config.controller
    closed_loop = law(result.method).relative_degree and not cfg.gains
    entry = {'method': result.method, 'gains': list(result.records[0].trial.gains),
             'poles': list(cfg.poles) if closed_loop else [],
             'search': search_entry(result), 'coefficient': coefficient,
             'paper_dlcc_kg': (PAPER_DLCC_KG.get(result.method)
                               if paper_case(result.config) else None)}
    if draws:
        entry['robust'] = robust_summary(draws)
    return entry


@functools.lru_cache(maxsize=8)
def _paper_arm_and_task(config):
    return (config.path, config.motor, config.controller.rate_hz, config.study.r_p,
            robots.joint_count(config.robot), joint_values('robot.K', config.robot.K, 2),
            joint_values('robot.Jr', config.robot.Jr, 2), tuple(config.robot.gravity))


def paper_case(config):
    """Whether `config` is the paper's case study, so that its §6 figures compare with it.

    The motor, path, rate, R_p, K and Jr must be the paper's, and the arm counts as the paper's
    when its mass matrix matches at a few angles (to 1e-12), however it is written (planar keys
    or URDF).
    """
    paper = load_config(default_config_path())
    try:
        if _paper_arm_and_task(config) != _paper_arm_and_task(paper):
            return False
    except ConfigError:
        return False
    p = robots.parameters(config.robot, 0.5)
    mine, theirs = robots.numeric(config.robot), robots.numeric(paper.robot)
    return all(np.allclose(mine.mass_matrix(q, p), theirs.mass_matrix(q, p), rtol=0, atol=1e-12)
               for q in ((0.0, 0.0), (0.3, 1.2), (-1.0, 2.5)))


def summarize(config, results, robust=None):
    """summary.json of a study: config, fjr version, the static limit, every method's DLCC.

    `static_capacity` (fjr_dlcc.static_capacity): the payload the arm holds still at every pose
    of the path, beside which each method's DLCC shows what the motion costs.
    """
    robust = robust or {}
    return {'fjr_version': __version__, 'config': config.to_dict(),
            'static_capacity': static_capacity(config).as_dict(),
            'controllers': {r.method: method_summary(r, robust.get(r.method)) for r in results}}


def split_results(tasks, results):
    """(nominal MethodStudy list, {method: [draw entries in draw order]})."""
    nominal = [r for t, r in zip(tasks, results) if t.draw is None]
    draws = {}
    for t, r in zip(tasks, results):
        if t.draw is not None:
            draws.setdefault(t.method, []).append(r)
    return nominal, draws


def run_study(config, runner=run_trial, on_trial=None, executor=None, show_progress=False,
              out='', trials=None, draws=None):
    """Every search of `config`'s study; returns (MethodStudy list, {method: draw entries})."""
    tasks = study_tasks(config, out)
    results = run_tasks(tasks, runner, on_trial, executor, show_progress, draws, trials)
    return split_results(tasks, results)


def run_and_report(config, out, runner=run_trial, on_trial=None, show_progress=True,
                   executor=None, fresh=False, trials=None):
    """Run the study into folder `out` (resuming what it finds there), write summary and report.

    The folder is claimed first (fjr_dlcc.store.claim: its fingerprint checked, its lock held
    until the report is written). In process the nominal trials are kept as .npz under
    out/trials/ (the ROS supervisor passes its own `trials` keeper and `on_trial` instead).
    Returns the summary.
    """
    out = Path(out)
    with store.claim(out, config, fresh):
        in_process = runner is run_trial and trials is None
        nominal, robust = run_study(config, runner, on_trial, executor, show_progress,
                                    str(out) if in_process else '', trials,
                                    store.DrawStore(out / store.DRAWS))
        return report_study(config, nominal, robust, out)


def report_study(config, nominal, robust, out):
    """Write out/summary.json and the report of a finished study; returns the summary."""
    from fjr_dlcc.report import write_report

    for result in nominal:
        for record in result.records:
            record.recording = store.relative(record.recording, out)
    summary = summarize(config, nominal, robust)
    files.write_text(out / 'summary.json', json.dumps(summary, indent=2) + '\n')
    write_report(summary, nominal, out)
    return summary


def print_table(summary, file=sys.stdout):
    """DLCC by method, search and coefficient (and robust), beside the paper's figures; static."""
    robust = any('robust' in c for c in summary['controllers'].values())
    print(f'{"method":<12} {"search [kg]":>11} {"binding":>9} {"coef. [kg]":>10} '
          f'{"paper [kg]":>10}' + (f' {"robust [kg]":>11}' if robust else ''), file=file)
    for method, c in summary['controllers'].items():
        coef = c['coefficient']['dlcc_kg']
        line = (f'{method:<12} {c["search"]["dlcc_kg"]:>11.3f} {c["search"]["binding"]!s:>9} '
                f'{"—" if coef is None else f"{coef:.3f}":>10} '
                + (f'{c["paper_dlcc_kg"]:>10.2f}' if c['paper_dlcc_kg'] else f'{"—":>10}'))
        if robust:
            line += f' {c["robust"]["dlcc_kg"]:>11.3f}'
        print(line, file=file)
    static = summary['static_capacity']
    print('static capacity (held still, stall torques): ' + (
        'unbounded (the payload loads no joint)' if static['kg'] is None else
        f"{static['kg']:.3f} kg, joint {static['joint']} at t = {static['time_s']:.3f} s"),
        file=file)


if __name__ == '__main__':
    from fjr_dlcc.cli import main

    sys.exit(main())
