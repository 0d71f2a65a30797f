"""A thread that calls a function once per period of the monotonic clock (pure: no rclpy).

The emulated arm (fjr_sim.free_run) is stepped from it: a dedicated thread that sleeps until
each deadline costs a fraction of what a 1 kHz timer through an rclpy executor does, and what is
due is decided by FreeRun from the clock, so a late wake-up only makes a burst.
"""

import threading
import time

from fjr_sim.realtime import DutyCap

SPIN_NS = 150_000  # the last part of each wait spent spinning, not sleeping [ns]


class Ticker:
    """Calls `tick()` at `start_ns` + every multiple of `period_ns` (monotonic) until `stop()`.

    Ticking on the emulated arm's own period boundaries, it publishes each state as soon as it
    is due (not up to a period later).
    """

    def __init__(self, period_ns, tick, start_ns, name='ticker', on_start=None):
        self._period_ns, self._tick, self._name = period_ns, tick, name
        self._start_ns = start_ns
        self._on_start = on_start  # called first in the thread; true: it is real-time now
        self._cap = None  # a real-time thread's DutyCap (fjr_sim.realtime)
        self._stopping = threading.Event()
        self._thread = None

    def start(self):
        """Tick from now on."""
        self._stopping.clear()
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()

    def stop(self, join=True):
        """No more ticks (but the one under way); with `join`, returns once the thread is gone.

        Without `join` (the caller holds what a tick waits for), one more tick may run.
        """
        self._stopping.set()
        thread, self._thread = self._thread, None
        if join and thread is not None and thread is not threading.current_thread():
            thread.join()

    def _run(self):
        if self._on_start is not None and self._on_start():
            self._cap = DutyCap()
        now = time.monotonic_ns()
        deadline = now - (now - self._start_ns) % self._period_ns  # the last boundary
        while not self._stopping.is_set():
            deadline += self._period_ns
            wait = deadline - time.monotonic_ns()
            if wait > SPIN_NS:
                self._stopping.wait((wait - SPIN_NS) / 1e9)
            if wait > 0:
                while time.monotonic_ns() < deadline:  # spun: a wake-up is often that late
                    pass
            elif -wait > 100 * self._period_ns:  # far behind: catch up in one tick
                now = time.monotonic_ns()
                deadline = now - (now - self._start_ns) % self._period_ns
            if not self._stopping.is_set():
                began = time.monotonic_ns()
                self._tick()
                if self._cap is not None:
                    self._cap.worked(time.monotonic_ns() - began)
