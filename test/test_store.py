"""Study folders: claimed for one configuration, resumed after an interruption, cleaned on fresh.

References: an uninterrupted study into an empty folder (the resumed summary must equal it
exactly); files made here by hand for the cleaning cases.
"""

from dataclasses import replace
import errno
import json
import os
from pathlib import Path
import pickle
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
from test_folder_lock import child_env, holding, wait_until_held

from fjr_controller.trial import run_trial
from fjr_dlcc import cli, study
from fjr_dlcc.store import OutputFolderError, claim, session_folder
from fjr_sim import files
from fjr_sim.params_yaml import dump_yaml

REPO = Path(__file__).resolve().parent.parent
PAPER_YAML = REPO / 'config' / 'paper.yaml'


class StudyKilledError(Exception):
    """Stands for a kill in the middle of a study."""


def coarse(config):
    """Two methods on the path's first 2 s, a coarse search: a study of a few seconds."""
    return replace(config, path=replace(config.path, duration=2.0),
                   study=replace(config.study, methods=('rotor_fl', 'feedforward'),
                                 tolerance=0.1, payload_step=0.5, probe_steps=0))


@pytest.fixture(scope='module')
def uninterrupted(paper_config, tmp_path_factory):
    out = tmp_path_factory.mktemp('whole')
    return study.run_and_report(coarse(paper_config), out, show_progress=False)


def test_an_interrupted_study_resumes_to_the_same_summary(paper_config, uninterrupted, tmp_path):
    """Stop after 7 trials; the rerun runs only the missing ones and equals the whole run."""
    config = coarse(paper_config)
    ran = []

    def stops_after_seven(cfg, payload):
        if len(ran) == 7:
            raise StudyKilledError
        ran.append(payload)
        return run_trial(cfg, payload)

    with pytest.raises(StudyKilledError):
        study.run_and_report(config, tmp_path, runner=stops_after_seven, show_progress=False,
                             trials=study.store.NpzStore(tmp_path / 'trials'))
    assert len(list((tmp_path / 'trials').rglob('*.npz'))) == 7
    assert not (tmp_path / 'summary.json').exists()
    rerun = []

    def counting(cfg, payload):
        rerun.append(payload)
        return run_trial(cfg, payload)

    summary = study.run_and_report(config, tmp_path, runner=counting, show_progress=False,
                                   trials=study.store.NpzStore(tmp_path / 'trials'))
    assert summary == uninterrupted
    total = sum(len(c['search']['trials']) for c in summary['controllers'].values())
    assert len(rerun) == total - 7


def test_another_configuration_is_refused_and_fresh_starts_over(paper_config, uninterrupted,
                                                                tmp_path):
    """A folder of one configuration refuses another; --fresh removes fjr's outputs only."""
    config = coarse(paper_config)
    study.run_and_report(config, tmp_path, show_progress=False)
    other = replace(config, study=replace(config.study, methods=('rotor_fl',)))
    with pytest.raises(OutputFolderError, match=r"holds another study \(config\.study\.methods: "
                                                r"\['rotor_fl', 'feedforward'\] → "
                                                r"\['rotor_fl'\]; .*--fresh"):
        study.run_and_report(other, tmp_path, show_progress=False)
    (tmp_path / 'notes.txt').write_text('mine')
    summary = study.run_and_report(other, tmp_path, show_progress=False, fresh=True)
    assert list(summary['controllers']) == ['rotor_fl']
    assert not list(tmp_path.glob('feedforward_*.png'))
    assert not (tmp_path / 'trials' / 'feedforward').exists()
    assert (tmp_path / 'notes.txt').read_text() == 'mine'
    assert json.loads((tmp_path / 'summary.json').read_text()) == summary


def test_an_unwritable_folder_fails_before_any_trial(paper_config, tmp_path):
    """A folder under a regular file cannot be made: OutputFolderError naming it, no trial."""
    (tmp_path / 'file').write_text('')

    def no_trials(cfg, payload):
        raise AssertionError('a trial ran')

    with pytest.raises(OutputFolderError, match=r'output folder .*file/out is not writable'):
        study.run_and_report(coarse(paper_config), tmp_path / 'file' / 'out', runner=no_trials,
                             show_progress=False)


