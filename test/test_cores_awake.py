"""CoresAwake (fjr_sim.cores_awake): idle spinners, one per core, that never outlive their owner.

References: the kernel's own view of each spinner (its scheduling policy, its affinity, whether
its pid still runs: /proc) and of the PM QoS request (reading /dev/cpu_dma_latency gives the
value in force).
"""

import os
from pathlib import Path
import signal
import struct
import subprocess
import sys
import time

import pytest

from fjr_sim.cores_awake import PM_QOS, CoresAwake

REPO = Path(__file__).resolve().parent.parent


def running(pid):
    """Whether `pid` runs (a zombie, dead but not reaped, does not)."""
    try:
        state = Path(f'/proc/{pid}/stat').read_text().rpartition(')')[2].split()[0]
    except FileNotFoundError:
        return False
    return state != 'Z'


def gone_within(pids, seconds):
    """Whether none of `pids` runs any more within `seconds` [s] (polled every 10 ms)."""
    deadline = time.monotonic() + seconds
    while any(running(p) for p in pids):
        if time.monotonic() > deadline:
            return False
        time.sleep(0.01)
    return True


def test_one_idle_spinner_per_core_while_held_none_after():
    """Each of this process's cores gets one spinner, at SCHED_IDLE, stopped on leaving."""
    cores = sorted(os.sched_getaffinity(0))
    with CoresAwake() as awake:
        pids = awake.pids
        assert len(pids) == len(cores)
        for pid in pids:  # it keeps to its core, then takes SCHED_IDLE, as it starts
            deadline = time.monotonic() + 10.0
            while os.sched_getscheduler(pid) != os.SCHED_IDLE and time.monotonic() < deadline:
                time.sleep(0.01)
            assert os.sched_getscheduler(pid) == os.SCHED_IDLE
            assert len(os.sched_getaffinity(pid)) == 1
        assert sorted(min(os.sched_getaffinity(p)) for p in pids) == cores
        assert any('idle spinner' in note for note in awake.notes)
    assert not any(running(p) for p in pids) and awake.pids == []


def test_the_spinners_end_with_their_owner_killed():
    """SIGKILL leaves no __exit__ to run: the spinners still end (PR_SET_PDEATHSIG), within 30 s.

    A killed process ends only once it is scheduled, and a SCHED_IDLE one runs only when nothing
    else wants its core: with both cores busy (the suite beside two busy loops) it took more
    than 5 s once.
    """
    owner = subprocess.Popen(
        [sys.executable, '-c', 'import sys, time\nfrom fjr_sim.cores_awake import CoresAwake\n'
         'with CoresAwake() as a:\n    print(*a.pids, flush=True)\n    time.sleep(60)'],
        stdout=subprocess.PIPE, text=True, cwd=REPO)
    try:
        pids = [int(p) for p in owner.stdout.readline().split()]
        assert pids and all(running(p) for p in pids)
    finally:
        owner.send_signal(signal.SIGKILL)
        owner.wait()
    assert gone_within(pids, 30.0)


def _latency_in_force():
    with open(PM_QOS, 'rb') as f:
        return struct.unpack('i', f.read(4))[0]


def test_pm_qos_is_held_at_zero_and_released():
    """The latency in force is 0 µs while held and what it was after (where it may be set)."""
    try:
        before = _latency_in_force()
        open(PM_QOS, 'wb').close()
    except OSError as error:
        pytest.skip(f'{PM_QOS} cannot be used here ({error.strerror})')
    if before == 0:
        pytest.skip(f'another process holds {PM_QOS} at 0 already')
    with CoresAwake() as awake:
        assert _latency_in_force() == 0
        assert f'{PM_QOS} held at 0 µs' in awake.notes
    assert _latency_in_force() == before
