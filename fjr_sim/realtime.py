"""Real-time scheduling for the threads of a control loop on the wall clock (pure: no rclpy).

A real arm's loop (ros2_control's, or a driver's) runs under a real-time scheduling policy so
that ordinary processes cannot delay it; fjr's controller on a real arm and its emulated arm do
the same, when the system allows: `make_realtime()` moves the calling thread to SCHED_FIFO at
PRIORITY (needs CAP_SYS_NICE, e.g. root, or an rtprio limit) and shortens the interpreter's
switch interval, so that the thread waits less for the GIL. Where it is not allowed, it says
why and the thread runs as before.
"""

import os
import sys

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
