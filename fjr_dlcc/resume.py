"""The recordings folder of a study over ROS: checked before any work, resumed trial by trial.

`<bags>/<study.name>/study.yaml` holds the study's fingerprint (fjr_dlcc.fingerprint: its
configuration, robot.urdf's content, the fjr version and the compiled functions' keys), and
the supervisor holds the folder's lock (fjr_dlcc.folder_lock) for the whole study. A rerun with
the same fingerprint reuses each complete trial recording (outcome `pass` or `fail`): its Trial
is rebuilt from the recorded states and commands by `evaluate_recorded`, the function that
builds a live trial from what the supervisor captured, so the verdict is recomputed
identically. Another fingerprint is refused, naming what differs; `fresh` starts over. A folder
another study holds is refused, `fresh` or not. Pure: no rclpy (the supervisor node,
fjr_dlcc.node, and the launcher use it).
"""

import math
from pathlib import Path
import re
import shutil
import tempfile
from typing import NamedTuple

from rosbags.rosbag2 import Reader
import yaml

from fjr_controller.trial import evaluate_samples
from fjr_dlcc import fingerprint
from fjr_dlcc.folder_lock import FolderInUseError, check_free, hold
from fjr_dlcc.recorder import ERROR_KEY, remove_partial_recordings
from fjr_ros.cdr import decode_command, decode_joint_state
from fjr_sim import files
from fjr_sim.state import joint_indices, state_from_joints
from fjr_sim.topics import COMMAND_TOPIC, STATE_TOPIC, TRUE_STATE_TOPIC

OUTCOMES = ('pass', 'fail')  # custom_data['outcome'] of a trial that has a verdict
TRIAL_FOLDER = re.compile(r'^[a-z_]+(_d\d{4,})?_\d{3,}_\d+\.\d{6}kg$')
START_OVER = ('rerun with --fresh (launcher) or fresh:=true (dlcc node) to start over, or '
              'choose another bags folder')


class StudyFolderError(ValueError):
    """The recordings folder cannot take this study (the message names the path and why)."""


def trial_folder_name(method, index, payload, draw=None):
    """`<method>_<NNN>_<payload>kg` (robust draw D: `<method>_dDDDD_<NNN>_<payload>kg`)."""
    drawn = '' if draw is None else f'_d{draw:04d}'
    return f'{method}{drawn}_{index:03d}_{payload:.6f}kg'


def _writable(folder):
    """Raise StudyFolderError unless a file can be created in the existing `folder`."""
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as error:
        raise StudyFolderError(
            f'bags folder {folder} is not writable: {error.strerror or error}') from None


def _study_folder(root, config):
    """`<root>/<study>` once its parent exists, the paths are folders and writable."""
    root = Path(root)
    folder = root / config.study.name
    if not root.parent.is_dir():
        raise StudyFolderError(f'bags folder {root}: its parent {root.parent} does not exist '
                               'or is not a folder')
    for path in (root, folder):
        if path.exists() and not path.is_dir():
            raise StudyFolderError(f'bags folder {path} is not a folder')
    _writable(next(p for p in (folder, root, root.parent) if p.is_dir()))
    return folder


def _check_fingerprint(folder, document):
    """Raise StudyFolderError unless the existing `folder` can resume the study of `document`."""
    study_file = folder / fingerprint.FILE
    why = fingerprint.mismatch(study_file, document)
    if not why and not study_file.exists() and any(
            TRIAL_FOLDER.match(p.name) for p in folder.iterdir()):
        why = (f'holds trial recordings but no {fingerprint.FILE} (recorded by an older fjr?), '
               'so they cannot be resumed')
    if why:
        raise StudyFolderError(f'{folder} {why}; {START_OVER}')


def check_study_folder(root, config, fresh=False):
    """Raise StudyFolderError unless `<root>/<study>` can take this study; creates nothing.

    The parent of `root` must exist, `root` and the study folder be folders if they exist, the
    deepest existing of them writable, no other study hold the folder, and (unless `fresh`) its
    study.yaml hold this study's fingerprint. Returns the study folder.
    """
    folder = _study_folder(root, config)
    if not folder.is_dir():
        return folder
    try:
        check_free(folder)
    except FolderInUseError as error:
        raise StudyFolderError(str(error)) from None
    if not fresh:
        _check_fingerprint(folder, fingerprint.fingerprint(config))
    return folder


