"""Load diagrams (fjr_dlcc.diagram): the DLCC at each centre of mass of a grid in the tip frame.

References: a separate study (fjr_dlcc.study.run_study) of the config with the payload's centre
of mass at the grid point, and fjr_dlcc.static_capacity there (the same deterministic
computations: exact equality); the same diagram on two Dask workers (exact); the folder
fingerprint's kind against studies of another kind; the command line's refusals (exit 2).
"""

from dataclasses import replace
import json
import re

from conftest import REPO
import pytest
from test_report import assert_png, image_links

from fjr_dlcc import diagram
from fjr_dlcc.cli import main
from fjr_dlcc.parallel import executor
from fjr_dlcc.static_capacity import static_capacity
from fjr_dlcc.store import OutputFolderError
from fjr_dlcc.study import run_and_report, run_study
from fjr_dlcc.tradeoffs import point_entry
from fjr_sim.params import ConfigError, load_config

GRID = diagram.Grid(axial=(0.0, 0.15), radial=(0.05,), axial_axis='x', radial_axis='y')


@pytest.fixture(scope='module')
def short_planar3():
    """The vertical 3-joint arm on a 0.5 s path, two methods, a coarse search."""
    config = load_config(REPO / 'config' / 'planar3_vertical.yaml')
    return replace(config, path=replace(config.path, duration=0.5),
                   robot=replace(config.robot, payload_com=(0.0, 0.0, 0.02),
                                 payload_gyration=0.04),
                   study=replace(config.study, methods=('link_fl', 'feedforward'),
                                 payload_step=0.5, tolerance=0.05, probe_steps=1,
                                 max_payload=6.0))


@pytest.fixture(scope='module')
def serial_diagram(short_planar3, tmp_path_factory):
    out = tmp_path_factory.mktemp('diagram')
    return out, diagram.run_payload_diagram(short_planar3, GRID, out, show_progress=False)


def test_a_grid_point_is_the_study_with_that_centre_of_mass(short_planar3, serial_diagram):
    """Each point's entries equal a study run with robot.payload_com set there (z kept)."""
    out, found = serial_diagram
    assert json.loads((out / 'payload_diagram.json').read_text()) == found
    assert list(found['points']) == ['0,0.05', '0.15,0.05']
    point = found['points']['0.15,0.05']
    assert point['com_m'] == [0.15, 0.05, 0.02]
    config = replace(short_planar3, robot=replace(short_planar3.robot,
                                                  payload_com=(0.15, 0.05, 0.02)))
    nominal, draws = run_study(config)
    assert point['methods'] == {r.method: point_entry(r, draws.get(r.method)) for r in nominal}
    assert point['static_capacity'] == static_capacity(config).as_dict()
    assert point['methods']['link_fl']['search_dlcc_kg'] != (
        found['points']['0,0.05']['methods']['link_fl']['search_dlcc_kg'])


def test_the_report_holds_every_point(serial_diagram):
    """payload_diagram.md: a row per grid point with each method's DLCC; the chart is a PNG."""
    out, found = serial_diagram
    report = (out / 'payload_diagram.md').read_text()
    for name in image_links(report):
        assert_png(out / name)
    for point in found['points'].values():
        dlcc = point['methods']['link_fl']['search_dlcc_kg']
        row = f"| {point['axial_m'] * 1e3:g} | {point['radial_m'] * 1e3:g} | {dlcc:.3f} ("
        assert any(line.replace(' ', '').startswith(row.replace(' ', ''))
                   for line in report.splitlines()), row


def test_on_dask_workers_the_diagram_is_the_same(short_planar3, serial_diagram, tmp_path):
    """Each (point, method) search a task on two workers: the same diagram, exactly."""
    cluster = executor(workers=2)
    try:
        found = diagram.run_payload_diagram(short_planar3, GRID, tmp_path, cluster,
                                            show_progress=False)
    finally:
        cluster.close()
    assert found == serial_diagram[1]


def test_the_folder_is_never_reused_for_another_kind(short_planar3, serial_diagram, tmp_path):
    """A diagram's folder refuses a plain study and another grid; a study's refuses a diagram."""
    out, _ = serial_diagram
    with pytest.raises(OutputFolderError, match=r'kind: payload diagram axial x 0,0.15 radial '
                                                r'y 0.05 → \(none\)'):
        run_and_report(short_planar3, out, show_progress=False)
    other = replace(GRID, radial=(0.1,))
    with pytest.raises(OutputFolderError, match=r'radial y 0\.05 → payload diagram'):
        diagram.run_payload_diagram(short_planar3, other, out, show_progress=False)
    quick = replace(short_planar3, path=replace(short_planar3.path, duration=0.05),
                    study=replace(short_planar3.study, methods=('feedforward',)))
    run_and_report(quick, tmp_path, show_progress=False)
    with pytest.raises(OutputFolderError, match=r'kind: \(none\) → payload diagram'):
        diagram.run_payload_diagram(quick, GRID, tmp_path, show_progress=False)


@pytest.mark.parametrize(('text', 'message'), [
    ('0,0.2', r'give LO,HI,COUNT'), ('0,0.2,1', r'COUNT must be an integer ≥ 2'),
    ('0.2,0,3', r'LO < HI'), ('0,0.2,2.5', r'COUNT must be an integer'),
    ('0,nan,3', r'must be finite'), ('a,b,c', r'give LO,HI,COUNT'),
])
def test_bad_offsets_are_refused(text, message):
    with pytest.raises(ConfigError, match=rf'--axial {re.escape(text)}: .*{message}'):
        diagram.offsets(text, '--axial')


def test_a_bad_grid_is_refused():
    with pytest.raises(ConfigError, match='--axial-axis and --radial-axis are both z'):
        diagram.Grid((0.0,), (0.0,), 'z', 'z')
    with pytest.raises(ConfigError, match='441 grid points, more than 400'):
        diagram.Grid(tuple(range(21)), tuple(range(21)))
    assert diagram.offsets('0,0.2,3', '--axial') == (0.0, 0.1, 0.2)
    assert diagram.offsets('-0.05', '--radial') == (-0.05,)


@pytest.mark.parametrize(('argv', 'message'), [
    (['--payload-diagram', '--axial', '0,0.1,1'], 'COUNT must be an integer ≥ 2'),
    (['--payload-diagram', '--axial-axis', 'x', '--radial-axis', 'x'], 'are both x'),
    (['--radial', '-0.1,0.1,3'], '--radial need(s) --payload-diagram'),
])
def test_the_command_line_refuses_before_any_work(argv, message, tmp_path, capsys):
    code = main(['--config', str(REPO / 'config' / 'paper.yaml'), '--out', str(tmp_path / 'x'),
                 '--workers', '1', *argv])
    assert code == 2 and message in capsys.readouterr().err
    assert not (tmp_path / 'x').exists()
