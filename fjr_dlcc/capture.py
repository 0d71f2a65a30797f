"""What the supervisor hears during one trial, as it arrives (pure: no rclpy).

The node's threads append: serialized JointStates, true JointStates, commands and /clock (the
subscription loop), and from the executor the `fjr/plant` and `fjr/controller` statuses
(fjr_sim.protocol) and the parameter events of the plant and the controller. The main thread
waits on `changed` for statuses and events, and looks at the message counts.
"""

import threading

from fjr_ros.cdr import decode_diagnostic_array
from fjr_sim import protocol


class Capture:
    """One trial's messages, statuses and parameter events, from the moment it is installed."""

    def __init__(self):
        self.states, self.true_states, self.commands, self.clock = [], [], [], []
        self.diagnostics = []  # serialized DiagnosticArrays holding the plant's end status
        self.plant = []  # (event, DiagnosticStatus, values) of fjr/plant statuses, in order
        self.controller = []  # the same of fjr/controller statuses
        self.parameter_events = []  # (node name, ((parameter, value), …)) in order
        self.changed = threading.Condition()

    def on_state(self, raw):
        """A serialized /joint_states message."""
        self.states.append(raw)

    def on_true_state(self, raw):
        """A serialized true JointState."""
        self.true_states.append(raw)

    def on_command(self, raw):
        """A serialized command."""
        self.commands.append(raw)

    def on_clock(self, raw):
        """A serialized /clock message."""
        self.clock.append(raw)

    def on_diagnostics(self, raw):
        """A serialized DiagnosticArray: its fjr statuses are kept by who sent them."""
        kept = False
        for status in decode_diagnostic_array(raw)[1]:
            values = dict(status.values)
            entry = (values.get('event', ''), status, values)
            if status.name == protocol.PLANT_STATUS:
                self.plant.append(entry)
                kept = kept or entry[0] == protocol.END
            elif status.name == protocol.CONTROLLER_STATUS:
                self.controller.append(entry)
        if kept:
            self.diagnostics.append(raw)
        self._notify()

    def on_parameter_event(self, node, changes):
        """Parameters `changes` ((name, value), …) of `node` were set or declared."""
        self.parameter_events.append((node, tuple(changes)))
        self._notify()

    def _notify(self):
        with self.changed:
            self.changed.notify_all()

    def wait(self, predicate, timeout):
        """Wait until `predicate()` holds (checked at each status or event); whether it did."""
        with self.changed:
            return self.changed.wait_for(predicate, timeout)

    def plant_statuses(self, event, **values):
        """[(status, values)] of the fjr/plant statuses `event` with these values, in order."""
        return _matching(self.plant, event, values)

    def plant_status(self, event, **values):
        """(status, values) of the first fjr/plant status `event` with these values, or None."""
        found = self.plant_statuses(event, **values)
        return found[0] if found else None

    def controller_statuses(self, event, **values):
        """[(status, values)] of the fjr/controller statuses `event` with these values."""
        return _matching(self.controller, event, values)


def _matching(entries, event, wanted):
    return [(status, values) for kind, status, values in entries if kind == event
            and all(values.get(k) == str(v) for k, v in wanted.items())]