def dead_pid():
    """The pid of a process that has ended (not reused this soon: pids count up)."""
    child = subprocess.run([sys.executable, '-c', 'import os; print(os.getpid())'],
                           capture_output=True, text=True, check=True)
    return int(child.stdout)


def test_partial_files_of_writers_that_are_gone_are_cleared(paper_config, tmp_path):
    """`.name.partial-<pid>` of a dead writer go when the folder is claimed; a live one's stay.

    A live process that started after the file was last written did not write it (its pid was
    reused): that file goes too.
    """
    alive = subprocess.Popen([sys.executable, '-c', 'import sys; sys.stdin.read()'],
                             stdin=subprocess.PIPE)
    try:
        gone = dead_pid()
        (tmp_path / 'sub' / 'x').mkdir(parents=True)
        removed = [tmp_path / f'.summary.json.partial-{gone}',
                   tmp_path / 'sub' / 'x' / f'.001_0.5kg.npz.partial-{gone}',
                   tmp_path / f'.report.md.partial-{alive.pid}']  # an hour old: another pid's
        kept = [tmp_path / f'.draw.json.partial-{alive.pid}',  # being written
                tmp_path / '.hidden', tmp_path / f'x.partial-{gone}']  # not fjr's pattern
        for path in (*removed, *kept):
            path.write_text('{')
        hour_ago = time.time() - 3600.0
        os.utime(removed[2], (hour_ago, hour_ago))
        with claim(tmp_path, paper_config):
            pass
        assert sorted(p for p in tmp_path.rglob('*') if p.is_file()) == sorted(
            [*kept, tmp_path / 'study.yaml', tmp_path / 'study.lock'])
    finally:
        alive.communicate(timeout=30)
    assert files.remove_partials(tmp_path) == [kept[0]]  # its writer ended


def test_a_failed_write_leaves_the_old_file(tmp_path):
    """write_bytes_with: an exception while writing keeps the previous file and no partial."""
    path = tmp_path / 'summary.json'
    files.write_text(path, 'old')

    def fails(f):
        f.write(b'half')
        raise OSError('disk full')

    with pytest.raises(OSError, match='disk full'):
        files.write_bytes_with(path, fails)
    assert path.read_text() == 'old'
    assert [p.name for p in tmp_path.iterdir()] == ['summary.json']


def full_disk(*args, **kwargs):
    """Stands for a write to a full file system."""
    raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))


NO_SPACE = ('No space left on device; free space on its file system, or write elsewhere '
            '(another --out or --bags folder), then rerun the same command: what was finished '
            'is kept')


def test_a_full_disk_is_named_with_the_path_and_what_to_do(tmp_path, monkeypatch, paper_config):
    """Every write of files, NpzStore and DrawStore: WriteError naming the path (picklable)."""
    monkeypatch.setattr(np, 'savez_compressed', full_disk)
    path = tmp_path / 'trials' / 'link_fl' / '000_0.000000kg.npz'
    trial = run_trial(replace(paper_config, path=replace(paper_config.path, duration=0.01)),
                      0.0)
    record = study.TrialRecord(0, 0.0, 'search', trial, None)
    with pytest.raises(files.WriteError) as caught:
        study.store.NpzStore(tmp_path / 'trials').save(record)
    assert str(caught.value) == f'cannot write {path}: {NO_SPACE}'
    assert caught.value.errno == errno.ENOSPC
    again = pickle.loads(pickle.dumps(caught.value))  # as a Dask worker's error comes back
    assert (type(again), str(again), again.errno) == (files.WriteError, str(caught.value),
                                                      errno.ENOSPC)
    monkeypatch.setattr(Path, 'write_text', full_disk)
    draw = tmp_path / 'draws' / 'link_fl' / 'draw_0003.json'
    with pytest.raises(files.WriteError, match=f'^cannot write {draw}: No space left'):
        study.store.DrawStore(tmp_path / 'draws').save('link_fl', 3, {'dlcc_kg': 1.0})
    monkeypatch.setattr(Path, 'mkdir', full_disk)
    with pytest.raises(files.WriteError, match=f'^cannot write {tmp_path / "new"}: No space'):
        files.make_folder(tmp_path / 'new')
    assert not list(tmp_path.rglob('*.partial-*'))


