"""The simulated plant behind the supervisor: fjr's plant and controller nodes, a trial at a time.

A trial is a handshake, a run and a check, all on structured data (fjr_sim.protocol):

1. the graph holds no other publisher on the study's topics;
2. the controller gets every parameter that decides the result (its sections, the payload, the
   rotor names the plant publishes) and a reset; its `reset` status must report them applied,
   and its endpoints matched; its tag (instance and reset generation) becomes the plant's
   `command_source`;
3. the plant gets its sections, payload, initial state, lockstep mode and that source, a
   reset, and a start, which it refuses until its endpoints are matched; its `start` status
   must report what was asked;
4. the run is watched until the plant's `end` status: a law refusal or an unreadable
   JointState reported by the controller stops it, as does the trial timeout; a node that
   stops answering ends the study (fjr_ros.calls);
5. only a trial the plant `finished` or that `diverged`, or one the law itself refused, gets a
   verdict. Before that, the parameters both nodes hold, every parameter event, every reset
   status, the commands and states that arrived, /clock and the graph are checked against what
   was asked: anything else makes it `interfered` (recorded without a verdict). A timeout after
   the controller did answer is a lost message (TransientError: the supervisor runs the trial
   again with a fresh handshake); any other end is a fault (TrialError).
"""

import secrets
import time
from typing import NamedTuple

from rclpy.parameter import Parameter

from fjr_dlcc.capture import Capture
from fjr_dlcc.guards import (
    InterferedError,
    TransientError,
    TrialError,
    applied_differences,
    foreign_clocks,
    parameter_differences,
    unexplained_changes,
)
from fjr_ros.calls import PING_S, SERVICE_TIMEOUT_S
from fjr_ros.cdr import decode_clock, decode_command
from fjr_ros.parameters import section_parameters
from fjr_sim import protocol
from fjr_sim.plant import divergence_reason
from fjr_sim.state import rotor_names

PLANT_SECTIONS = ('robot', 'motor', 'path', 'controller', 'plant', 'plant_error', 'sensing')
CONTROLLER_SECTIONS = ('robot', 'motor', 'path', 'controller')
MATCH_POLL_S = 0.02
WATCH_S = 0.05  # how often a running trial's progress is looked at [s]
MESSAGES_S = 5.0  # wait for a trial's last messages after the plant reported its end [s]


class Ran(NamedTuple):
    """What one trial over the nodes gave: the messages to evaluate, and why it ended."""

    states: list  # serialized JointStates the controller saw, k = 0 … steps
    true_states: list  # the plant's true ones (the same list with exact sensing)
    commands: list  # the controller's commands the plant applied
    clock: list
    diagnostics: list  # the plant's end status (serialized)
    reason: str  # '' unless the trial diverged or the law refused


def _answers(capture, tag):
    """How many commands tagged `tag` (the controller's) have arrived."""
    return sum(1 for raw in list(capture.commands) if decode_command(raw)[0] == tag)


def _digest(config, sections):
    return protocol.settings_digest({name: getattr(config, name) for name in sections})


