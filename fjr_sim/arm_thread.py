"""The emulated arm's thread: each state computed ahead, sent at its due time (pure: no rclpy).

The node (fjr_sim.node, mode free) gives it what a driver's loop does, as two calls made under
the node's lock: `next_states()`, the states to send next as (due_ns, CDR bytes, item), the one
due next computed ahead of its time (a burst if the thread fell behind; none once the arm has
stopped), and `sent(item, Sent)` for each that went out, called once the state after it is
queued, so that what it does (the node publishes the tip's marker and /tf) is not in the way
of the next. A TimedSender (fjr_sim.timed_sender) sends them at their due times from C, so
the work in Python here delays a state only when it takes more than a period. A real-time
thread is capped (fjr_sim.realtime.DutyCap).
"""

from collections import deque
import threading
import time

from fjr_sim.realtime import DutyCap

WAIT_NS = 100_000_000  # the longest wait for a state to go out before looking again [ns]


class ArmThread:
    """Sends the states of `next_states` with `sender` until `stop()` or none come."""

    def __init__(self, sender, lock, next_states, sent, on_start=None, name='plant-arm'):
        self._sender, self._lock, self._name = sender, lock, name
        self._next_states, self._sent = next_states, sent
        self._on_start = on_start  # called first in the thread; true: it is real-time now
        self._stopping = threading.Event()
        self._thread = None

    def start(self):
        """Send from now on."""
        self._thread = threading.Thread(target=self._run, name=self._name, daemon=True)
        self._thread.start()

    def stop(self, join=True):
        """Nothing more goes out from now on; with `join`, returns once the thread is gone.

        Without `join` (the caller may hold the lock), the thread ends by itself.
        """
        self._stopping.set()
        self._sender.stop()
        thread, self._thread = self._thread, None
        if join and thread is not None and thread is not threading.current_thread():
            thread.join()

    def _run(self):
        cap = DutyCap() if self._on_start is not None and self._on_start() else None
        waiting, offered = deque(), deque()  # (due, data, item) not offered; items offered
        done = None  # (item, Sent) of the last one that went out
        try:
            while True:
                began = time.monotonic_ns()
                with self._lock:
                    if self._stopping.is_set():
                        return
                    if not waiting and not offered:
                        waiting.extend(self._next_states())
                    while waiting and self._sender.offer(*waiting[0][:2]):
                        offered.append(waiting.popleft()[2])
                    if done is not None:  # once the next one is on its way
                        self._sent(*done)
                        done = None
                if not offered:
                    return  # the arm stopped
                if cap is not None:
                    cap.worked(time.monotonic_ns() - began)
                out = self._sender.wait_sent(WAIT_NS)
                if out is not None:
                    done = offered.popleft(), out
        finally:
            self._sender.close()
