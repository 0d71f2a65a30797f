"""fjr_dlcc.report: report.md and its plots for a small study, and the pole-sweep report.

A coarse study of all four methods (0.5 kg steps, 0.1 kg tolerance, no probes) runs once per
module. The markdown is parsed back and compared with the summary it was written from; the
plots are checked to be real PNG files. Edge cases (non-monotonic feasibility, a diverged
reference trial, failure at no load, no failure up to the maximum) use a runner that alters
real trials.
"""

from dataclasses import replace
import json
import re
import struct

from conftest import REPO
import numpy as np
import pytest

from fjr_controller.trial import run_trial
from fjr_dlcc import study
from fjr_dlcc.tradeoff_report import write_sweep_report
from fjr_sim.params import load_config

PNG_SIGNATURE = b'\x89PNG\r\n\x1a\n'
PAPER = {'link_fl': '1.73', 'rotor_fl': '1.70', 'joint_fl': '1.57', 'feedforward': '0.67'}


def write_report(*args, **kwargs):
    """fjr_dlcc.report.write_report, imported when called (core_bugs.STUDY: it fails to import)."""
    from fjr_dlcc.report import write_report as write
    return write(*args, **kwargs)


def coarse(config, **changes):
    """The config with a coarse, fast search."""
    settings = {'tolerance': 0.1, 'payload_step': 0.5, 'probe_steps': 0, **changes}
    return replace(config, study=replace(config.study, **settings))


@pytest.fixture(scope='module')
def small_study(paper_config, tmp_path_factory):
    """run_and_report of the coarse study: (summary, output folder, report.md text)."""
    out = tmp_path_factory.mktemp('report')
    summary = study.run_and_report(coarse(paper_config), out, show_progress=False)
    return summary, out, (out / 'report.md').read_text()


def table_after(markdown, heading):
    """The first pipe table after `heading`: list of {column header: cell text} rows."""
    lines = markdown.splitlines()
    start = lines.index(heading)
    rows = []
    for line in lines[start + 1:]:
        if line.startswith('|'):
            rows.append([c.strip() for c in line.strip().strip('|').split('|')])
        elif rows:
            break
    header, rule, *body = rows
    assert all(set(c) <= set('-:') for c in rule)
    return [dict(zip(header, r)) for r in body]


def number(cell):
    """The first number in a cell ('1.730', '+0.1 %', '-5.5 %')."""
    return float(re.search(r'[-+−]?\d+(\.\d+)?(e[-+]\d+)?', cell).group().replace('−', '-'))


def image_links(markdown):
    return re.findall(r'!\[[^\]]*\]\(([^)\s]+)\)', markdown)


def assert_png(path):
    """A PNG file: its signature and a non-empty IHDR image size."""
    data = path.read_bytes()
    assert data[:8] == PNG_SIGNATURE, path
    assert data[12:16] == b'IHDR', path
    width, height = struct.unpack('>II', data[16:24])
    assert width > 100 and height > 100, (path, width, height)


def test_dlcc_table_matches_the_summary(small_study):
    """Every method is in the DLCC table with the summary's numbers and the paper's figures.

    Reference: summary.json. Tolerance: half a unit of the last printed digit (3 decimals for
    kg, 1 decimal for %); the paper's figures exactly as published (1.73, 1.70, 1.57, 0.67).
    """
    summary, out, report = small_study
    assert json.loads((out / 'summary.json').read_text()) == summary
    rows = {r['method']: r for r in table_after(report, '## DLCC by method')}
    assert list(rows) == list(summary['controllers']) == list(PAPER)
    for method, c in summary['controllers'].items():
        row = rows[method]
        s, k = c['search'], c['coefficient']
        assert abs(number(row['search [kg]']) - s['dlcc_kg']) <= 5e-4, method
        assert abs(number(row['coefficient [kg]']) - k['dlcc_kg']) <= 5e-4, method
        assert abs(number(row['coef. vs search']) - 100.0 * k['relative_difference']) <= 0.05
        assert row['paper [kg]'] == PAPER[method]
        paper = float(PAPER[method])
        assert abs(number(row['search vs paper'])
                   - 100.0 * (s['dlcc_kg'] - paper) / paper) <= 0.05, method
        binding = row['binding constraint']
        assert binding.startswith(s['binding']), method
        assert f"t = {s['time_s']:.3f} s" in binding, method
        assert (f"joint {s['joint']}" if s['binding'] == 'actuator' else 'tip') in binding


