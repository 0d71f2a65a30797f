"""SubscriptionLoop: a node's per-step subscriptions served on a thread of their own."""

import threading
import time
import traceback

from rclpy.callback_groups import CallbackGroup
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy

from fjr_sim.realtime import DutyCap


class _LoopOnly(CallbackGroup):
    """Entities no executor runs: their SubscriptionLoop takes their messages."""

    def can_execute(self, entity):
        return False

    def beginning_execution(self, entity):
        return False

    def ending_execution(self, entity):
        pass


class SubscriptionLoop:
    """A node's per-step subscriptions, served on their own thread instead of by the executor.

    rclpy's executor rebuilds its wait set from every entity of the node (a dozen parameter and
    trigger services) and schedules each callback as a task: about half of each node's CPU per
    lockstep step here (bench/ros_speed.py, the plant: 0.50 ms per step through the executor,
    0.28 ms with this loop). This thread waits on the per-step subscriptions alone, with rclpy's
    own WaitSet binding as rclpy.wait_for_message does (rclpy pinned in requirements.txt), and
    runs their callbacks under `lock`; the node's executor callbacks take `lock` too, so no two
    callbacks of the node run at once. Stop it before the node is destroyed.
    """

    POLL_NS = 100_000_000  # longest wait before looking whether to stop [ns]

    def __init__(self, node, on_start=None):
        self.lock = threading.Lock()
        self._node = node
        self._on_start = on_start  # called first in the loop's thread; true: it is real-time
        self._cap = None  # then its DutyCap (fjr_sim.realtime)
        self._group = _LoopOnly()
        self._entries = []
        self._stopping = threading.Event()
        self._thread = None

    def subscribe(self, kind, topic, callback, qos, raw=False, with_info=False):
        """Subscribe `callback` to `topic`; call before start(). Returns the Subscription.

        `with_info`: `callback(message, info)`, info the middleware's message info (a dict:
        `source_timestamp`, when the publisher wrote it, and `received_timestamp`, when this
        process's middleware had it, both [ns] on the system clock).
        """
        subscription = self._node.create_subscription(
            kind, topic, callback, qos, callback_group=self._group, raw=raw)
        self._entries.append((subscription, callback, with_info))
        return subscription

    def start(self):
        """Serve the subscriptions from now on."""
        self._thread = threading.Thread(
            target=self._serve, name=f'{self._node.get_name()}-subscriptions', daemon=True)
        self._thread.start()

    def stop(self):
        """Stop serving; returns once no callback runs any more."""
        self._stopping.set()
        if self._thread is not None:
            self._thread.join()
            self._thread = None

    def _serve(self):
        if self._on_start is not None and self._on_start():
            self._cap = DutyCap()
        context = self._node.context
        entries = [(s.handle, s.handle.pointer, s.msg_type, s.raw, s.topic_name, callback, info)
                   for s, callback, info in self._entries]
        wait_set = _rclpy.WaitSet(len(entries), 0, 0, 0, 0, 0, context.handle)
        while not self._stopping.is_set() and context.ok():
            try:
                wait_set.clear_entities()
                for handle, *_ in entries:
                    wait_set.add_subscription(handle)
                wait_set.wait(self.POLL_NS)
            except Exception:  # the context was shut down meanwhile (Ctrl-C)
                if context.ok():
                    raise
                return
            ready = wait_set.get_ready_entities('subscription')
            for handle, pointer, msg_type, raw, topic, callback, with_info in entries:
                if pointer not in ready:
                    continue
                taken = handle.take_message(msg_type, raw)
                if taken is None:
                    continue
                began = time.monotonic_ns()
                with self.lock:
                    try:
                        callback(*taken) if with_info else callback(taken[0])
                    except Exception:  # keep serving the other messages; say why
                        if not context.ok():
                            return  # it failed because the context was shut down (a signal)
                        self._node.get_logger().error(
                            f'{topic} callback failed:\n{traceback.format_exc()}')
                if self._cap is not None:
                    self._cap.worked(time.monotonic_ns() - began)
