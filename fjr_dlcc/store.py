"""A study's output folder: claimed by fingerprint and lock, resumable, cleaned on `--fresh`.

    <out>/study.yaml                 the fingerprint of the study the folder belongs to
    <out>/study.lock                 locked (flock) by the study while it runs
    <out>/summary.json, report.md, *.png, *.json, *.md   the study's results
    <out>/trials/<method>/<NNN>_<payload>kg.npz          each trial's samples (in process)
    <out>/draws/<method>/draw_<NNNN>.json                each finished robust draw

A rerun with the same fingerprint (fjr_dlcc.fingerprint: configuration, robot.urdf's content,
fjr version, compiled functions) reuses every trial file and finished draw it finds and runs
only what is missing, so its summary is the uninterrupted run's; another fingerprint is refused
unless `fresh`, which first removes the outputs fjr wrote there (and nothing else). A folder
another study holds is refused, `fresh` or not.
"""

import json
from pathlib import Path
import shutil
import tempfile
import time

import numpy as np

from fjr_dlcc import fingerprint
from fjr_dlcc.folder_lock import LOCK_FILE, FolderInUseError, check_free, hold
from fjr_sim import files

TRIALS, DRAWS = 'trials', 'draws'
# What a study writes at the top of its folder; --fresh removes exactly these (and the folders).
OUTPUT_PATTERNS = ('summary.json', 'report.md', '*.png', 'sweep.json', 'sweep.md', 'poles_*',
                   'optimal_poles.json', 'optimal_poles.md', 'duration.json', 'duration.md',
                   'payload_diagram.json', 'payload_diagram.md')
# What only fjr writes: a folder holding one of these without study.yaml is an older fjr's.
FJR_OUTPUTS = ('summary.json', TRIALS, DRAWS)
START_OVER = ('rerun with --fresh (the dlcc node: fresh:=true) to remove them and start over, '
              'or choose another output folder')


class OutputFolderError(OSError):
    """An output folder cannot be written, is in use, or holds another study's results."""


def check_writable(folder, what='output folder'):
    """Create `folder` if needed and prove it writable with a probe file, or raise naming it."""
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix='.fjr-probe-'):
            pass
    except OSError as error:
        raise OutputFolderError(f'{what} {folder} is not writable: {error.strerror or error}'
                                ) from None


def session_folder(bags, now=None):
    """A new folder under `bags` for one invocation's recordings: `session_<UTC time>[_k]`.

    As `ros2 bag record` names each recording by its start time, a rerun never meets an earlier
    one's files; `_k` tells apart sessions that start within the same second.
    """
    stamp = time.strftime('%Y_%m_%d-%H_%M_%S', time.gmtime(now))
    for k in range(1000):
        folder = Path(bags) / (f'session_{stamp}' + (f'_{k}' if k else ''))
        try:
            folder.mkdir()
        except FileExistsError:
            continue
        except OSError as error:
            raise OutputFolderError(f'bags folder {bags}: cannot create {folder.name}: '
                                    f'{error.strerror or error}') from None
        return folder
    raise OutputFolderError(f'bags folder {bags}: 1000 sessions started within one second')


def remove_outputs(folder):
    """Delete what a study wrote in `folder` (OUTPUT_PATTERNS, trials/, draws/, study.yaml).

    Nothing is deleted if a folder among them is held by another study (a study run into
    `<folder>/poles_-5` itself): OutputFolderError names it.
    """
    folder = Path(folder)
    paths = [path for pattern in (*OUTPUT_PATTERNS, TRIALS, DRAWS, fingerprint.FILE)
             for path in folder.glob(pattern)]
    trees = [path for path in paths if path.is_dir() and not path.is_symlink()]
    try:
        for lock in (lock for tree in trees for lock in tree.rglob(LOCK_FILE)):
            check_free(lock.parent)
    except FolderInUseError as error:
        raise OutputFolderError(str(error)) from None
    for path in paths:
        if path in trees:
            shutil.rmtree(path)
        else:
            path.unlink()