def test_search_and_coefficient_tables_match_the_summary(small_study):
    """Search details (DLCC, first failure, trials) and the coefficients c_a, c_p, c.

    Reference: summary.json; tolerance half a unit of the last printed digit.
    """
    summary, _, report = small_study
    search_rows = {r['method']: r for r in table_after(report, '### Search')}
    coefficient_rows = {r['method']: r for r in table_after(
        report, '### Coefficient method (eqs. 12–15)')}
    for method, c in summary['controllers'].items():
        s, k = c['search'], c['coefficient']
        row = search_rows[method]
        assert abs(number(row['DLCC [kg]']) - s['dlcc_kg']) <= 5e-6
        assert abs(number(row['first failure [kg]']) - s['failing_payload_kg']) <= 5e-6
        assert row['binding'] == s['binding']
        assert int(row['trials']) == len(s['trials'])
        row = coefficient_rows[method]
        for column, key in (('c_a (eq. 12)', 'c_actuator'), ('c_p (eq. 13)', 'c_accuracy'),
                            ('c (eq. 14)', 'c')):
            if k[key] is None:
                assert row[column] == '∞', (method, column)
            else:
                assert abs(number(row[column]) - k[key]) <= 5e-5 * max(1.0, abs(k[key]))
        assert abs(number(row['DLCC = m_ref + m_load [kg]']) - k['dlcc_kg']) <= 5e-5


def test_png_links_exist_and_are_png(small_study):
    """Every image link points to a PNG beside report.md; each method has its three plots."""
    summary, out, report = small_study
    links = image_links(report)
    assert len(links) == len(set(links))
    for name in links:
        assert_png(out / name)
    for method in summary['controllers']:
        for kind in ('path', 'torque', 'constraints'):
            assert f'{method}_{kind}.png' in links, (method, kind)
    assert 'dlcc_by_method.png' in links


def test_trial_tables_list_every_trial(small_study):
    """Each method's trial table has one row per recorded trial, payloads in evaluation order."""
    summary, _, report = small_study
    for method, c in summary['controllers'].items():
        rows = table_after(report, f'## `{method}`')
        trials = c['search']['trials']
        assert [number(r['payload [kg]']) for r in rows] == pytest.approx(
            [t['payload_kg'] for t in trials], abs=5e-6)
        assert [r['verdict'].startswith('pass') for r in rows] == [t['passed'] for t in trials]


def test_config_and_version_in_report(small_study):
    """The fjr version and the essentials of the config are written out."""
    summary, _, report = small_study
    assert f"fjr {summary['fjr_version']}" in report
    for text in ('K = 20 N·m/rad', 'Jr = 3 kg·m²', 'tau_stall = 0.424 N·m',
                 'w_noload = 1 rad/s', 'R_p = 7.9 mm', 'tolerance = 100 g',
                 'x_d(t) = 1.05 − 0.02·t^2', 'y_d(t) = 1.05 + 0.01·t^2', 'T = 5 s',
                 'poles -10', 'gains 10000, 4000, 600, 40', 'gains 100, 20'):
        assert text in report, text
    # the coarse feedforward reference trial (1 kg) already fails accuracy: c < 0 is noted
    assert re.search(r'`feedforward` coefficient method: .* c = -\d', report)


def truncated(trial, reason='diverged at t = 2.5 s: a test divergence'):
    """The trial cut at half its samples with a non-finite last command, as if it diverged."""
    n = len(trial.t) // 2
    tau_cmd = trial.tau_cmd[:n].copy()
    tau_cmd[-1] = np.nan
    utilization = trial.joint_utilization[:n].copy()
    utilization[-1] = np.nan
    return replace(trial, t=trial.t[:n], state=trial.state[:n], tau_cmd=tau_cmd,
                   tau=trial.tau[:n], tip=trial.tip[:n], tip_d=trial.tip_d[:n],
                   tip_error=trial.tip_error[:n], orientation_error=trial.orientation_error[:n],
                   joint_utilization=utilization, reason=reason,
                   complete=False)


def report_of(config, method, runner, out):
    result = study.study_method(config, method, runner)
    summary = study.summarize(replace(config, study=replace(config.study, methods=(method,))),
                              [result])
    write_report(summary, [result], out)
    report = (out / 'report.md').read_text()
    for name in image_links(report):
        assert_png(out / name)
    return summary, report


def test_non_monotonic_and_coefficient_error_are_noted(paper_config, tmp_path):
    """Feedforward whose runner makes 1.5 kg feasible again and the 1 kg trial diverge.

    Payloads ≥ 1.2 kg run as 1 kg lighter (1.5 → 0.5 kg passes: non-monotonic) and the
    reference trial at m_ref = 1 kg is cut short (the coefficient method must refuse it).
    """
    def runner(cfg, payload):
        trial = run_trial(cfg, payload - 1.0 if payload >= 1.2 else payload)
        return truncated(trial) if payload == 1.0 else trial

    config = coarse(paper_config, probe_steps=2)
    summary, report = report_of(config, 'feedforward', runner, tmp_path)
    s = summary['controllers']['feedforward']['search']
    assert s['non_monotonic_kg'] == [1.5]
    assert 'not monotonic' in report and '1.5 kg' in report
    assert 'coefficient method failed' in report and 'did not complete' in report
    row = table_after(report, '## DLCC by method')[0]
    assert row['coefficient [kg]'] == '—'
    assert abs(number(row['search [kg]']) - s['dlcc_kg']) <= 5e-4


