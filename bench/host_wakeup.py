"""How late this machine wakes a real-time thread: the floor under any control loop run here.

    python bench/host_wakeup.py                # 20 s
    python bench/host_wakeup.py --seconds 10 --json

One thread, no ROS, no other Python thread: it moves to SCHED_FIFO (fjr_sim.realtime, where
allowed), sleeps to absolute deadlines one period apart (clock_nanosleep with TIMER_ABSTIME on
CLOCK_MONOTONIC, through ctypes) and notes how late it woke each time. What remains is the
kernel's and, on a virtual machine, the host's: a controller's latency cannot be below it.
Prints p50, p99, p99.9 and max [ms] and the shares later than 0.5 ms and than one period.
"""

import argparse
import ctypes
import json
import os
from pathlib import Path
import sys
import time

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from fjr_sim.realtime import make_realtime

CLOCK_MONOTONIC, TIMER_ABSTIME = 1, 1  # <time.h> on Linux


class _Timespec(ctypes.Structure):
    _fields_ = [('tv_sec', ctypes.c_long), ('tv_nsec', ctypes.c_long)]


def wakeups(seconds, period_ns=1_000_000):
    """How late [ns] each of the wake-ups at `period_ns` over `seconds` came."""
    libc = ctypes.CDLL(None, use_errno=True)
    sleep = libc.clock_nanosleep
    deadline = time.monotonic_ns()
    late = np.empty(int(seconds * 1e9 / period_ns), dtype=np.int64)
    at = _Timespec()
    for k in range(len(late)):
        deadline += period_ns
        at.tv_sec, at.tv_nsec = divmod(deadline, 1_000_000_000)
        sleep(CLOCK_MONOTONIC, TIMER_ABSTIME, ctypes.byref(at), None)
        late[k] = time.monotonic_ns() - deadline
    return late


def figures(late, period_ns=1_000_000):
    """The wake-up figures of `late` [ns]: ms and shares."""
    ms = late / 1e6
    return {'wakeups': len(late), 'late_p50_ms': float(np.percentile(ms, 50)),
            'late_p99_ms': float(np.percentile(ms, 99)),
            'late_p999_ms': float(np.percentile(ms, 99.9)), 'late_max_ms': float(ms.max()),
            'over_0.5ms_share': float(np.mean(late > 500_000)),
            'over_period_share': float(np.mean(late > period_ns))}


def main(argv=None):
    """Print the wake-up figures (a table, or one JSON line)."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seconds', type=float, default=20.0, help='how long [s]')
    parser.add_argument('--json', action='store_true', help='one JSON line')
    args = parser.parse_args(argv)
    why_not = make_realtime()
    result = {'realtime': not why_not, **figures(wakeups(args.seconds))}
    if args.json:
        print(json.dumps(result))
    else:
        if why_not:
            print(why_not, file=sys.stderr)
        print(f'a SCHED_FIFO thread woken every 1 ms for {args.seconds:g} s (pid {os.getpid()})')
        for key, value in result.items():
            print(f'{key}: {value:.4g}' if isinstance(value, float) else f'{key}: {value}')
    return 0


if __name__ == '__main__':
    sys.exit(main())
