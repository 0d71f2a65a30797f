"""Real-time scheduling for the threads of a control loop on the wall clock (pure: no rclpy).

A real arm's loop (ros2_control's, or a driver's) runs under a real-time scheduling policy so
that ordinary processes cannot delay it; fjr's controller on a real arm and its emulated arm do
the same, when the system allows: `make_realtime()` moves the calling thread to SCHED_FIFO at
PRIORITY (needs CAP_SYS_NICE, e.g. root, or an rtprio limit) and shortens the interpreter's
switch interval, so that the thread waits less for the GIL; fjr_dlcc.launch_study starts such a
node's whole process so (an ordinary thread holding the GIL, preempted, would hold up the
loop). Where it is not allowed, it says why and the thread runs as before. A DutyCap keeps a
real-time thread from starving the machine when it cannot keep up.
"""

import os
import sys
import time

PRIORITY = 40  # under the kernel's own threads (50), over every ordinary process
SWITCH_S = 0.0005  # the GIL is handed on at least this often [s]


def make_realtime():
    """SCHED_FIFO for the calling thread; '' if done, else why not."""
    sys.setswitchinterval(SWITCH_S)
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(PRIORITY))
    except (PermissionError, OSError) as error:
        return f'SCHED_FIFO not allowed ({error.strerror or error}): the loop runs at the ' \
               'normal priority, and other processes can delay it'
    return ''


class DutyCap:
    """Keeps a real-time thread from taking a whole core: it yields once it was busy too long.

    A SCHED_FIFO thread that never blocks (a loop that cannot keep up: a machine too slow or too
    loaded for the rate) would starve every ordinary process on its core, the supervisor and
    the services of its own node included, until the kernel's real-time throttling (95 %).
    Each `worked(ns)` adds a stretch of work; once a window of at least `window_ns` has passed
    with more than `share` of it busy, the thread sleeps until its share is `share` again.
    """

    def __init__(self, share=0.8, window_ns=50_000_000, clock=time.monotonic_ns,
                 sleep=time.sleep):
        self.share, self.window_ns = share, window_ns
        self._clock, self._sleep = clock, sleep
        self._start, self._busy = clock(), 0
        self.yielded_ns = 0  # slept for the cap so far [ns]

    def worked(self, ns):
        """`ns` [ns] of work done; sleeps here if the window's share is spent."""
        self._busy += ns
        elapsed = self._clock() - self._start
        if elapsed < self.window_ns:
            return
        rest = round(self._busy / self.share) - elapsed
        if rest > 0:
            self._sleep(rest / 1e9)
            self.yielded_ns += rest
        self._start, self._busy = self._clock(), 0