def test_the_study_command_names_a_full_disk_and_exits(tmp_path, monkeypatch, capsys):
    """`python -m fjr_dlcc.study` prints the WriteError of its first trial file and exits 2."""
    monkeypatch.setattr(np, 'savez_compressed', full_disk)
    code = cli.main(['--config', str(PAPER_YAML), '--methods', 'link_fl', '--workers', '1',
                     '--no-progress', '--out', str(tmp_path)])
    assert code == 2
    trial = tmp_path / 'trials' / 'link_fl' / '000_0.000000kg.npz'
    assert capsys.readouterr().err == f'error: cannot write {trial}: {NO_SPACE}\n'


def test_a_second_study_into_a_running_studys_folder_is_refused(paper_config, uninterrupted,
                                                                tmp_path):
    """A second study, with and without --fresh, is refused at once, naming the first's pid.

    The first is a subprocess, paused (SIGSTOP) while it holds the lock; it then finishes
    intact. Reference: the same study into an empty folder in this process (`uninterrupted`).
    """
    out = tmp_path / 'out'
    config = tmp_path / 'coarse.yaml'
    config.write_text(dump_yaml({'/**': {'ros__parameters': coarse(paper_config).to_dict()}}))
    command = ['--config', str(config), '--workers', '1', '--no-progress', '--out', str(out)]
    first = subprocess.Popen([sys.executable, '-m', 'fjr_dlcc.study', *command], cwd=REPO,
                             env=child_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                             text=True)
    try:
        wait_until_held(out, first, timeout=120.0)
        first.send_signal(signal.SIGSTOP)  # it holds the folder for as long as the test needs
        try:
            kept = sorted(out.rglob('*'))
            for fresh in ([], ['--fresh']):
                start = time.monotonic()
                second = subprocess.run([sys.executable, '-m', 'fjr_dlcc.study', *command,
                                         *fresh], cwd=REPO, env=child_env(),
                                        capture_output=True, text=True, timeout=120)
                assert second.returncode == 2, second.stderr
                assert (f'error: {out} is in use by another study (pid {first.pid}, which '
                        f'holds {out / "study.lock"})') in second.stderr
                assert 'Traceback' not in second.stderr
                assert sorted(out.rglob('*')) == kept  # --fresh removed nothing
                print(f'refused{" with --fresh" if fresh else ""} in '
                      f'{time.monotonic() - start:.2f} s (the whole command)')
        finally:
            first.send_signal(signal.SIGCONT)
        _, stderr = first.communicate(timeout=300)
    finally:
        if first.poll() is None:
            first.kill()
            first.communicate()
    assert first.returncode == 0, stderr
    assert json.loads((out / 'summary.json').read_text()) == uninterrupted


def test_fresh_removes_nothing_when_a_study_runs_inside_the_folder(paper_config, tmp_path):
    """A study run into <out>/poles_-5 itself: --fresh of <out> is refused, naming it."""
    (tmp_path / 'summary.json').write_text('{}')
    inner = tmp_path / 'poles_-5'
    inner.mkdir()
    with holding(inner) as pid:
        with pytest.raises(OutputFolderError, match=f'{inner} is in use by another study '
                                                    rf'\(pid {pid},'):
            claim(tmp_path, paper_config, fresh=True, kind='pole sweep -5')
    assert sorted(p.name for p in tmp_path.iterdir()) == ['poles_-5', 'study.lock',
                                                          'summary.json']


def test_each_hardware_session_records_into_a_new_folder(tmp_path):
    """session_folder: named by the UTC time; a second one in the same second gets `_1`.

    Reference: the name written out for a fixed time (2026-12-17 14:00:00 UTC).
    """
    now = 1797516000.0
    first, second = session_folder(tmp_path, now), session_folder(tmp_path, now)
    assert first.name == 'session_2026_12_17-14_00_00' and second.name == first.name + '_1'
    assert first.is_dir() and second.is_dir()
    with pytest.raises(OutputFolderError, match='bags folder'):
        session_folder(tmp_path / 'missing' / 'deeper', now)