def test_failure_at_no_load(paper_config, tmp_path):
    """Every trial diverges: DLCC 0, no passing trial; the report still renders with a note."""
    summary, report = report_of(coarse(paper_config), 'link_fl',
                                lambda cfg, m: truncated(run_trial(cfg, m)), tmp_path)
    s = summary['controllers']['link_fl']['search']
    assert s['dlcc_kg'] == 0.0 and s['failing_payload_kg'] == 0.0
    assert 'fails with no payload' in report
    assert number(table_after(report, '## DLCC by method')[0]['search [kg]']) == 0.0


def test_no_failure_up_to_max_payload(paper_config, tmp_path):
    """max_payload = 0.5 kg and link_fl passes there: no failing trial, a note, no binding."""
    summary, report = report_of(coarse(paper_config, max_payload=0.5), 'link_fl', run_trial,
                                tmp_path)
    s = summary['controllers']['link_fl']['search']
    assert s['dlcc_kg'] == 0.5 and s['failing_payload_kg'] is None
    assert 'no trial failed up to study.max_payload = 0.5 kg' in report
    assert table_after(report, '## DLCC by method')[0]['binding constraint'] == '—'


def test_sweep_report(tmp_path):
    """sweep.md tabulates every pole and method from the sweep dict; the plot is a PNG.

    Reference: the synthetic sweep dict written here (the report only formats it).
    """
    at = {'max_tip_error_at_dlcc_m': 0.0012, 'max_utilization_at_dlcc': 0.9991}
    sweep = {'poles': [-5.0, -10.0, -20.0], 'r_p': 0.0079, 'studies': {
        key: {'link_fl': {'search_dlcc_kg': 1.7 + 0.01 * i, 'binding': 'actuator',
                          'coefficient_dlcc_kg': 1.75, **at},
              'joint_fl': {'search_dlcc_kg': 1.4 - 0.1 * i, 'binding': 'actuator',
                           'coefficient_dlcc_kg': None, **at},
              'feedforward': {'search_dlcc_kg': 0.68, 'binding': 'accuracy',
                              'coefficient_dlcc_kg': 0.776, **at}}
        for i, key in enumerate(('-5', '-10', '-20'))}}
    path = write_sweep_report(sweep, tmp_path)
    assert path == tmp_path / 'sweep.md'
    assert_png(tmp_path / 'sweep_dlcc_vs_pole.png')
    md = path.read_text()
    assert 'sweep_dlcc_vs_pole.png' in image_links(md)
    rows = {r['pole [1/s]']: r for r in table_after(md, '# DLCC against pole location')}
    assert list(rows) == ['-5', '-10', '-20']
    for i, key in enumerate(rows):
        assert rows[key]['link_fl [kg]'] == f'{1.7 + 0.01 * i:.3f} (actuator) / 1.750'
        assert rows[key]['joint_fl [kg]'] == f'{1.4 - 0.1 * i:.3f} (actuator) / —'
        assert rows[key]['feedforward [kg]'] == '0.680 (accuracy) / 0.776'
        assert f'poles_{key}/report.md' in rows[key]['report']
    errors = {r['pole [1/s]']: r for r in table_after(md, '## At the DLCC')}
    assert errors['-10']['link_fl'] == '1.200 / 0.9991'


def test_the_tip_path_says_its_view_and_the_trials_their_orientation_error(small_study):
    """The paper arm's tip path is drawn in the x–y plane at z = 0, and says so.

    Each trial's row has its largest orientation error from summary.json (to half a unit of
    the 4th significant digit).
    """
    summary, _, report = small_study
    for method, c in summary['controllers'].items():
        rows = table_after(report, f'## `{method}`')
        for row, trial in zip(rows, c['search']['trials'], strict=True):
            want = trial['max_orientation_error_rad'] * 1e3
            got = number(row['max orientation error [mrad]'])
            assert abs(got - want) <= 5e-4 * abs(want), (method, got, want)
    assert report.count('in the x–y plane (z = 0 m throughout)') == len(summary['controllers'])


def test_a_spatial_tip_path_is_drawn_in_its_three_projections(tmp_path):
    """The PUMA's Cartesian task (tool0 rises 0.2 m) is drawn in x–y, x–z and y–z, and says so.

    A coarse link_fl study of config/puma560_cartesian.yaml; the report names the z range of
    the desired path (from −0.1144 to 0.08565 m: path.z's polynomial at 0 and 5 s).
    """
    config = load_config(REPO / 'config' / 'puma560_cartesian.yaml')
    config = coarse(config, payload_step=4.0, tolerance=1.0, max_payload=8.0,
                    methods=('link_fl',))
    summary = study.run_and_report(config, tmp_path, show_progress=False)
    report = (tmp_path / 'report.md').read_text()
    assert ('in space, in its x–y, x–z and y–z projections (z from -0.1144 to 0.08565 m)'
            in report)
    assert_png(tmp_path / 'link_fl_path.png')
    trials = summary['controllers']['link_fl']['search']['trials']
    assert all(t['max_orientation_error_rad'] > 0.0 for t in trials)
