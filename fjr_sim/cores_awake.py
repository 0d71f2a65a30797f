"""Keep this machine's cores from halting while a loop runs on the wall clock (pure: no rclpy).

A control loop over ROS is a chain of wake-ups across threads and processes: the driver's
publisher wakes the controller's DDS thread, which wakes the controller's loop, and back. A
thread woken on another core reaches it by an inter-processor interrupt; a core that halted
when it had nothing to run takes long to wake, and on a virtual machine the host must first run
the halted virtual CPU again. bench/hardware_timing.py measures it here (README, "On a real
arm"): with the cores kept awake, a lone real-time thread's wake-up p99 stayed at 0.03–0.08 ms
in every run, against up to 1 ms idle, and the controller's latency p99 was 0.9–1.4 ms
against 1.1–8.3 ms idle. Real-time set-ups keep their cores out of idle states for this (the
kernel's idle=poll, or PM QoS); CoresAwake does the like of both from user space, for as long
as it is held:

* PM QoS: /dev/cpu_dma_latency held open at 0 µs (no deep idle state; takes effect where the
  kernel has a cpuidle driver; writing it needs root);
* one process per core at SCHED_IDLE that spins: it runs only when nothing else wants that core,
  so it takes no other process's time, but the core never halts. Each ends with its parent
  (PR_SET_PDEATHSIG, and it checks its parent) and is stopped by pid on leaving.

It costs the machine its idle time (and power): it is for the run of a loop, never the default.
"""

import os
import struct
import subprocess
import sys

PM_QOS = '/dev/cpu_dma_latency'
# The spinner, one per core: it dies with its parent (prctl PR_SET_PDEATHSIG = 1, SIGKILL),
# keeps to its core, runs at SCHED_IDLE, and stops if it was orphaned before prctl took hold.
SPINNER = """
import ctypes, os, signal, sys
ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)
parent, core = int(sys.argv[1]), int(sys.argv[2])
os.sched_setaffinity(0, {core})
os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
while os.getppid() == parent:
    for _ in range(100_000):
        pass
"""


class CoresAwake:
    """A context that keeps every core this process may use awake (PM QoS and idle spinners).

    `notes` says, once entered, what was done and what the system did not allow.
    """

    def __init__(self):
        self.notes = []
        self._qos = None
        self._spinners = []

    def __enter__(self):
        try:
            self._qos = open(PM_QOS, 'wb', buffering=0)  # held until __exit__
            self._qos.write(struct.pack('i', 0))
            self.notes.append(f'{PM_QOS} held at 0 µs')
        except OSError as error:
            self._close_qos()
            self.notes.append(f'{PM_QOS} not held ({error.strerror or error})')
        cores = sorted(os.sched_getaffinity(0))
        self._spinners = [subprocess.Popen([sys.executable, '-c', SPINNER, str(os.getpid()),
                                            str(core)], stdin=subprocess.DEVNULL)
                          for core in cores]
        self.notes.append(f'{len(cores)} idle spinner(s) at SCHED_IDLE, one per core '
                          f'(pids {", ".join(str(p.pid) for p in self._spinners)})')
        return self

    def __exit__(self, *exc):
        for spinner in self._spinners:
            spinner.kill()
        for spinner in self._spinners:
            spinner.wait()
        self._spinners = []
        self._close_qos()
        return False

    @property
    def pids(self):
        """The spinners' pids while held."""
        return [p.pid for p in self._spinners]

    def _close_qos(self):
        if self._qos is not None:
            self._qos.close()  # the kernel drops the request with the file
            self._qos = None
