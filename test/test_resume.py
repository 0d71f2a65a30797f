"""fjr_dlcc.resume: the study's recordings folder is checked before any work and resumed exactly.

References: a trial of the pure loop (fjr_controller.trial.simulate) written as the supervisor
records it (the recorder's CDR encoders) must come back from the bag as the same Trial, bit for
bit, as fjr_controller.trial.run_trial gives it; the folder checks against folders made here.
"""

from dataclasses import replace
import os

import numpy as np
import pytest
from test_folder_lock import holding
import yaml

from fjr_controller.trial import run_trial, setup_trial, simulate
from fjr_dlcc import fingerprint
from fjr_dlcc.folder_lock import LOCK_FILE
from fjr_dlcc.recorder import BagWriter, partial_directory
from fjr_dlcc.resume import (
    StudyFolderError,
    check_study_folder,
    evaluate_recorded,
    prepare_study_folder,
    recorded_trial,
    trial_folder_name,
)
from fjr_ros.cdr import encode_float64_multi_array, encode_joint_state
from fjr_sim.params import PlantError, Sensing
from fjr_sim.state import joint_state_names
from fjr_sim.topics import COMMAND_TOPIC, STATE_TOPIC, TRUE_STATE_TOPIC

TAG = '/controller#0123abcd'


@pytest.fixture(scope='module')
def short_config(paper_config):
    """The paper's robot on a 0.2 s path (200 steps), one method."""
    return replace(paper_config, path=replace(paper_config.path, duration=0.2),
                   study=replace(paper_config.study, name='resume', methods=('link_fl',)))


JOINT_NAMES = joint_state_names(('joint1', 'joint2'))  # config/paper.yaml's arm


def write_trial(path, setup, index, outcome='pass', extra=None):
    """The pure loop's trial recorded in `path` as the supervisor does (states, commands)."""
    states, commands, reason, measured = simulate(setup)
    custom = {'method': setup.config.controller.method, 'trial_index': str(index),
              'payload_kg': repr(setup.payload), 'outcome': outcome, 'reason': reason,
              **(extra or {})}
    period = setup.period_ns
    # As the supervisor records: the true state only when the sensing is not exact.
    topics = [(STATE_TOPIC, measured)] + (
        [] if setup.config.sensing.exact else [(TRUE_STATE_TOPIC, states)])
    with BagWriter(path, custom) as bag:
        for topic, _ in topics:
            bag.add_topic(topic, 'sensor_msgs/msg/JointState')
        bag.add_topic(COMMAND_TOPIC, 'std_msgs/msg/Float64MultiArray')
        for topic, xs in topics:
            for k, x in enumerate(xs):
                bag.write(topic, encode_joint_state(
                    k * period, JOINT_NAMES, x[:4], x[4:], (0.0,) * 4), k * period)
        for k, tau in enumerate(commands[:len(states) - 1 if reason else len(states)]):
            bag.write(COMMAND_TOPIC, encode_float64_multi_array(tau.tolist(), [(TAG, 2, 2)]),
                      k * period)
    return path


def trials_equal(a, b):
    """Two Trials with identical arrays (NaN equal to NaN) and fields."""
    for name in ('t', 'state', 'tau_cmd', 'tau', 'tip', 'tip_d', 'tip_error',
                 'joint_utilization'):
        assert np.array_equal(getattr(a, name), getattr(b, name), equal_nan=True), name
    assert (a.method, a.payload, a.gains, a.reason, a.complete) == (
        b.method, b.payload, b.gains, b.reason, b.complete)
    return True


@pytest.mark.parametrize('payload', [0.5, 3.0])
def test_a_recorded_trial_comes_back_as_the_same_trial(tmp_path, short_config, payload):
    """Reference run_trial: states, commands and every derived array identical.

    At 3 kg the runaway limit is lowered below the rotor speeds of the path's second half
    (0.002 rad/s at t = 0.1 s), so that the trial diverges and ends early, commands NaN-padded.
    """
    config = short_config if payload < 1 else replace(
        short_config, plant=replace(short_config.plant, runaway_speed=0.002))
    setup = setup_trial(config, payload)
    path = write_trial(tmp_path / trial_folder_name('link_fl', 2, payload), setup, 2)
    found = recorded_trial(path, 'link_fl', 2, payload)
    assert found is not None
    rebuilt = evaluate_recorded(setup, *found)
    reference = run_trial(config, payload)
    assert trials_equal(rebuilt, reference)
    assert bool(reference.reason) == (payload > 1)


