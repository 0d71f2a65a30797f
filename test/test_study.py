"""The DLCC study of the default robot (config/paper.yaml), in process and from the command line.

One full study runs per module (fixture `full_study`, about 10 s); the command-line study runs
at the same time in a subprocess on the other core. Every number of its summary.json is then
recomputed from the trials it recorded, independently of the study code that produced it.
"""

from dataclasses import dataclass, replace
import json
import math
import os
from pathlib import Path
import re
import subprocess
import sys

import numpy as np
import pytest

from fjr_controller.trial import evaluate_samples, run_trial, setup_trial
from fjr_controller.verdict import evaluate
from fjr_dlcc import study, tradeoffs
from fjr_dlcc.coefficient import load_coefficients
from fjr_sim.params import config_from_dict

REPO = Path(__file__).resolve().parent.parent
PAPER_YAML = REPO / 'config' / 'paper.yaml'
PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
CLI_TIMEOUT_S = 300


def cli_env():
    """Environment of a study subprocess: headless plots, DDS on this host, the repo importable."""
    env = dict(os.environ, MPLBACKEND='Agg', ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST')
    env['PYTHONPATH'] = os.pathsep.join(p for p in (str(REPO), env.get('PYTHONPATH')) if p)
    return env


@dataclass
class StudyRun:
    """The in-process study (summary and output folder) and the command-line one running beside."""

    summary: dict
    out: Path
    cli_out: Path
    process: subprocess.Popen
    cli_output: tuple = None  # (returncode, stdout, stderr) once finished

    def cli_result(self):
        """Wait for the command-line study; (returncode, stdout, stderr)."""
        if self.cli_output is None:
            stdout, stderr = self.process.communicate(timeout=CLI_TIMEOUT_S)
            self.cli_output = (self.process.returncode, stdout, stderr)
        return self.cli_output


@pytest.fixture(scope='module')
def full_study(paper_config, tmp_path_factory):
    """run_and_report on config/paper.yaml, and the command-line study beside it.

    `python -m fjr_dlcc.study` on the same config starts first, in a subprocess, so that the
    two studies run in parallel on two cores.
    """
    cli_out = tmp_path_factory.mktemp('cli_study')
    process = subprocess.Popen(
        [sys.executable, '-m', 'fjr_dlcc.study', '--config', str(PAPER_YAML), '--out',
         str(cli_out)], cwd=REPO, env=cli_env(), stdout=subprocess.PIPE,
        stderr=subprocess.PIPE, text=True)
    run = None
    try:
        out = tmp_path_factory.mktemp('study')
        summary = study.run_and_report(paper_config, out, show_progress=False)
        run = StudyRun(summary, out, cli_out, process)
        yield run
    finally:
        if process.poll() is None:
            process.kill()
        if run is None or run.cli_output is None:
            process.communicate()


def load_summary(out):
    return json.loads((Path(out) / 'summary.json').read_text())


def reload_trial(config, method, out, entry):
    """Rebuild a recorded trial from its .npz: setup_trial + evaluate_samples."""
    data = np.load(Path(out) / entry['recording'])
    payload = float(data['payload'])
    setup = setup_trial(study.method_config(config, method), payload)
    return evaluate_samples(setup, data['state'], data['tau_cmd'], str(data['reason']))


def finite_or_none(value):
    return value if math.isfinite(value) else None


def test_summary_json_is_the_returned_summary(full_study, paper_config):
    """summary.json round-trips to the returned summary, and its config to config/paper.yaml."""
    on_disk = load_summary(full_study.out)
    assert on_disk == full_study.summary
    assert config_from_dict(on_disk['config']) == paper_config
    assert list(on_disk['controllers']) == list(paper_config.study.methods)


@pytest.mark.parametrize('method', ['link_fl', 'rotor_fl', 'joint_fl', 'feedforward'])
def test_dlcc_passes_and_one_tolerance_heavier_fails(full_study, paper_config, method):
    """The trial at the DLCC passes; one tolerance (5 g) heavier violates the binding constraint.

    Reference: fjr_controller.trial.run_trial + fjr_controller.verdict.evaluate, run here.
    """
    cfg = study.method_config(paper_config, method)
    s = full_study.summary['controllers'][method]['search']
    r_p, tol = paper_config.study.r_p, paper_config.study.tolerance
    at_dlcc = evaluate(run_trial(cfg, s['dlcc_kg']), r_p)
    assert at_dlcc.passed, (method, s['dlcc_kg'], at_dlcc)
    heavier = evaluate(run_trial(cfg, s['dlcc_kg'] + tol), r_p)
    assert not getattr(heavier, s['binding']).passed, (method, s['dlcc_kg'] + tol, heavier)


def test_binding_constraints_and_ranking(full_study):
    """Open loop bound by accuracy, linearized controllers by actuators, link_fl > feedforward.

    Reference: docs/design.md §1 and the paper's §6 (qualitative, no tolerance).
    """
    c = full_study.summary['controllers']
    assert c['feedforward']['search']['binding'] == 'accuracy'
    for method in ('link_fl', 'rotor_fl', 'joint_fl'):
        assert c[method]['search']['binding'] == 'actuator', method
    assert c['link_fl']['search']['dlcc_kg'] > c['feedforward']['search']['dlcc_kg']


@pytest.mark.parametrize('method', ['link_fl', 'rotor_fl', 'joint_fl', 'feedforward'])
def test_summary_recomputed_from_recorded_trials(full_study, method):
    """summary.json equals what its own recorded trials give when recomputed.

    Every trial entry, the search DLCC and the coefficient result are recomputed from the
    recorded .npz samples (states and commands) with the config in summary.json.
    Reference: setup_trial + evaluate_samples + constraints.evaluate on the reloaded samples,
    and the search rule applied here (largest passing payload below the lightest failure).
    Tolerance: exact equality. The .npz keeps the float64 arrays bit for bit and JSON keeps
    floats by their shortest round-trip repr, so the same float operations give equal values.
    """
    summary = load_summary(full_study.out)
    config = config_from_dict(summary['config'])
    r_p = config.study.r_p
    entry = summary['controllers'][method]
    trials = entry['search']['trials']
    assert [t['index'] for t in trials] == list(range(len(trials)))
    recorded = sorted((full_study.out / 'trials' / method).glob('*.npz'))
    assert [str(p.relative_to(full_study.out)) for p in recorded] == [
        t['recording'] for t in trials]

    rebuilt = {}
    for t in trials:
        trial = reload_trial(config, method, full_study.out, t)
        v = evaluate(trial, r_p)
        rebuilt[t['index']] = (trial, v)
        assert trial.payload == t['payload_kg']
        assert trial.method == method
        assert (t['passed'], t['binding'], t['diverged'], t['reason'], t['samples']) == (
            v.passed, v.binding.name, v.diverged, v.reason, len(trial.t)), t
        assert (t['max_utilization'], t['utilization_joint'], t['utilization_time_s']) == (
            finite_or_none(v.actuator.worst), v.actuator.joint, v.actuator.time_s), t
        assert (t['max_tip_error_m'], t['tip_error_time_s']) == (
            finite_or_none(v.accuracy.worst), v.accuracy.time_s), t

    # The search rule, applied to the recomputed verdicts of the search trials.
    search_trials = [(t['payload_kg'], rebuilt[t['index']][1]) for t in trials
                     if t['purpose'] == 'search']
    failing = [m for m, v in search_trials if not v.passed]
    s = entry['search']
    lightest_failure = min(failing) if failing else None
    assert s['failing_payload_kg'] == lightest_failure
    passing_below = [m for m, v in search_trials if v.passed and
                     (lightest_failure is None or m < lightest_failure)]
    assert s['dlcc_kg'] == max(passing_below, default=0.0)
    assert s['dlcc_kg'] + config.study.tolerance >= lightest_failure
    assert s['non_monotonic_kg'] == sorted(
        m for m, v in search_trials if v.passed and lightest_failure is not None
        and m > lightest_failure)
    v_fail = next(v for m, v in search_trials if m == lightest_failure)
    v_dlcc = next(v for m, v in search_trials if m == s['dlcc_kg'])
    bound = v_fail.binding
    assert (s['binding'], s['joint'], s['time_s']) == (bound.name, bound.joint, bound.time_s)
    assert s['margin'] == getattr(v_dlcc, bound.name).margin

    # The coefficient method from the reloaded no-load and m_ref trials.
    m_ref = config.study.m_ref
    no_load = next(rebuilt[t['index']][0] for t in trials if t['payload_kg'] == 0.0)
    reference = next(rebuilt[t['index']][0] for t in trials if t['payload_kg'] == m_ref)
    c = load_coefficients(no_load, reference, config.motor, r_p, m_ref)
    k = entry['coefficient']
    assert not k.get('error')
    assert (k['dlcc_kg'], k['c'], k['c_actuator'], k['c_accuracy'], k['extra_load_kg']) == (
        finite_or_none(c.dlcc), finite_or_none(c.c), finite_or_none(c.c_actuator),
        finite_or_none(c.c_accuracy), finite_or_none(c.extra_load))
    assert (k['m_ref_kg'], k['binding'], k['joint'], k['time_s']) == (
        m_ref, c.binding, c.joint, c.time_s)
    assert k['relative_difference'] == (c.dlcc - s['dlcc_kg']) / s['dlcc_kg']


def image_links(markdown):
    return re.findall(r'!\[[^\]]*\]\(([^)\s]+)\)', markdown)


def test_cli_study(full_study):
    """The command-line study exits 0 and writes summary.json, report.md and its PNGs.

    `python -m fjr_dlcc.study --config config/paper.yaml --out DIR`; summary.json has the
    documented keys.

    Reference: the in-process study of the same config; the run is deterministic, so the two
    summaries are equal (recording paths are relative to DIR).
    """
    code, stdout, stderr = full_study.cli_result()
    assert code == 0, stderr
    summary = load_summary(full_study.cli_out)
    assert {'config', 'controllers'} <= set(summary)
    for method, c in summary['controllers'].items():
        assert {'dlcc_kg', 'binding', 'joint', 'time_s', 'trials'} <= set(c['search']), method
        assert 'dlcc_kg' in c['coefficient'], method
    assert summary == full_study.summary
    for method in summary['controllers']:
        assert method in stdout
    report = (full_study.cli_out / 'report.md').read_text()
    links = image_links(report)
    assert len(links) >= 1 + 3 * len(summary['controllers'])
    for name in links:
        assert (full_study.cli_out / name).read_bytes()[:8] == PNG_SIGNATURE, name


@pytest.mark.parametrize(('edit', 'message'), [
    (lambda text: text.replace('l1: 1.0 ', 'l1: -1.0 '), 'robot.l1'),
    (lambda text: text.replace('r_p: 0.0079', 'r_p: fast'), 'study.r_p'),
    (None, 'bad.yaml: cannot read this parameters file: No such file'),
    (lambda text: text + '    sensing: {position_noise: -1.0e-6}\n', 'sensing.position_noise'),
    (lambda text: text + '    sensing: {delay_steps: -1}\n', 'sensing.delay_steps'),
    (lambda text: text + '    robust: {draws: 4, K: 1.0}\n', 'robust.K = 1.0 is outside'),
    (lambda text: text + '    robust: {draws: -1}\n', 'robust.draws'),
    (lambda text: text.replace('methods: [link_fl, rotor_fl,', 'methods: [link_fl, link_fl,'),
     'study.methods lists link_fl more than once'),
])
def test_cli_bad_config_exits_2(tmp_path, edit, message):
    """A bad or missing config: exit status 2 and an error message naming the problem."""
    config = tmp_path / 'bad.yaml'
    if edit is not None:
        text = PAPER_YAML.read_text()
        assert edit(text) != text
        config.write_text(edit(text))
    result = subprocess.run(
        [sys.executable, '-m', 'fjr_dlcc.study', '--config', str(config), '--out',
         str(tmp_path / 'out'), '--no-progress'], cwd=REPO, env=cli_env(), capture_output=True,
        text=True, timeout=60)
    assert result.returncode == 2, result.stderr
    assert 'error:' in result.stderr and message in result.stderr, result.stderr
    assert not (tmp_path / 'out' / 'summary.json').exists()


def reduced_config(config):
    """Two methods, a coarse search (0.5 kg steps, 0.1 kg tolerance, no probes): a fast study."""
    return replace(config, study=replace(config.study, methods=('link_fl', 'feedforward'),
                                         tolerance=0.1, payload_step=0.5, probe_steps=0))


def test_pole_sweep(full_study, paper_config, tmp_path):
    """run_pole_sweep writes its files and one study per pole that agrees with separate ones.

    Files: sweep.json, sweep.md, sweep_dlcc_vs_pole.png, poles_<p>/summary.json and report.md.

    References: (i) at pole −10, the full study of config/paper.yaml: same coefficient trials
    (0 and 1 kg), so the coefficient DLCC is equal exactly, and the coarse search's bracket
    implies fine_dlcc − 0.1 < coarse_dlcc ≤ fine_dlcc + 0.005; (ii) at pole −20, a separate
    study_method run here: equal exactly (deterministic); (iii) the feedforward baseline has no
    poles: equal at both.
    """
    config = reduced_config(paper_config)
    poles = [-10.0, -20.0]
    sweep = tradeoffs.run_pole_sweep(config, poles, tmp_path, show_progress=False)
    assert json.loads((tmp_path / 'sweep.json').read_text()) == sweep
    assert sweep['poles'] == poles and list(sweep['studies']) == ['-10', '-20']
    assert (tmp_path / 'sweep_dlcc_vs_pole.png').read_bytes()[:8] == PNG_SIGNATURE
    sweep_md = (tmp_path / 'sweep.md').read_text()
    assert 'sweep_dlcc_vs_pole.png' in image_links(sweep_md)
    for key, studies in sweep['studies'].items():
        assert set(studies) == {'link_fl', 'feedforward'}
        assert key in sweep_md
        for method, values in studies.items():
            assert f"{values['search_dlcc_kg']:.3f}" in sweep_md, (key, method)
        summary = load_summary(tmp_path / f'poles_{key}')
        assert summary['config']['controller']['poles'] == [float(key)]
        assert (tmp_path / f'poles_{key}' / 'report.md').is_file()
        for method, values in studies.items():
            c = summary['controllers'][method]
            assert values == {'search_dlcc_kg': c['search']['dlcc_kg'],
                              'binding': c['search']['binding'],
                              'coefficient_dlcc_kg': c['coefficient']['dlcc_kg'],
                              'max_tip_error_at_dlcc_m': c['search']['max_tip_error_at_dlcc_m'],
                              'max_utilization_at_dlcc': c['search']['max_utilization_at_dlcc']}
            at_dlcc = next(t for t in c['search']['trials']
                           if t['payload_kg'] == c['search']['dlcc_kg'] and t['passed'])
            assert values['max_tip_error_at_dlcc_m'] == at_dlcc['max_tip_error_m']
            assert values['max_utilization_at_dlcc'] == at_dlcc['max_utilization']

    fine = full_study.summary['controllers']
    for method, values in sweep['studies']['-10'].items():
        f = fine[method]
        assert values['coefficient_dlcc_kg'] == f['coefficient']['dlcc_kg'], method
        assert values['binding'] == f['search']['binding'], method
        assert (f['search']['dlcc_kg'] - 0.1 < values['search_dlcc_kg']
                <= f['search']['dlcc_kg'] + paper_config.study.tolerance), method

    cfg_20 = replace(config, controller=replace(config.controller, poles=(-20.0,), gains=()))
    separate = study.study_method(cfg_20, 'link_fl')
    entry = sweep['studies']['-20']['link_fl']
    assert (entry['search_dlcc_kg'], entry['binding'], entry['coefficient_dlcc_kg']) == (
        separate.search.dlcc, separate.search.failing.verdict.binding.name,
        separate.coefficient.dlcc)
    ff = [sweep['studies'][k]['feedforward'] for k in ('-10', '-20')]
    assert ff[0] == ff[1]


GOLDEN_REL = 1e-10  # utilization and coefficients: the general model against the old one [-]
GOLDEN_TIP = 1e-13  # tip errors [m]: the tips agree to ~1e-15 m, the errors are ~1e-7 … 1e-2 m
# c_accuracy (eq. 13) divides by max Δ_e − max Δ_n, a difference of nearly equal tip errors
# (rotor_fl: the 1e-15 m tip rounding becomes ~1e-6 relative); it binds for no paper method.
GOLDEN_ACCURACY_REL = 1e-5


def test_the_paper_study_is_unchanged(full_study):
    """No plant error, exact sensing: the DLCC and every trial's verdict as with the old model.

    Reference: test/golden/paper_study.json, written by `python -m fjr_dlcc.study --config
    config/paper.yaml` at commit 9217821 (the hand-derived planar two-link model). The general
    n-joint model (adam + CasADi) agrees with it to rounding, not bit for bit: the search DLCC,
    the trials' payloads, purposes, verdicts, binding joints and times, and the coefficient
    method's binding constraint, joint and time are exact; the max utilizations and the
    coefficients agree to GOLDEN_REL relative (measured worst 3.6e-12), c_accuracy to
    GOLDEN_ACCURACY_REL (measured 9.9e-7, rotor_fl), the max tip errors to GOLDEN_TIP absolute
    (measured worst 7.4e-16 m).
    """
    golden = json.loads((REPO / 'test' / 'golden' / 'paper_study.json').read_text())
    worst_rel = worst_tip = worst_accuracy = 0.0
    for method, expected in golden['controllers'].items():
        c = full_study.summary['controllers'][method]
        assert c['search']['dlcc_kg'] == expected['search_dlcc_kg'], method
        for key, want in expected['coefficient'].items():
            got = c['coefficient'][key]
            if key == 'c_accuracy' and isinstance(want, float):
                worst_accuracy = max(worst_accuracy, abs(got - want) / abs(want))
            elif isinstance(want, float):
                worst_rel = max(worst_rel, abs(got - want) / abs(want))
            else:
                assert got == want, (method, key)
        trials = [[t['payload_kg'], t['purpose'], t['passed'], t['max_utilization'],
                   t['utilization_joint'], t['utilization_time_s'], t['max_tip_error_m'],
                   t['tip_error_time_s']] for t in c['search']['trials']]
        assert len(trials) == len(expected['trials']), method
        for got, want in zip(trials, expected['trials'], strict=True):
            exact = [0, 1, 2, 4, 5, 7]
            assert [got[i] for i in exact] == [want[i] for i in exact], (method, got, want)
            worst_rel = max(worst_rel, abs(got[3] - want[3]) / abs(want[3]))
            worst_tip = max(worst_tip, abs(got[6] - want[6]))
    assert worst_rel < GOLDEN_REL and worst_tip < GOLDEN_TIP, (worst_rel, worst_tip)
    assert worst_accuracy < GOLDEN_ACCURACY_REL, worst_accuracy
