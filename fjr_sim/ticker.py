"""A thread that calls a function once per period of the monotonic clock (pure: no rclpy).

The emulated arm (fjr_sim.free_run) is stepped from it: a dedicated thread that sleeps until
each deadline costs a fraction of what a 1 kHz timer through an rclpy executor does, and what is
due is decided by FreeRun from the clock, so a late wake-up only makes a burst.
"""

import threading
import time


class Ticker:
    """Calls `tick()` at every multiple of `period_ns` from `start()` until `stop()`."""

    def __init__(self, period_ns, tick, name='ticker'):
        self._period_ns, self._tick, self._name = period_ns, tick, name
        self._stopping = threading.Event()
        self._thread = None

    def start(self):
        """Tick from now on."""
        self._stopping.clear()
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()

    def stop(self):
        """No more ticks; returns once the thread is gone (at once from inside a tick)."""
        self._stopping.set()
        thread, self._thread = self._thread, None
        if thread is not None and thread is not threading.current_thread():
            thread.join()

    def _run(self):
        deadline = time.monotonic_ns()
        while not self._stopping.is_set():
            deadline += self._period_ns
            wait = deadline - time.monotonic_ns()
            if wait > 0:
                self._stopping.wait(wait / 1e9)
            elif -wait > 100 * self._period_ns:  # far behind: catch up in one tick
                deadline = time.monotonic_ns()
            if not self._stopping.is_set():
                self._tick()
