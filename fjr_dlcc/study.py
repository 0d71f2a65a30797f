"""The DLCC study: every method of a config, by search and by the coefficient method, and a report.

    python -m fjr_dlcc.study --config config/paper.yaml --out results/paper
    python -m fjr_dlcc.study --config config/paper.yaml --out results/sweep \
        --sweep-poles -5,-10,-20,-40

Writes DIR/summary.json, DIR/report.md and its plots, and each trial's samples to
DIR/trials/<method>/ (or, run by the ROS supervisor, a rosbag2 recording per trial under bags/).
The trial runner is pluggable: in one process it is fjr_controller.trial.run_trial; the ROS
supervisor passes one that runs the trial over the plant and controller nodes.
"""

import argparse
from dataclasses import dataclass, field, replace
import json
import logging
import math
from pathlib import Path
import sys

from fjr_controller.gains import RELATIVE_DEGREE
from fjr_controller.trial import (
    add_controller_options,
    apply_overrides,
    attach_number_lists,
    floats,
    run_trial,
)
from fjr_dlcc.coefficient import CoefficientError, load_coefficients
from fjr_dlcc.constraints import evaluate
from fjr_dlcc.search import search
from fjr_sim import __version__
from fjr_sim.params import ConfigError, load_config
from fjr_sim.path import PathError

log = logging.getLogger(__name__)

# Published DLCC of the paper's case study (§6) [kg].
PAPER_DLCC_KG = {'link_fl': 1.73, 'rotor_fl': 1.70, 'joint_fl': 1.57, 'feedforward': 0.67}


@dataclass
class TrialRecord:
    """One trial of a study, its verdict and where it was recorded."""

    index: int  # order within its method's trials
    payload: float  # [kg]
    purpose: str  # 'search' | 'coefficient'
    trial: object  # fjr_controller.trial.Trial
    verdict: object  # fjr_dlcc.constraints.Verdict
    recording: str = ''  # path of its recording, relative to the study's output

    @property
    def passed(self):
        """Both constraints hold along the whole path."""
        return self.verdict.passed


@dataclass
class MethodStudy:
    """Search and coefficient results of one controller."""

    method: str
    config: object  # the Config this method ran with
    records: list = field(default_factory=list)
    search: object = None  # fjr_dlcc.search.SearchResult of TrialRecords
    coefficient: object = None  # fjr_dlcc.coefficient.CoefficientResult or None
    coefficient_error: str = ''

    def record_at(self, payload):
        """The first recorded trial at exactly `payload` [kg], or None."""
        return next((r for r in self.records if r.payload == payload), None)


def method_config(config, method):
    """`config` with its controller switched to `method`."""
    return replace(config, controller=replace(config.controller, method=method))


def study_method(config, method, runner=run_trial, on_trial=None, progress=None):
    """Search and coefficient DLCC of `method`; `on_trial(record)` sees each trial as it ends."""
    cfg = method_config(config, method)
    study = cfg.study
    result = MethodStudy(method, cfg)

    def trial_at(payload, purpose):
        trial = runner(cfg, payload)
        record = TrialRecord(len(result.records), payload, purpose, trial,
                             evaluate(trial, study.r_p))
        if on_trial is not None:
            on_trial(record)
        result.records.append(record)
        if progress is not None:
            progress(record)
        return record

    result.search = search(lambda m: trial_at(m, 'search'), study.payload_step, study.tolerance,
                           study.max_payload, study.probe_steps)
    no_load = result.record_at(0.0) or trial_at(0.0, 'coefficient')
    reference = result.record_at(study.m_ref) or trial_at(study.m_ref, 'coefficient')
    try:
        result.coefficient = load_coefficients(no_load.trial, reference.trial, cfg.motor,
                                               study.r_p, study.m_ref)
    except CoefficientError as error:
        result.coefficient_error = str(error)
    return result


def _finite_or_none(value):
    return value if math.isfinite(value) else None


def trial_entry(record):
    """The summary.json entry of one trial."""
    v = record.verdict
    return {
        'index': record.index, 'payload_kg': record.payload, 'purpose': record.purpose,
        'passed': v.passed, 'binding': v.binding.name,
        'max_utilization': _finite_or_none(v.actuator.worst),
        'utilization_joint': v.actuator.joint, 'utilization_time_s': v.actuator.time_s,
        'max_tip_error_m': _finite_or_none(v.accuracy.worst),
        'tip_error_time_s': v.accuracy.time_s,
        'diverged': v.diverged, 'reason': v.reason, 'samples': len(record.trial.t),
        'recording': record.recording,
    }


def method_summary(result):
    """The summary.json entry of one method: search, coefficient, trials."""
    s = result.search
    search_entry = {
        'dlcc_kg': s.dlcc, 'binding': None, 'joint': None, 'time_s': None, 'margin': None,
        'failing_payload_kg': s.failing_payload,
        'trials': [trial_entry(r) for r in result.records],
        'non_monotonic_kg': s.non_monotonic, 'notes': s.notes,
    }
    if s.failing is not None:
        bound = s.failing.verdict.binding
        search_entry.update(binding=bound.name, joint=bound.joint, time_s=bound.time_s)
        if s.passing is not None:
            at_dlcc = (s.passing.verdict.actuator if bound.name == 'actuator'
                       else s.passing.verdict.accuracy)
            search_entry['margin'] = at_dlcc.margin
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
    return {'method': result.method, 'gains': list(result.records[0].trial.gains),
            'poles': list(cfg.poles) if RELATIVE_DEGREE[result.method] and not cfg.gains else [],
            'search': search_entry, 'coefficient': coefficient,
            'paper_dlcc_kg': PAPER_DLCC_KG.get(result.method)}