def _refusal(folder, document):
    """Why `folder` cannot take the study of fingerprint `document`, '' if it can."""
    marker = folder / fingerprint.FILE
    why = fingerprint.mismatch(marker, document)
    if not why and not marker.exists() and any((folder / n).exists() for n in FJR_OUTPUTS):
        why = (f'holds study results but no {fingerprint.FILE} (written by an older fjr?), so '
               'they cannot be resumed')
    return why


def check_folder(folder, config, fresh=False):
    """Raise OutputFolderError unless `claim` would take `folder` for the study; creates nothing.

    What the ROS launcher checks of the report folder before it starts any node.
    """
    folder = Path(folder)
    if not folder.is_dir():
        return
    try:
        check_free(folder)
    except FolderInUseError as error:
        raise OutputFolderError(str(error)) from None
    why = '' if fresh else _refusal(folder, fingerprint.fingerprint(config))
    if why:
        raise OutputFolderError(f'{folder} {why}; {START_OVER}')


def claim(folder, config, fresh=False, kind=''):
    """Make `folder` the output of `config`'s study before any trial runs; returns its lock.

    The lock (fjr_dlcc.folder_lock) is held until released (a `with` block): the study's whole
    run. Raises OutputFolderError if the folder is not writable, another study holds it, or it
    belongs to another fingerprint or study `kind` (e.g. 'pole sweep -5,-10') unless `fresh`:
    then the old outputs go first. Clears temporary files of writers that are gone.
    """
    folder = Path(folder)
    check_writable(folder)
    try:
        lock = hold(folder)
    except FolderInUseError as error:
        raise OutputFolderError(str(error)) from None
    try:
        document = fingerprint.fingerprint(config, kind)
        if fresh:
            remove_outputs(folder)
        else:
            why = _refusal(folder, document)
            if why:
                raise OutputFolderError(f'{folder} {why}; {START_OVER}')
        files.remove_partials(folder)
        files.write_text(folder / fingerprint.FILE, fingerprint.document_text(document))
    except BaseException:
        lock.release()
        raise
    return lock


class NpzStore:
    """Each trial's true and measured states, commands and end reason as .npz under `root`.

    Robust draws keep no trial files (they would be thousands): they resume by whole draws.
    """

    def __init__(self, root):
        self.root = Path(root)

    def path(self, method, index, payload):
        """Where trial `index` of `method` at `payload` [kg] is kept."""
        return self.root / method / f'{index:03d}_{payload:.6f}kg.npz'

    def load(self, setup, method, index, payload, draw=None):
        """The Trial kept for this key, recomputed from its samples by `evaluate`; None if none."""
        from fjr_controller.trial import evaluate_samples

        path = self.path(method, index, payload)
        if draw is not None or not path.is_file():
            return None, ''
        with np.load(path) as data:
            if float(data['payload']) != payload:
                return None, ''
            trial = evaluate_samples(setup, data['state'], data['tau_cmd'], str(data['reason']),
                                     data['measured'])
        return trial, str(path)

    def save(self, record):
        """Keep a nominal trial's samples (atomically); returns the path, '' for robust draws."""
        if record.draw is not None:
            return ''
        path = self.path(record.trial.method, record.index, record.payload)
        files.make_folder(path.parent)
        t = record.trial
        files.write_bytes_with(path, lambda f: np.savez_compressed(
            f, state=t.state, measured=t.measured, tau_cmd=t.tau_cmd, payload=record.payload,
            reason=t.reason))
        return str(path)


class DrawStore:
    """Finished robust draws as JSON under `root`/<method>/draw_<NNNN>.json."""

    def __init__(self, root):
        self.root = Path(root)

    def path(self, method, draw):
        """Where draw `draw` of `method` is kept."""
        return self.root / method / f'draw_{draw:04d}.json'

    def load(self, method, draw):
        """The kept draw entry, or None."""
        path = self.path(method, draw)
        if not path.is_file():
            return None
        return json.loads(path.read_text(encoding='utf-8'))

    def save(self, method, draw, entry):
        """Keep a finished draw's entry (atomically)."""
        path = self.path(method, draw)
        files.make_folder(path.parent)
        files.write_text(path, json.dumps(entry, indent=1) + '\n')


def relative(path, folder):
    """`path` relative to `folder` when inside it, else as given."""
    try:
        return str(Path(path).resolve().relative_to(Path(folder).resolve()))
    except ValueError:
        return str(path)