def prepare_study_folder(root, config, fresh=False):
    """Check, create and lock `<root>/<study>`, write its study.yaml; (folder, removed, lock).

    The lock (fjr_dlcc.folder_lock.FolderLock) is held until released: the supervisor holds it
    for the whole study. `fresh` first removes the study's trial recordings and study.yaml
    (nothing else). Removed are also the temporary folders of recordings whose writer is gone
    (BagWriter's pattern).
    """
    folder = _study_folder(root, config)
    files.make_folder(folder)
    try:
        lock = hold(folder)
    except FolderInUseError as error:
        raise StudyFolderError(str(error)) from None
    try:
        document = fingerprint.fingerprint(config)
        removed = []
        if fresh:
            for path in sorted(folder.iterdir()):
                if path.is_dir() and TRIAL_FOLDER.match(path.name):
                    shutil.rmtree(path)
                    removed.append(path)
            (folder / fingerprint.FILE).unlink(missing_ok=True)
        else:
            _check_fingerprint(folder, document)
        removed += remove_partial_recordings(folder)
        files.write_text(folder / fingerprint.FILE, fingerprint.document_text(document))
    except BaseException:
        lock.release()
        raise
    return folder, removed, lock


def _decoded_states(states, joints):
    indices = None
    xs = []
    for raw in states:
        _, names, position, velocity, _ = decode_joint_state(raw)
        indices = indices or joint_indices(names, joints)
        xs.append(state_from_joints(indices, position, velocity))
    return xs


def evaluate_recorded(setup, states, commands, reason, true_states):
    """The Trial of a trial's serialized JointStates and Float64MultiArray commands.

    `states` are what the controller saw (/joint_states), `true_states` the plant's true ones
    (with exact sensing: the same messages, or none recorded); `commands` are those the plant
    applied, in order; samples past them get NaN (a trial that ended early has no command at
    its last state, as in the pure loop).
    """
    exact = setup.config.sensing.exact
    joints = setup.chain.joints
    truth = _decoded_states(states if exact else true_states, joints)
    seen = None if exact else _decoded_states(states, joints)
    taus = [decode_command(raw)[1] for raw in commands]
    taus += [(math.nan,) * len(joints)] * (len(truth) - len(taus))
    return evaluate_samples(setup, truth, taus, reason, seen)


def recorded_trial(path, method, index, payload, draw=None):
    """(states, commands, reason, true states) in `path` if it is a complete trial with a verdict.

    None if `path` is not a recording of trial `index` of `method` (robust draw `draw`) at
    `payload` [kg] with the outcome pass or fail (e.g. a trial recorded as interfered, or one
    whose writer failed).
    """
    metadata = Path(path) / 'metadata.yaml'
    if not metadata.is_file():
        return None
    info = yaml.safe_load(metadata.read_text(encoding='utf-8'))['rosbag2_bagfile_information']
    custom = info.get('custom_data') or {}
    if (custom.get('outcome') not in OUTCOMES or ERROR_KEY in custom
            or custom.get('method') != method or custom.get('trial_index') != str(index)
            or custom.get('payload_kg') != repr(payload)
            or custom.get('draw', '') != ('' if draw is None else str(draw))):
        return None
    messages = {STATE_TOPIC: [], COMMAND_TOPIC: [], TRUE_STATE_TOPIC: []}
    with Reader(path) as reader:
        wanted = [c for c in reader.connections if c.topic in messages]
        for connection, _, raw in reader.messages(connections=wanted):
            messages[connection.topic].append(raw)
    return (messages[STATE_TOPIC], messages[COMMAND_TOPIC], custom.get('reason', ''),
            messages[TRUE_STATE_TOPIC])


class TrialKey(NamedTuple):
    """Which trial of a study: trial `index` of `method`'s search (of robust draw `draw`)."""

    method: str
    index: int
    payload: float  # [kg]
    draw: int = None


class RecordedTrials:
    """A study folder's recordings as fjr_dlcc.study's `trials` keeper.

    `load` gives back the Trial of a complete recording (rebuilt by `evaluate_recorded`) and
    notes which trial is asked for next (`current`); a folder there that holds no verdict (an
    interfered trial, a failed write) is removed, after `on_stale(path)`. `save` has
    `record(record, path)` write a new trial's recording.
    """

    def __init__(self, folder, record, on_stale):
        self.folder = Path(folder)
        self.current = None
        self.reused = 0
        self._record = record
        self._on_stale = on_stale

    def path(self, key):
        """Where the recording of trial `key` goes."""
        return self.folder / trial_folder_name(key.method, key.index, key.payload, key.draw)

    def load(self, setup, method, index, payload, draw=None):
        """(Trial, path) of this trial's complete recording, or (None, '')."""
        self.current = TrialKey(method, index, payload, draw)
        path = self.path(self.current)
        if not path.exists():
            return None, ''
        found = recorded_trial(path, method, index, payload, draw)
        if found is None:
            self._on_stale(path)
            shutil.rmtree(path)
            return None, ''
        self.reused += 1
        return evaluate_recorded(setup, *found), str(path)

    def save(self, record):
        """Write the recording of the trial just run; returns its path."""
        path = self.path(TrialKey(record.trial.method, record.index, record.payload,
                                  record.draw))
        self._record(record, path)
        return str(path)