def summarize(config, results):
    """summary.json of a study: config, fjr version, and every method."""
    return {'fjr_version': __version__, 'config': config.to_dict(),
            'controllers': {r.method: method_summary(r) for r in results}}


def run_study(config, runner=run_trial, on_trial=None, progress=None):
    """Every method of `config.study.methods`; returns the MethodStudy list."""
    return [study_method(config, m, runner, on_trial, progress) for m in config.study.methods]


def progress_bar(total_methods):
    """A tqdm progress callback that shows the trials as they run (on stderr)."""
    from tqdm import tqdm

    bar = tqdm(unit='trial', desc='DLCC study', file=sys.stderr, dynamic_ncols=True)

    def update(record):
        v = record.verdict
        bar.set_postfix_str(f'{record.trial.method} {record.payload:.4f} kg '
                            f'{"pass" if v.passed else "fail: " + v.binding.name}')
        bar.update(1)
    update.close = bar.close
    return update


def write_trial_samples(record, directory):
    """Save a trial's states and commands (what the summary is recomputed from) as .npz."""
    import numpy as np

    directory.mkdir(parents=True, exist_ok=True)
    path = directory / f'{record.index:03d}_{record.payload:.6f}kg.npz'
    np.savez_compressed(path, state=record.trial.state, tau_cmd=record.trial.tau_cmd,
                        payload=record.payload, reason=record.trial.reason)
    return path


def run_and_report(config, out, runner=run_trial, on_trial=None, show_progress=True):
    """Run the study, write summary.json and the report into `out`; returns the summary."""
    from fjr_dlcc.report import write_report

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)

    def save(record):
        if on_trial is not None:
            on_trial(record)
        else:
            path = write_trial_samples(record, out / 'trials' / record.trial.method)
            record.recording = str(path.relative_to(out))

    bar = progress_bar(len(config.study.methods)) if show_progress else None
    try:
        results = run_study(config, runner, save, bar)
    finally:
        if bar is not None:
            bar.close()
    summary = summarize(config, results)
    (out / 'summary.json').write_text(json.dumps(summary, indent=2) + '\n')
    write_report(summary, results, out)
    return summary


def run_pole_sweep(config, poles, out, show_progress=True):
    """The study for each pole location; writes DIR/poles_<p>/ and DIR/sweep.json and its plot."""
    from fjr_dlcc.report import write_sweep_report

    out = Path(out)
    sweep = {'poles': list(poles), 'studies': {}}
    for p in poles:
        cfg = replace(config, controller=replace(config.controller, poles=(p,), gains=()))
        summary = run_and_report(cfg, out / f'poles_{p:g}', show_progress=show_progress)
        sweep['studies'][f'{p:g}'] = {
            m: {'search_dlcc_kg': c['search']['dlcc_kg'], 'binding': c['search']['binding'],
                'coefficient_dlcc_kg': c['coefficient']['dlcc_kg']}
            for m, c in summary['controllers'].items()}
    (out / 'sweep.json').write_text(json.dumps(sweep, indent=2) + '\n')
    write_sweep_report(sweep, out)
    return sweep


def print_table(summary, file=sys.stdout):
    """DLCC by method, search and coefficient, beside the paper's figures."""
    print(f'{"method":<12} {"search [kg]":>11} {"binding":>9} {"coef. [kg]":>10} '
          f'{"paper [kg]":>10}', file=file)
    for method, c in summary['controllers'].items():
        coef = c['coefficient']['dlcc_kg']
        print(f'{method:<12} {c["search"]["dlcc_kg"]:>11.3f} {c["search"]["binding"]!s:>9} '
              f'{"—" if coef is None else f"{coef:.3f}":>10} '
              f'{c["paper_dlcc_kg"] or float("nan"):>10.2f}', file=file)


def main(argv=None):
    """Command line of the in-process study."""
    parser = argparse.ArgumentParser(prog='python -m fjr_dlcc.study', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', required=True,
                        help='ROS 2 parameters YAML (config/paper.yaml)')
    parser.add_argument('--out', required=True, help='output folder')
    parser.add_argument('--sweep-poles', type=floats,
                        help='comma-separated pole locations [1/s], e.g. -5,-10,-20,-40')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    add_controller_options(parser)
    args = parser.parse_args(attach_number_lists(argv))
    logging.basicConfig(level=logging.INFO, format='%(message)s')
    try:
        config = apply_overrides(load_config(args.config), args)
        if args.sweep_poles:
            run_pole_sweep(config, args.sweep_poles, args.out, not args.no_progress)
            print(f'pole sweep written to {args.out}/sweep.md')
            return 0
        summary = run_and_report(config, args.out, show_progress=not args.no_progress)
    except (ConfigError, PathError, OSError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    print_table(summary)
    print(f'report: {Path(args.out) / "report.md"}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
