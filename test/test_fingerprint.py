"""A study folder resumes only for the same fingerprint: config, URDF content, fjr, functions.

References: a study of the edited arm run into an empty folder (what `--fresh` must give), the
fingerprint of the unedited files (what a copy elsewhere must give), and the compiled libraries
in fjr_sim.compiled's cache (whose names the function keys must be).
"""

from dataclasses import replace
import json
from pathlib import Path
import shutil

import pytest
import yaml

from fjr_controller import engine
from fjr_controller.trial import run_trial
from fjr_dlcc import cli, fingerprint, store
from fjr_sim import compiled
from fjr_sim import robot as robots
from fjr_sim.params import ConfigError, load_config

REPO = Path(__file__).resolve().parent.parent
# One method, a 1 s path, a coarse search: 8 trials, about 3 s.
COARSE = {'path': {'duration': 1.0},
          'study': {'payload_step': 1.0, 'tolerance': 0.25, 'probe_steps': 0,
                    'max_payload': 8.0}}


def urdf_study(folder):
    """config/paper_urdf.yaml (with COARSE) and config/paper_arm.urdf copied into `folder`."""
    folder.mkdir(parents=True, exist_ok=True)
    shutil.copy(REPO / 'config' / 'paper_arm.urdf', folder / 'paper_arm.urdf')
    document = yaml.safe_load((REPO / 'config' / 'paper_urdf.yaml').read_text())
    for section, values in COARSE.items():
        document['/**']['ros__parameters'][section].update(values)
    config = folder / 'paper_urdf.yaml'
    config.write_text(yaml.safe_dump(document, sort_keys=False))
    return config


def heavier_link2(urdf):
    """Link 2's mass 1 → 2 kg in `urdf` (config/paper_arm.urdf's layout)."""
    head, link2, tail = urdf.read_text().partition('<link name="link2">')
    assert link2 and '<mass value="1.0"/>' in tail
    urdf.write_text(head + link2 + tail.replace('<mass value="1.0"/>', '<mass value="2.0"/>', 1))


def study(config, out, *options):
    """`python -m fjr_dlcc.study` in this process: its exit code."""
    return cli.main(['--config', str(config), '--methods', 'link_fl', '--workers', '1',
                     '--no-progress', '--out', str(out), *options])


def summary(out):
    """The summary.json in `out`."""
    return json.loads((out / 'summary.json').read_text())


def dlcc(out):
    """link_fl's search DLCC in `out` [kg]."""
    return summary(out)['controllers']['link_fl']['search']['dlcc_kg']


def test_an_edited_urdf_is_refused_and_fresh_studies_the_new_arm(tmp_path, capsys):
    config = urdf_study(tmp_path / 'robot')
    out = tmp_path / 'out'
    assert study(config, out) == 0
    old = dlcc(out)
    heavier_link2(tmp_path / 'robot' / 'paper_arm.urdf')
    capsys.readouterr()
    assert study(config, out) == 2
    error = capsys.readouterr().err
    assert (f'error: {out} holds another study (robot.urdf content '
            f'({tmp_path}/robot/paper_arm.urdf): sha256 ') in error, error
    assert 'engine link_fl: key ' in error and '--fresh' in error
    assert dlcc(out) == old  # nothing was touched
    assert study(config, out, '--fresh') == 0
    assert study(config, tmp_path / 'reference') == 0  # the new arm in an empty folder
    assert summary(out) == summary(tmp_path / 'reference')
    assert dlcc(out) != old, (old, dlcc(out))  # 4.75 kg → 4.25 kg


def test_another_fjr_version_is_refused(tmp_path, capsys, monkeypatch):
    config = urdf_study(tmp_path / 'robot')
    assert study(config, tmp_path / 'out') == 0
    monkeypatch.setattr(fingerprint, '__version__', '0.3.0')
    capsys.readouterr()
    assert study(config, tmp_path / 'out') == 2
    assert ('holds another study (fjr_version: 0.2.0 → 0.3.0); rerun with --fresh'
            in capsys.readouterr().err)


def test_a_copied_project_resumes_its_folder(tmp_path):
    """The URDF's path does not decide, its content does: a moved project resumes."""
    first = load_config(urdf_study(tmp_path / 'a'))
    moved = load_config(urdf_study(tmp_path / 'b'))
    assert first.robot.urdf != moved.robot.urdf
    with store.claim(tmp_path / 'out', first):
        pass
    with store.claim(tmp_path / 'out', moved):
        pass
    document = fingerprint.read(tmp_path / 'out' / fingerprint.FILE)
    assert document[fingerprint.SECTION]['files']['robot.urdf']['path'] == moved.robot.urdf
    assert load_config(tmp_path / 'out' / fingerprint.FILE) == moved  # a parameters file


