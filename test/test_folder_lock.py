"""fjr_dlcc.folder_lock: one study at a time holds a folder, and a killed holder holds nothing.

References: other processes (children started here) holding or testing the lock, and the
kernel's release of an flock when its holder is killed with SIGKILL.
"""

from contextlib import contextmanager
import os
from pathlib import Path
import signal
import subprocess
import sys
import time

import pytest

from fjr_dlcc.folder_lock import LOCK_FILE, FolderInUseError, check_free, hold

REPO = Path(__file__).resolve().parent.parent
HOLD_S = 30.0  # bound on a child process taking the lock [s]
HOLDER = """
import sys
from fjr_dlcc.folder_lock import hold
lock = hold(sys.argv[1])
sys.stdin.read()  # until told to end
"""


def child_env():
    """The environment of a child process: this one, with the repository importable."""
    return dict(os.environ, PYTHONPATH=os.pathsep.join(
        p for p in (str(REPO), os.environ.get('PYTHONPATH')) if p))


def wait_until_held(folder, process, timeout=HOLD_S):
    """Until another process holds `folder`'s lock (polled; fails if `process` ends first)."""
    deadline = time.monotonic() + timeout
    while True:
        try:
            check_free(folder)
        except FolderInUseError:
            return
        assert process.poll() is None, f'the holder ended with code {process.returncode}'
        assert time.monotonic() < deadline, f'{folder} was not locked within {timeout} s'
        time.sleep(0.01)


@contextmanager
def holding(folder):
    """A child process holding `folder`'s lock for the block; yields its pid."""
    child = subprocess.Popen([sys.executable, '-c', HOLDER, str(folder)], env=child_env(),
                             stdin=subprocess.PIPE)
    try:
        wait_until_held(folder, child)
        yield child.pid
    finally:
        child.communicate(timeout=HOLD_S)


def test_a_held_folder_is_refused_with_the_holders_pid(tmp_path):
    with holding(tmp_path) as pid:
        with pytest.raises(FolderInUseError, match=rf'{tmp_path} is in use by another study '
                                                   rf'\(pid {pid}, which holds .*{LOCK_FILE}\)'):
            hold(tmp_path)
    with hold(tmp_path):  # the holder ended: free
        pass


def test_a_killed_holder_leaves_the_folder_free(tmp_path):
    """SIGKILL: no handler runs, the kernel releases the lock as the process ends."""
    child = subprocess.Popen([sys.executable, '-c', HOLDER, str(tmp_path)], env=child_env(),
                             stdin=subprocess.PIPE)
    try:
        wait_until_held(tmp_path, child)
    finally:
        child.send_signal(signal.SIGKILL)
        child.communicate(timeout=HOLD_S)
    assert child.returncode == -signal.SIGKILL
    check_free(tmp_path)
    with hold(tmp_path):
        pass


def test_holding_is_reentrant_in_a_process_and_released_with_its_last_hold(tmp_path):
    outer = hold(tmp_path)
    inner = hold(tmp_path)
    assert (tmp_path / LOCK_FILE).read_text() == f'{os.getpid()}\n'
    inner.release()
    inner.release()  # twice: harmless
    probe = subprocess.run(
        [sys.executable, '-c', 'import sys; from fjr_dlcc.folder_lock import check_free; '
                               'check_free(sys.argv[1])', str(tmp_path)],
        env=child_env(), capture_output=True, text=True, timeout=HOLD_S)
    assert probe.returncode == 1 and f'pid {os.getpid()}' in probe.stderr  # still held
    outer.release()
    assert (tmp_path / LOCK_FILE).read_text() == ''
    probe = subprocess.run(probe.args, env=child_env(), capture_output=True, timeout=HOLD_S)
    assert probe.returncode == 0, probe.stderr


def test_checking_creates_nothing(tmp_path):
    check_free(tmp_path)
    assert list(tmp_path.iterdir()) == []
