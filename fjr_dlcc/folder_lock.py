"""A study's exclusive hold on its folder: an flock on `<folder>/study.lock` for its whole run.

The kernel releases the lock when its process ends, however it ends, so a lock is never stale.
The holder writes its pid into the file, so that a study refused the folder can name it. The
file itself stays: removing a lock file that another process has open would let two studies
each hold a lock "on it". Holding is re-entrant within a process (the ROS supervisor may be
given the same folder for its recordings and its report). Pure: no rclpy.
"""

import fcntl
import os
from pathlib import Path
import time

from fjr_sim import files

LOCK_FILE = 'study.lock'
PID_WAIT_S = 1.0  # how long a refused study waits for the holder to have written its pid [s]
_held = {}  # resolved folder -> [file descriptor, holds] of the locks this process holds


class FolderInUseError(RuntimeError):
    """Another live process holds the folder's lock; the message names the folder and its pid."""


def _holder(path):
    """The pid written in lock file `path` by its holder, or None if none is written (yet)."""
    deadline = time.monotonic() + PID_WAIT_S
    while True:
        try:
            text = Path(path).read_text(encoding='ascii', errors='replace').strip()
        except OSError:
            text = ''
        if text.isdigit():
            return int(text)
        if time.monotonic() >= deadline:
            return None
        time.sleep(0.01)


def _in_use(folder, path):
    pid = _holder(path)
    return FolderInUseError(
        f'{folder} is in use by another study (pid {"unknown" if pid is None else pid}, which '
        f'holds {path}); wait for it to end, or choose another folder (--fresh never removes '
        'what a running study writes)')


def _lock(fd, kind, folder, path):
    """Take lock `kind` on `fd` at once; FolderInUseError if another holds it."""
    try:
        fcntl.flock(fd, kind | fcntl.LOCK_NB)
    except BlockingIOError:
        raise _in_use(folder, path) from None
    except OSError as error:  # a file system without locks
        raise files.write_error(error, path) from error


class FolderLock:
    """One hold of a folder's lock; `release` (or leaving a `with` block) lets it go."""

    def __init__(self, folder, key):
        self.folder = folder
        self._key = key

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        self.release()
        return False

    def release(self):
        """Let this hold go; the lock is released with the process's last hold."""
        if self._key is None:
            return
        entry = _held[self._key]
        entry[1] -= 1
        if entry[1] == 0:
            del _held[self._key]
            os.ftruncate(entry[0], 0)  # no pid of a process that no longer holds it
            os.close(entry[0])
        self._key = None


def hold(folder):
    """Take the lock of the existing `folder` at once; FolderInUseError if another has it."""
    folder = Path(folder)
    key = folder.resolve()
    if key in _held:
        _held[key][1] += 1
        return FolderLock(folder, key)
    path = folder / LOCK_FILE
    with files.writing(path):
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
    try:
        _lock(fd, fcntl.LOCK_EX, folder, path)
        with files.writing(path):
            os.ftruncate(fd, 0)
            os.pwrite(fd, f'{os.getpid()}\n'.encode(), 0)
    except (OSError, FolderInUseError):
        os.close(fd)
        raise
    _held[key] = [fd, 1]
    return FolderLock(folder, key)


def check_free(folder):
    """Raise FolderInUseError if another process holds `folder`'s lock; creates nothing."""
    folder = Path(folder)
    path = folder / LOCK_FILE
    if folder.resolve() in _held:
        return
    try:
        fd = os.open(path, os.O_RDONLY)
    except FileNotFoundError:
        return
    try:
        _lock(fd, fcntl.LOCK_SH, folder, path)
    finally:
        os.close(fd)  # also releases the shared lock just taken