def test_files_the_urdf_names_are_hashed_or_recorded_missing(tmp_path):
    """A mesh that resolves is hashed (its change is named), one that does not is 'missing'."""
    config_file = urdf_study(tmp_path / 'robot')
    urdf = tmp_path / 'robot' / 'paper_arm.urdf'
    urdf.write_text(urdf.read_text().replace(
        '<link name="link1">', '<link name="link1"><visual><geometry><mesh filename='
        '"meshes/link1.stl"/></geometry></visual><visual><geometry><mesh filename='
        '"package://no_such_package_fjr/link2.stl"/></geometry></visual>'))
    (tmp_path / 'robot' / 'meshes').mkdir()
    mesh = tmp_path / 'robot' / 'meshes' / 'link1.stl'
    mesh.write_bytes(b'solid one')
    config = load_config(config_file)
    before = fingerprint.fingerprint(config)
    files = before[fingerprint.SECTION]['files']
    assert files['robot.urdf names meshes/link1.stl'] == {
        'path': str(mesh), 'sha256': fingerprint.sha256(b'solid one')}
    assert files['robot.urdf names package://no_such_package_fjr/link2.stl']['sha256'] == (
        'missing')
    mesh.write_bytes(b'solid two')
    changed = fingerprint.differences(before, fingerprint.fingerprint(config))
    assert changed == [f'robot.urdf names meshes/link1.stl ({mesh}): sha256 '
                       f'{fingerprint.sha256(b"solid one")[:12]}… → '
                       f'{fingerprint.sha256(b"solid two")[:12]}…']


@pytest.mark.parametrize('old', ['params', 'outputs'])
def test_a_folder_of_an_older_fjr_is_refused(tmp_path, paper_config, old):
    """Before fingerprints: study.yaml was the parameters file alone; before that, nothing."""
    if old == 'params':
        (tmp_path / fingerprint.FILE).write_text(yaml.safe_dump(
            {'/**': {'ros__parameters': paper_config.to_dict()}}))
        reason = 'cannot be resumed: .*study.yaml holds no fingerprint of this fjr'
    else:
        (tmp_path / 'trials').mkdir()
        reason = 'holds study results but no study.yaml'
    with pytest.raises(store.OutputFolderError, match=f'{tmp_path} {reason}.*--fresh'):
        store.claim(tmp_path, paper_config)
    with store.claim(tmp_path, paper_config, fresh=True):
        assert fingerprint.read(tmp_path / fingerprint.FILE) is not None


def test_function_keys_name_the_libraries_the_trials_load(paper_config):
    """After a trial (engine) and the law the ROS controller calls, their .so are in the cache."""
    if compiled.compiler() is None:
        pytest.skip('no C compiler: the Functions run in the virtual machine, nothing is built')
    config = replace(paper_config, path=replace(paper_config.path, duration=0.01),
                     study=replace(paper_config.study, methods=('joint_fl',)))
    run_trial(replace(config, controller=replace(config.controller, method='joint_fl')), 0.0)
    keys = fingerprint.function_keys(config)
    chain = robots.robot_chain(config.robot)
    engine.law_function(chain, config.robot.gravity, 'joint_fl')
    for what in ('engine joint_fl', 'law joint_fl'):
        assert (compiled.cache_dir() / f'{keys[what]}.so').is_file(), what
    assert set(keys) == {'engine joint_fl', 'law joint_fl', 'design joint_fl', 'plant step'}


def test_a_worker_models_the_studys_urdf_or_refuses(tmp_path):
    """A process that read the URDF before it was edited reads it again; mid-study: refused."""
    config = load_config(urdf_study(tmp_path / 'robot'))
    urdf = tmp_path / 'robot' / 'paper_arm.urdf'
    old = fingerprint.robot_sha256(config.robot)  # robot_chain now holds the old text
    heavier_link2(urdf)
    new = fingerprint.sha256(urdf.read_text())
    fingerprint.check_robot(config.robot, new)  # a worker of the new study: reads it again
    assert fingerprint.robot_sha256(config.robot) == new
    with pytest.raises(ConfigError, match=f'robot.urdf {urdf} changed during the study '
                                          rf'\(sha256 {old[:12]}… when it started, '
                                          rf'{new[:12]}… now\).*--fresh'):
        fingerprint.check_robot(config.robot, old)
