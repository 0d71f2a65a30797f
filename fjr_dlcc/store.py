"""A study's output folder: claimed for one configuration, resumable, cleaned on `--fresh`.

    <out>/study.yaml                 the configuration the folder belongs to (a params file)
    <out>/summary.json, report.md, *.png, *.json, *.md   the study's results
    <out>/trials/<method>/<NNN>_<payload>kg.npz          each trial's samples (in process)
    <out>/draws/<method>/draw_<NNNN>.json                each finished robust draw

A rerun with the same configuration reuses every trial file and finished draw it finds and runs
only what is missing, so its summary is the uninterrupted run's; a different configuration is
refused unless `fresh`, which first removes the outputs fjr wrote there (and nothing else).
"""

import json
from pathlib import Path
import shutil
import tempfile

import numpy as np
import yaml

from fjr_sim import files

CONFIG_FILE = 'study.yaml'
TRIALS, DRAWS = 'trials', 'draws'
# What a study writes at the top of its folder; --fresh removes exactly these (and the folders).
OUTPUT_PATTERNS = ('summary.json', 'report.md', '*.png', 'sweep.json', 'sweep.md', 'poles_*',
                   'optimal_poles.json', 'optimal_poles.md', 'duration.json', 'duration.md')


class OutputFolderError(OSError):
    """An output folder cannot be written, or holds another configuration's study."""


def config_yaml(config):
    """The Config as a ROS 2 parameters file (floats exact)."""
    return yaml.safe_dump({'/**': {'ros__parameters': config.to_dict()}}, sort_keys=False)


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


def remove_outputs(folder):
    """Delete what a study wrote in `folder` (OUTPUT_PATTERNS, trials/, draws/, study.yaml)."""
    folder = Path(folder)
    for pattern in (*OUTPUT_PATTERNS, TRIALS, DRAWS, CONFIG_FILE):
        for path in folder.glob(pattern):
            if path.is_dir() and not path.is_symlink():
                shutil.rmtree(path)
            else:
                path.unlink()


def claim(folder, config, fresh=False, kind=''):
    """Make `folder` the output of `config`'s study before any trial runs.

    Raises OutputFolderError if it is not writable or belongs to another configuration or
    study `kind` (e.g. 'pole sweep -5,-10'), unless `fresh`: then the old outputs go first.
    Clears temporary files of interrupted writes.
    """
    folder = Path(folder)
    check_writable(folder)
    marker = folder / CONFIG_FILE
    text = config_yaml(config) + (f'# fjr study: {kind}\n' if kind else '')
    if fresh:
        remove_outputs(folder)
    elif marker.exists() and marker.read_text(encoding='utf-8') != text:
        raise OutputFolderError(
            f'{folder} holds the results of a study with another configuration ({marker}); '
            'choose another output folder, or pass --fresh to remove them and start over')
    files.remove_partials(folder)
    files.write_text(marker, text)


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
        path.parent.mkdir(parents=True, exist_ok=True)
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
        path.parent.mkdir(parents=True, exist_ok=True)
        files.write_text(path, json.dumps(entry, indent=1) + '\n')


def relative(path, folder):
    """`path` relative to `folder` when inside it, else as given."""
    try:
        return str(Path(path).resolve().relative_to(Path(folder).resolve()))
    except ValueError:
        return str(path)