def test_a_noisy_trial_of_a_draw_comes_back_with_what_the_controller_saw(tmp_path,
                                                                         short_config):
    """A draw's trial (model error, noise, delay): true and measured states both come back.

    Reference run_trial of the same config; the recording of another draw is not this one.
    """
    config = replace(short_config, plant_error=PlantError(K=0.05, Jr=-0.03),
                     sensing=Sensing(delay_steps=1, position_noise=1e-6, velocity_noise=1e-5,
                                     seed=8))
    setup = setup_trial(config, 0.5)
    path = write_trial(tmp_path / trial_folder_name('link_fl', 1, 0.5, draw=3), setup, 1,
                       extra={'draw': '3'})
    assert path.name == 'link_fl_d0003_001_0.500000kg'
    assert recorded_trial(path, 'link_fl', 1, 0.5) is None
    assert recorded_trial(path, 'link_fl', 1, 0.5, draw=4) is None
    rebuilt = evaluate_recorded(setup, *recorded_trial(path, 'link_fl', 1, 0.5, draw=3))
    reference = run_trial(config, 0.5)
    assert trials_equal(rebuilt, reference)
    assert np.array_equal(rebuilt.measured, reference.measured)
    assert not np.array_equal(rebuilt.measured, rebuilt.state)


def test_a_recording_without_a_verdict_or_of_another_trial_is_not_reused(tmp_path,
                                                                         short_config):
    setup = setup_trial(short_config, 1.0)
    interfered = write_trial(tmp_path / 'a', setup, 0, outcome='interfered')
    failed = write_trial(tmp_path / 'b', setup, 0, extra={'recording_error': 'OSError: full'})
    good = write_trial(tmp_path / 'c', setup, 0)
    assert recorded_trial(interfered, 'link_fl', 0, 1.0) is None
    assert recorded_trial(failed, 'link_fl', 0, 1.0) is None
    assert recorded_trial(good, 'link_fl', 1, 1.0) is None  # another index
    assert recorded_trial(good, 'link_fl', 0, 1.0 + 1e-9) is None  # another payload
    assert recorded_trial(good, 'rotor_fl', 0, 1.0) is None
    assert recorded_trial(tmp_path / 'missing', 'link_fl', 0, 1.0) is None
    assert recorded_trial(good, 'link_fl', 0, 1.0) is not None


def test_study_yaml_holds_the_fingerprint_and_another_study_is_refused(tmp_path, short_config):
    """Reference: fjr_dlcc.fingerprint's document of the config; a changed mass is named."""
    folder, removed, lock = prepare_study_folder(tmp_path / 'bags', short_config)
    with lock:
        assert folder == tmp_path / 'bags' / 'resume' and removed == []
        document = fingerprint.read(folder / fingerprint.FILE)
        assert fingerprint.decisive(document) == fingerprint.decisive(
            fingerprint.fingerprint(short_config))
    folder, _, lock = prepare_study_folder(tmp_path / 'bags', short_config)  # the same: ok
    lock.release()
    changed = replace(short_config, robot=replace(short_config.robot, m1=2.0))
    with pytest.raises(StudyFolderError, match=r'holds another study \(config\.robot\.m1: '
                                               r'1\.0 → 2\.0; .*--fresh'):
        check_study_folder(tmp_path / 'bags', changed)
    with pytest.raises(StudyFolderError, match=r'holds another study \(config\.robot\.m1'):
        prepare_study_folder(tmp_path / 'bags', changed)
    assert check_study_folder(tmp_path / 'bags', changed, fresh=True) == folder