class SimulatedPlant:
    """Runs trials over fjr's plant and controller nodes for `supervisor` (fjr_dlcc.node).

    The supervisor gives its service calls (`calls`, fjr_ros.calls.NodeCalls), sends what it
    hears to the Capture given to `capture_into`, checks the graph (`check_graph_now`,
    `interference_names`) and says what it is doing (`activity`). A Capture is installed from
    the first trial on without a gap: what another node does between two trials is heard by
    the next one (a reset or start status, a parameter event), so that it is seen too.
    """

    def __init__(self, supervisor):
        self._sup = supervisor
        self._generation = None  # the controller generation of the last trial
        self._started = 0  # trials this supervisor started

    # -- one trial -----------------------------------------------------------------------------

    def run(self, setup, trial_timeout):
        """Ran of one trial of `setup`; TrialError (or a subclass) if it was not carried out."""
        capture = self._sup.capture or Capture()
        self._sup.capture_into(capture)
        try:
            return self._run(setup, capture, trial_timeout)
        finally:
            self._sup.capture_into(Capture())  # the next trial's, from now on

    def _run(self, setup, capture, trial_timeout):
        config, payload = setup.config, setup.payload
        names = self._sup.calls.names
        joints = setup.chain.joints
        request = secrets.token_hex(6)  # tells this trial's statuses from any other's
        controller = [*section_parameters(config, CONTROLLER_SECTIONS),
                      Parameter('payload', value=payload),
                      Parameter('rotor_joints', Parameter.Type.STRING_ARRAY,
                                list(rotor_names(joints))),
                      Parameter('request', value=request)]
        asked = {names['controller']: {p.name: p.value for p in controller}}
        self._sup.asked = asked
        self._sup.calls.set_atomically('controller', controller, 'controller parameters')
        tag, resets = self._reset_controller(capture, request, {
            'method': config.controller.method, 'gains': protocol.text(list(setup.gains)),
            'payload_kg': protocol.text(payload),
            'rotor_joints': protocol.text(list(rotor_names(joints))),
            'settings': _digest(config, CONTROLLER_SECTIONS)})
        plant = [*section_parameters(config, PLANT_SECTIONS), Parameter('payload', value=payload),
                 Parameter('initial_state', Parameter.Type.DOUBLE_ARRAY, list(setup.x0)),
                 Parameter('mode', value='lockstep'), Parameter('command_source', value=tag),
                 Parameter('clock_steps', value=self._sup.get_parameter('clock_steps').value),
                 Parameter('request', value=request)]
        asked[names['plant']] = {p.name: p.value for p in plant}
        self._sup.calls.set_atomically('plant', plant, 'plant parameters')
        self._trigger('plant', 'reset', 'plant reset')
        self._sup.wait_for_capture(not config.sensing.exact, self._sup.match_s())
        run_id, start = self._start(capture, request, {
            'payload_kg': protocol.text(payload), 'initial_state': protocol.text(list(setup.x0)),
            'mode': 'lockstep', 'command_source': tag,
            'settings': _digest(config, PLANT_SECTIONS)})
        ours = (request, resets)  # the controller resets of this trial: its request, how many
        stopped_for, end = self._watch(capture, run_id, tag, ours, trial_timeout)
        values = end[1]
        kind, steps = values.get('end', ''), int(values.get('steps', '0'))
        ran = self._messages(capture, setup, kind, steps, tag)
        interference = self._interference(capture, setup, ran, values, tag, ours, start, asked)
        if kind == protocol.INTERFERED or (kind == protocol.STOPPED and stopped_for is None):
            interference.insert(0, values.get('interference') or 'another node called ~/stop')
        elif kind == protocol.STOPPED and stopped_for[0] == protocol.INTERFERED:
            interference.insert(0, stopped_for[1])
        if interference:
            raise self._interfered(interference, values, ran)
        if kind == protocol.FINISHED:
            return ran
        if kind == protocol.DIVERGED:  # the plant's message is the reason, as the pure loop's
            return ran._replace(reason=end[0].message)
        if kind == protocol.STOPPED and stopped_for[0] == protocol.REFUSED:
            refusal = stopped_for[1]
            reason = divergence_reason(int(refusal['stamp_ns']) / 1e9, refusal['reason'])
            return ran._replace(reason=reason)
        if kind == protocol.STOPPED and stopped_for[0] == protocol.JOINT_NAMES:
            raise TrialError(f"the controller cannot read the plant's /joint_states "
                             f'{self._sup.activity}: {stopped_for[1]["reason"]}; check its '
                             'rotor_joints parameter')
        lost = kind == protocol.STOPPED and stopped_for[0] == 'lost'
        if lost or (kind == protocol.TIMEOUT and _answers(capture, tag) > steps):
            raise TransientError(f'the plant did not receive the command answering state '
                                 f'{steps} {self._sup.activity} (a message lost in transport)')
        what = (f"no command answered state {steps} within the plant's command_timeout"
                if kind == protocol.TIMEOUT else stopped_for[1])
        raise TrialError(f'the trial was not carried out {self._sup.activity}: {what}; it is '
                         'not counted')

    # -- the handshake -------------------------------------------------------------------------

    def _trigger(self, role, service, what):
        ok, message = self._sup.calls.trigger(role, service, what)
        if not ok:
            raise TrialError(f'{what} refused: {message}')
        return message

    def _reset_controller(self, capture, request, asked):
        """(tag, our reset count): reset until the controller's endpoints are matched.

        Its `reset` status of `request` must report `asked` applied (texts); more such statuses
        than resets asked for (another node reset it after the request was set) make the trial
        interfered.
        """
        deadline = time.monotonic() + self._sup.match_s()
        resets = 0
        while True:
            self._trigger('controller', 'reset', 'controller reset')
            resets += 1
            if not capture.wait(lambda n=resets: len(capture.controller_statuses(
                    protocol.RESET, request=request)) >= n, SERVICE_TIMEOUT_S):
                raise TrialError('the controller reported no reset status within '
                                 f'{SERVICE_TIMEOUT_S:g} s {self._sup.activity} (not an fjr '
                                 'controller?)')
            statuses = capture.controller_statuses(protocol.RESET, request=request)
            if len(statuses) > resets:
                raise InterferedError(f'another node reset the controller {self._sup.activity}')
            values = statuses[-1][1]
            differences = applied_differences('the controller', asked, values)
            if differences:
                raise InterferedError(f'{"; ".join(differences)} {self._sup.activity} (another '
                                      'node changed its parameters)')
            if (int(values['state_publishers']) >= 1
                    and int(values['command_subscribers']) >= 1):
                self._generation = int(values['generation'])
                return values['tag'], resets
            if time.monotonic() > deadline:
                raise TrialError(f"the controller's endpoints were not matched within "
                                 f'{self._sup.match_s():g} s {self._sup.activity}: '
                                 f'{values["state_publishers"]} /joint_states publisher(s), '
                                 f'{values["command_subscribers"]} command subscriber(s)')
            time.sleep(MATCH_POLL_S)

    def _start(self, capture, request, asked):
        """(run id, start values): start once the plant's endpoints are matched.

        Its `start` status of `request` must report `asked` (texts) applied; a second one
        (another node started it after the request was set) makes the trial interfered.
        """
        deadline = time.monotonic() + self._sup.match_s()
        while True:
            ok, message = self._sup.calls.trigger('plant', 'start', 'plant start')
            if ok:
                break
            if not message.startswith('not ready') or time.monotonic() > deadline:
                raise TrialError(f'plant start refused {self._sup.activity}: {message}')
            time.sleep(MATCH_POLL_S)
        if not capture.wait(lambda: capture.plant_status(protocol.START, request=request)
                            is not None, SERVICE_TIMEOUT_S):
            raise TrialError(f'the plant reported no start status within {SERVICE_TIMEOUT_S:g} '
                             f's {self._sup.activity} (not an fjr plant?)')
        values = capture.plant_status(protocol.START, request=request)[1]
        self._started += 1
        if len(capture.plant_statuses(protocol.START, request=request)) > 1:
            self._trigger('plant', 'stop', 'plant stop')
            raise InterferedError(f'another node started the plant {self._sup.activity}')
        differences = applied_differences('the plant', asked, values)
        if differences:
            self._trigger('plant', 'stop', 'plant stop')
            raise InterferedError(f'{"; ".join(differences)} {self._sup.activity} (another '
                                  'node changed its parameters)')
        return int(values['run']), values

    # -- the run -------------------------------------------------------------------------------

    def _watch(self, capture, run_id, tag, ours, trial_timeout):
        """(why the supervisor stopped it or None, the plant's end (status, values)).

        The supervisor stops the plant for a `refused` or `joint_names` status of the
        controller (with the status's values), or when the trial takes `trial_timeout` [s].
        """
        start = last_progress = time.monotonic()
        seen, stopped_for = -1, None
        pings = None  # liveness pings sent as progress stalls (fjr_ros.calls.NodeCalls.ping)

        def news():
            return (capture.plant_status(protocol.END, run=run_id) is not None
                    or (stopped_for is None and self._problem(capture, tag, ours) is not None))

        while True:
            capture.wait(news, WATCH_S)
            end = capture.plant_status(protocol.END, run=run_id)
            if end is not None:
                return stopped_for, end
            self._sup.check_signals()
            now = time.monotonic()
            problem = self._problem(capture, tag, ours) if stopped_for is None else None
            if problem is None and stopped_for is None and now - start > trial_timeout:
                problem = ('timeout', f'the trial took more than trial_timeout = '
                                      f'{trial_timeout:g} s')
            if problem is not None:
                stopped_for, stopped_at = problem, now
                self._trigger('plant', 'stop', 'plant stop')
                continue
            if stopped_for is not None and now - stopped_at > MESSAGES_S:
                raise TrialError(f'the plant did not report the end of run {run_id} within '
                                 f'{MESSAGES_S:g} s of ~/stop {self._sup.activity}')
            count = len(capture.states) + len(capture.commands)
            if count != seen:
                seen, last_progress, pings = count, now, None
                continue
            # Both nodes are asked PING_S before the stall is judged (at stall_timeout, or
            # PING_S if that is shorter): a node that has not answered by then is lost.
            stalled, judged_at = now - last_progress, max(self._sup.stall_s(), PING_S)
            if pings is None and stalled >= judged_at - PING_S:
                pings = self._sup.calls.ping(('plant', 'controller'))
            elif pings is not None and stalled >= judged_at:
                self._sup.calls.raise_lost(self._sup.calls.unanswered(pings),
                                           f'no new state or command for {stalled:.1f} s')
                pings = None
                if capture.states and _answers(capture, tag) >= len(capture.states):
                    # Both answer and the controller answered every state: the plant did not
                    # get the last answer (a lost message), or the run would have gone on.
                    stopped_for, stopped_at = ('lost', 'a lost command'), time.monotonic()
                    self._trigger('plant', 'stop', 'plant stop')
                # Else the plant's command_timeout ends it (a law that sends nothing says why).
                last_progress = time.monotonic()

    def _problem(self, capture, tag, ours):
        """Why the run must stop now, or None.

        (event, values) of the controller's first `refused` or `joint_names` status of `tag`;
        ('interfered', what) for a parameter event no request explains or more reset statuses
        of the trial's request than the supervisor's resets (`ours`: request, count).
        """
        for kind, _, values in capture.controller:
            if kind in (protocol.REFUSED, protocol.JOINT_NAMES) and values.get('tag') == tag:
                return kind, values
        if len(capture.controller_statuses(protocol.RESET, request=ours[0])) > ours[1]:
            return protocol.INTERFERED, 'another node reset the controller'
        changes = unexplained_changes(capture.parameter_events, self._sup.asked)
        return (protocol.INTERFERED, changes[0]) if changes else None

    def _messages(self, capture, setup, kind, steps, tag):
        """Ran of the trial once its states, commands and end /clock have arrived.

        Waits up to MESSAGES_S (the plant's messages are reliable, so they come); what has not
        come by then is left out (the interference check names the shortfall).
        """
        exact = setup.config.sensing.exact
        answered = steps + 1 if kind == protocol.FINISHED else steps
        end_ns = steps * setup.period_ns

        def arrived():
            return (len(capture.states) >= steps + 1 and _answers(capture, tag) >= answered
                    and (exact or len(capture.true_states) >= steps + 1)
                    and any(decode_clock(raw) == end_ns for raw in capture.clock))

        deadline = time.monotonic() + MESSAGES_S
        while not arrived() and time.monotonic() < deadline:
            time.sleep(0.001)
        states = capture.states[:steps + 1]
        commands = [raw for raw in capture.commands if decode_command(raw)[0] == tag]
        # Exact sensing: the plant publishes no second copy; /joint_states is the truth.
        true_states = states if exact else capture.true_states[:steps + 1]
        return Ran(states, true_states, commands[:answered], list(capture.clock),
                   list(capture.diagnostics), '')

    # -- the check -----------------------------------------------------------------------------

    def _interference(self, capture, setup, ran, values, tag, ours, start, asked):
        """What another node did to this trial (texts); [] if nothing."""
        steps = int(values.get('steps', '0'))
        out = []
        tags = [decode_command(raw)[0] for raw in capture.commands]
        foreign = max(int(values.get('foreign_commands', '0')),
                      sum(1 for t in tags if t != tag))
        if foreign:
            out.append(f'{foreign} command(s) on the command topic not from the controller '
                       '(tagged otherwise; the plant integrated none of them)')
        if len(capture.states) > steps + 1:
            out.append(f'{len(capture.states)} states arrived on /joint_states for the '
                       f'{steps + 1} of the plant')
        answers = len(tags) - sum(1 for t in tags if t != tag)
        if answers > steps + 1:
            out.append(f'the controller sent {answers} commands for {steps + 1} states (it '
                       'answered states of another node)')
        if len(ran.states) < steps + 1 or len(ran.true_states) < steps + 1:
            out.append(f'only {len(ran.states)} of the {steps + 1} states arrived here')
        if self._started > 1 and int(start.get('resets', '1')) > 1:
            out.append(f'the plant was reset {start["resets"]} times before this trial, once by '
                       'the supervisor')
        if len(capture.controller_statuses(protocol.RESET, request=ours[0])) > ours[1]:
            out.append('another node reset the controller during the trial')
        clocks = foreign_clocks([decode_clock(raw) for raw in capture.clock], setup.period_ns,
                                steps * setup.period_ns)
        if clocks:
            out.append(f'{len(clocks)} /clock message(s) the plant did not publish (first: '
                       f'{clocks[0]} ns)')
        out += unexplained_changes(capture.parameter_events, asked)
        for role in ('controller', 'plant'):
            name = self._sup.calls.names[role]
            held = self._sup.calls.get(role, list(asked[name]), f'{role} parameters')
            out += parameter_differences(name, asked[name], held)
        out += self._sup.check_graph_now()
        return out

    def _interfered(self, reasons, values, ran):
        """The InterferedError of `reasons`, after recording the trial as interfered."""
        why = '; '.join(dict.fromkeys(reasons))
        shown = self._sup.interference_names(values)
        path = self._sup.record_interfered(ran, why, int(values.get('foreign_commands', '0')),
                                           shown)
        return InterferedError(
            f'another node ({shown}) interfered {self._sup.activity}: {why}; the trial is '
            f'recorded as interfered in {path}, without a verdict, and not counted')
