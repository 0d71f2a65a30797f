"""An emulated real arm: the simulated plant running free on the wall clock (pure: no rclpy).

A real arm behind ros2_control does not wait for its controller: its physics goes on at the
control rate with whatever command the hardware last got (forward_command_controller holds it),
and its driver publishes a stamped state every period. FreeRun is that, around fjr_sim.plant:

* time: sample k is due at `start_ns + k·period`; `advance(now_ns)` integrates every period due
  by now (one fixed period each, never the measured wall time: a late caller makes a burst of
  states, as a driver that stalled and caught up does) and returns them to publish, each
  stamped with its due time (the driver's clock); `advance(next_due_ns)` is the next one,
  integrated ahead of its time;
* the command: the last one received when a period begins is held over it (zero-order hold:
  one received during a period acts from the next, as ros2_control's read, update, write
  cycle has it, however early or late the period is integrated, since `command` is told when
  each was received); before the first one, the torque that holds the arm at rest where it
  started (its brakes, in effect); zero torque over every period that begins `timeout_ns` or
  more after a state went out (`sent`) with no command since (the hardware interface's command
  timeout: counted from when states went out, not from their stamps, so the states of a burst
  the emulator could not send in time do not count against the controller), until a command
  is held again: each period is judged by the wait in force when it began, so the periods of
  a burst that began before a new command came stay at zero once timed out, and those of a
  burst that reached the timeout before the command came go to zero from there;
* the payload is what is mounted: the plant's truth, unknown to the controller;
* its punctuality: how late each state went out after its due time (`sent`), counted from the
  first command of the current command tag on (the loop closed; a controller's reset changes
  its tag and restarts the count, as it does the controller's own timing), so that a
  controller's latency can be told from the emulator's (`punctuality`).
"""

from collections import deque
from typing import NamedTuple

from fjr_sim.histogram import Histogram

MAX_BURST = 1000  # periods integrated at once at most: a timer late by more stops the arm


class FellBehindError(RuntimeError):
    """The emulator could not keep up with the wall clock: its arm would skip time."""


class Sample(NamedTuple):
    """One state as the driver publishes it."""

    stamp_ns: int  # the driver's clock [ns]
    measured: tuple  # what the sensors give (fjr_sim.state layout)
    state: tuple  # the true state
    applied: tuple  # the torque applied over the period that ended here [N·m]


class FreeRun:
    """`plant` (fjr_sim.plant.Plant) free on the wall clock from `start_ns`."""

    def __init__(self, plant, period_ns, start_ns, hold, timeout_ns):
        self.plant, self.period_ns, self.start_ns = plant, period_ns, start_ns
        self.timeout_ns = timeout_ns
        self._command = tuple(hold)  # until the first command comes
        self._waiting_since = None  # when the first state after the last command went out
        self._waits = deque()  # (ended_ns, since_ns): waits a command received since ended
        self._received_ns = None  # when the last command was received (None: not said)
        self.timed_out = False  # the torque is zero since the command timeout
        self._began = False  # the state at start was published
        self._began_commands = False  # a command came: from then on the timeout applies
        self._published = 0  # periods whose state went out
        self._pending = deque()  # (received_ns, tau) of commands not yet held, in arrival order
        self._tag = None  # the label of the commands (fjr_controller's tag)
        self._lateness = Histogram()  # sent − due of each state since the tag's first command
        self._sent_after_period = 0  # of them, sent more than a period late

    def command(self, tau, tag='', received_ns=None):
        """A command `tau` [N·m] tagged `tag` arrived at monotonic `received_ns` [ns].

        It is held from the first period that begins at or after `received_ns` (None: from the
        next one integrated).
        """
        if tag != self._tag:  # another controller, or one reset: its own count
            self._tag, self._lateness, self._sent_after_period = tag, Histogram(), 0
        self._pending.append((received_ns, tuple(tau)))
        self._began_commands = True
        if self._waiting_since is not None and received_ns is not None:
            self._waits.append((received_ns, self._waiting_since))  # for periods before it
        self._waiting_since, self._received_ns = None, received_ns

    def advance(self, now_ns):
        """The Samples of every period due by `now_ns` (the state at start first, once)."""
        out = []
        if not self._began:
            self._began = True
            out.append(self._sample(self._command))
        due = (now_ns - self.start_ns) // self.period_ns - self._published
        if due > MAX_BURST:  # (a real arm never skips time; a burst this long is no emulation)
            raise FellBehindError(f'the emulated arm fell {due} periods behind the wall clock '
                                  f'(at most {MAX_BURST}): this machine is too loaded to '
                                  'emulate it')
        for _ in range(max(due, 0)):
            out.append(self._integrate())
            self._published += 1
        return out

    def sent(self, sample, sent_ns):
        """`sample` went out at `sent_ns` (monotonic): counted once a command has come.

        The command timeout runs from the first state sent after the last command was received.
        """
        if self._began_commands:
            late = sent_ns - sample.stamp_ns
            self._lateness.add(late)
            self._sent_after_period += late > self.period_ns
            if self._waiting_since is None and (self._received_ns is None
                                                or sent_ns >= self._received_ns):
                self._waiting_since = sent_ns

    def punctuality(self):
        """How late the states went out since the tag's first command: count, ms and a share."""
        late, count = self._lateness, self._lateness.count
        return {'states_sent': count,
                'sent_late_p50_ms': late.percentile(50) / 1e6,
                'sent_late_p99_ms': late.percentile(99) / 1e6,
                'sent_late_max_ms': late.largest / 1e6,
                'sent_after_period_share': self._sent_after_period / count if count else 0.0}

    @property
    def next_due_ns(self):
        """When the next state is due (monotonic) [ns]: `advance` of it integrates it ahead."""
        return self.start_ns + (self._published + 1) * self.period_ns

    def _integrate(self):
        """The Sample of the plant's next period under the command held."""
        begins = self.start_ns + self.plant.steps * self.period_ns  # this period [ns]
        while self._pending and (self._pending[0][0] is None or self._pending[0][0] <= begins):
            self._command = self._pending.popleft()[1]  # received by the time it began
            self.timed_out = False  # a command holds again from here, not from its receipt
        while self._waits and self._waits[0][0] <= begins:
            self._waits.popleft()  # a command received by then ended that wait
        since = self._waits[0][1] if self._waits else self._waiting_since
        if since is not None and begins - since >= self.timeout_ns:
            self.timed_out = True  # from this period on, not from the call (a burst's time)
        return self._sample(self.plant.step(self._torque()))

    def _torque(self):
        return tuple(0.0 for _ in self._command) if self.timed_out else self._command

    def _sample(self, applied):
        stamp = self.start_ns + self.plant.steps * self.period_ns
        return Sample(stamp, tuple(self.plant.measurement()), self.plant.state, applied)