def test_fresh_removes_the_studys_recordings_only(tmp_path, short_config):
    folder, _, lock = prepare_study_folder(tmp_path / 'bags', short_config)
    lock.release()
    trial = write_trial(folder / trial_folder_name('link_fl', 0, 0.0),
                        setup_trial(short_config, 0.0), 0)
    partial = partial_directory(folder / 'link_fl_001_1.000000kg', pid=2**22 + 1)  # no such pid
    partial.mkdir()
    (folder / 'notes.txt').write_text('mine')
    (folder / 'plots').mkdir()
    changed = replace(short_config, robot=replace(short_config.robot, m1=2.0))
    folder, removed, lock = prepare_study_folder(tmp_path / 'bags', changed, fresh=True)
    lock.release()
    assert removed == [trial, partial]
    assert sorted(p.name for p in folder.iterdir()) == [
        'notes.txt', 'plots', LOCK_FILE, fingerprint.FILE]
    assert fingerprint.decisive(fingerprint.read(folder / fingerprint.FILE)) == (
        fingerprint.decisive(fingerprint.fingerprint(changed)))


def test_recordings_without_study_yaml_are_not_resumed(tmp_path, short_config):
    folder = tmp_path / 'bags' / 'resume'
    write_trial(folder / trial_folder_name('link_fl', 0, 0.0), setup_trial(short_config, 0.0), 0)
    with pytest.raises(StudyFolderError, match=f'{folder} holds trial recordings but no '
                                               'study.yaml'):
        check_study_folder(tmp_path / 'bags', short_config)


def test_a_study_yaml_of_an_older_fjr_is_not_resumed(tmp_path, short_config):
    """The format before fingerprints (fjr_version, study, config): refused, --fresh named."""
    folder = tmp_path / 'bags' / 'resume'
    folder.mkdir(parents=True)
    (folder / fingerprint.FILE).write_text(yaml.safe_dump(
        {'fjr_version': '0.2.0', 'study': 'resume', 'config': short_config.to_dict()}))
    with pytest.raises(StudyFolderError, match=f'{folder} cannot be resumed: .*study.yaml holds '
                                               'no fingerprint of this fjr .*--fresh'):
        check_study_folder(tmp_path / 'bags', short_config)
    folder, _, lock = prepare_study_folder(tmp_path / 'bags', short_config, fresh=True)
    lock.release()
    assert fingerprint.read(folder / fingerprint.FILE) is not None


def test_a_folder_another_study_holds_is_refused_fresh_or_not(tmp_path, short_config):
    """A lock held by another process (a child here): refused at once, its pid named."""
    folder, _, lock = prepare_study_folder(tmp_path / 'bags', short_config)
    lock.release()
    with holding(folder) as pid:
        for fresh in (False, True):
            for check in (check_study_folder, prepare_study_folder):
                with pytest.raises(StudyFolderError, match=f'{folder} is in use by another '
                                                           rf'study \(pid {pid},'):
                    check(tmp_path / 'bags', short_config, fresh)
        assert fingerprint.read(folder / fingerprint.FILE) is not None  # nothing removed


def test_bad_bags_folders_are_refused_before_anything_is_created(tmp_path, short_config):
    with pytest.raises(StudyFolderError, match=f'bags folder {tmp_path}/missing/bags: its parent '
                                               f'{tmp_path}/missing does not exist'):
        check_study_folder(tmp_path / 'missing' / 'bags', short_config)
    (tmp_path / 'file').write_text('')
    with pytest.raises(StudyFolderError, match=f'bags folder {tmp_path}/file is not a folder'):
        check_study_folder(tmp_path / 'file', short_config)
    if os.geteuid() == 0:
        unwritable = tmp_path.root + 'sys'  # sysfs takes no files, not even from root
    else:
        unwritable = tmp_path / 'read_only'
        unwritable.mkdir()
        unwritable.chmod(0o555)
    with pytest.raises(StudyFolderError, match=f'bags folder {unwritable} is not writable'):
        check_study_folder(os.path.join(unwritable, 'bags'), short_config)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ['file', *(['read_only'] if os.geteuid() else [])])
