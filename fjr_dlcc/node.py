"""The DLCC supervisor node (`ros2 run fjr dlcc`): the study of fjr_dlcc.study over ROS.

Each trial of the study runs over the plant and controller nodes (fjr_dlcc.node_sim_plant: the
handshake, the run and the check, on the structured statuses of fjr_sim.protocol), is
evaluated with the same engine as the in-process study (the verdict on the true state) and
recorded as a rosbag2 folder under `bags/<study>/` (fjr_dlcc.trial_bag). Robust draws
(`robust.draws`) run one after the other, each draw's true plant and noise seed set on the
plant. When every search is done it writes summary.json and the report, then exits.

What it does when something goes wrong (README, "Faults and guarantees"):

* the graph: before the study exactly one plant, one controller and one supervisor, and no other
  publisher on `/joint_states`, the command topic or `/clock` (a second node of one of these
  names is waited for up to GHOST_S: a SIGKILLed node stays in the graph until its DDS lease
  ends), else it refuses, naming them; checked again before and after every trial;
* interference: anything another node does to a trial (commands, states or /clock it
  publishes, parameters it sets on the plant or the controller, ~/reset, ~/start or ~/stop it
  calls) makes the trial `interfered`: recorded with that outcome and no verdict, never
  counted; the study ends, naming the node where the graph can;
* faults: a trial the plant did not carry out (the controller sent nothing, a joint-name
  mismatch, a timeout) ends the study with its cause, never as a verdict; a command lost in
  transport is run again with a fresh handshake (RETRIES times);
* liveness: a trial with no new state or command for `stall_timeout` seconds ends the study
  if a node has not answered the get_parameters ping sent PING_S (fjr_ros.calls) before; a
  request not answered for `stall_timeout` seconds pings its node then, which has PING_S to
  answer. The node that did not answer is named with the trial, which is not recorded;
* SIGINT, SIGTERM, SIGHUP end the study at once (a recording being written is finished first);
* a rerun with the same configuration and bags folder reuses every complete recording
  (fjr_dlcc.resume); a different configuration is refused unless `fresh`.

Exit codes: 0 done, 1 a trial could not be run (node lost, interference, fault), 2 bad
configuration or bags folder, 128 + n interrupted by signal n.
"""

from contextlib import nullcontext
from dataclasses import replace
from pathlib import Path
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, ParameterEvent
from rcl_interfaces.srv import SetParametersAtomically
import rclpy
from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import parameter_value_to_python
from rclpy.qos import qos_profile_parameter_events
from rclpy.signals import SignalHandlerOptions
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from fjr_controller.trial import setup_trial
from fjr_dlcc.guards import InterferedError, TransientError, TrialError
from fjr_dlcc.node_sim_plant import SimulatedPlant
from fjr_dlcc.resume import (
    RecordedTrials,
    StudyFolderError,
    TrialKey,
    evaluate_recorded,
    prepare_study_folder,
)
from fjr_dlcc.signals import Interrupted, Interruption
from fjr_dlcc.store import OutputFolderError
from fjr_dlcc.study import print_table, run_and_report
from fjr_dlcc.trial_bag import (
    Recorded,
    interference_data,
    reproduction_data,
    verdict_data,
    write_trial,
)
from fjr_ros.calls import CallError, NodeCalls
from fjr_ros.graph import UNNAMED, client_names, node_names, publisher_names
from fjr_ros.loop import SubscriptionLoop
from fjr_ros.main import ensure_localhost_discovery, log_discovery_range
from fjr_ros.parameters import (
    LARGEST,
    accept_integers_for_doubles,
    config_sections_from_parameters,
    declare,
    declare_config,
)
from fjr_ros.qos import RELIABLE
from fjr_sim.params import SECTIONS, ConfigError
from fjr_sim.path import PathError
from fjr_sim.topics import (
    CLOCK_TOPIC,
    COMMAND_TOPIC,
    DIAGNOSTICS_TOPIC,
    STATE_TOPIC,
    TRUE_STATE_TOPIC,
)

GHOST_S = 25.0  # wait for a second node of our names to leave the graph [s] (Fast DDS: 20 s)
UNNAMED_S = 5.0  # wait, between trials, for the graph to name a new publisher's node [s]
NAMING_S = 2.5  # wait, as a trial ends interfered, for the graph to name who did it [s]
NO_LONGER = 'a node the graph here does not name: it left, or is not discovered yet'
NODES_S = 30.0  # wait for the plant and controller to appear before the study [s]
RETRIES = 2  # runs again of a trial whose command was lost in transport
# The services through which another node could act on a trial (its caller is named by them).
SERVICES = ('set_parameters', 'set_parameters_atomically', 'reset', 'start', 'stop')


class SupervisorNode(Node):
    """Runs the DLCC study over the plant and controller nodes."""

    def __init__(self, interruption=None):
        super().__init__('dlcc')
        log_discovery_range(self)
        self._defaults = declare_config(self, tuple(SECTIONS))
        declare(self, 'out', '', ParameterDescriptor(
            description='folder of summary.json and the report; empty: results/<study.name>'))
        declare(self, 'bags', 'bags', ParameterDescriptor(
            description='folder of the recordings: <bags>/<study.name>/<trial>/; its parent '
                        'must exist'))
        declare(self, 'fresh', False, ParameterDescriptor(
            description="start over: remove this study's recordings in <bags>/<study.name>/ "
                        'first (otherwise a rerun reuses every complete one)'))
        declare(self, 'plant', 'plant', ParameterDescriptor(
            description='name of the plant node'))
        declare(self, 'controller', 'controller', ParameterDescriptor(
            description='name of the controller node'))
        declare(self, 'trial_timeout', 120.0, ParameterDescriptor(
            description='wall time one trial may take [s]'))
        declare(self, 'stall_timeout', 2.0, ParameterDescriptor(
            description='wall time without progress (a new state or command during a trial, '
                        'an answer to a request) before the supervisor checks that the plant '
                        'and controller still answer [s], range (0, inf)',
            floating_point_range=[FloatingPointRange(from_value=1e-3, to_value=LARGEST)]))
        declare(self, 'match_timeout', 30.0, ParameterDescriptor(
            description='wall time a trial waits for its topics to be matched between the plant, '
                        'the controller and this node before it counts as not run [s], range '
                        '(0, inf)',
            floating_point_range=[FloatingPointRange(from_value=1e-3, to_value=LARGEST)]))
        declare(self, 'clock_steps', 10, ParameterDescriptor(
            description="the plant's /clock every this many control periods (set on it for "
                        'every trial; what bags record of /clock and the tip marker)'))
        declare(self, 'progress', True, ParameterDescriptor(
            description='show a progress bar of the trials'))
        accept_integers_for_doubles(self)
        self._deferred = interruption.deferred if interruption else nullcontext
        self.check_signals = interruption.check if interruption else lambda: None
        self.activity = 'while starting'  # what an interruption or a lost node interrupts
        self.asked = {}  # {node name: {parameter: value}} the supervisor set for this trial
        self._capture = None
        self._loop = SubscriptionLoop(self)
        self._capture_subs = {topic: self._loop.subscribe(kind, topic, callback, RELIABLE,
                                                           raw=True)
                               for topic, kind, callback in (
            (STATE_TOPIC, JointState, lambda raw: self._to_capture('on_state', raw)),
            (TRUE_STATE_TOPIC, JointState, lambda raw: self._to_capture('on_true_state', raw)),
            (COMMAND_TOPIC, Float64MultiArray, lambda raw: self._to_capture('on_command', raw)),
            (CLOCK_TOPIC, ClockMsg, lambda raw: self._to_capture('on_clock', raw)))}
        self._capture_subs[DIAGNOSTICS_TOPIC] = self.create_subscription(
            DiagnosticArray, DIAGNOSTICS_TOPIC,
            lambda raw: self._to_capture('on_diagnostics', raw), RELIABLE, raw=True)
        self.create_subscription(ParameterEvent, '/parameter_events', self._on_parameter_event,
                                 qos_profile_parameter_events)
        names = {role: f'/{self.get_parameter(role).value}' for role in ('plant', 'controller')}
        self.calls = NodeCalls(self, names, self.stall_s, self.check_signals,
                               lambda: self.activity)
        self._plant = SimulatedPlant(self)
        self._folder = None  # bags/<study>/ once run_study has prepared it
        self._trials = None  # its RecordedTrials, once run_study has prepared it
        self._last = None  # Recorded of the last trial run
        self._loop.start()

    def destroy_node(self):
        """Stop the subscription thread, then destroy the node."""
        self._loop.stop()
        super().destroy_node()

    def stall_s(self):
        """Wall time without progress before the nodes are pinged [s]."""
        return self.get_parameter('stall_timeout').value

    def match_s(self):
        """Wall time a trial waits for its endpoints to be matched [s]."""
        return self.get_parameter('match_timeout').value

    # Capture (subscription thread; /diagnostics and parameter events: executor thread) -------

    @property
    def capture(self):
        """The Capture messages, statuses and parameter events go to (None: dropped)."""
        return self._capture

    def capture_into(self, capture):
        """Send the messages, statuses and parameter events to `capture` from now on."""
        self._capture = capture

    def _to_capture(self, method, raw):
        capture = self._capture  # once: the main thread may end the trial meanwhile
        if capture is not None:
            getattr(capture, method)(raw)

    def _on_parameter_event(self, event):
        capture = self._capture
        if capture is not None and event.node in self.asked:
            capture.on_parameter_event(event.node, [
                (p.name, parameter_value_to_python(p.value))
                for p in (*event.new_parameters, *event.changed_parameters)])

    def wait_for_capture(self, true_states, timeout):
        """Until this node's capture subscriptions are matched with their publishers."""
        topics = [STATE_TOPIC, COMMAND_TOPIC, CLOCK_TOPIC, DIAGNOSTICS_TOPIC]
        if true_states:
            topics.append(TRUE_STATE_TOPIC)
        deadline = time.monotonic() + timeout
        while True:
            missing = [t for t in topics if self._capture_subs[t].get_publisher_count() == 0]
            if not missing:
                return
            if time.monotonic() > deadline:
                raise TrialError(f'no publisher of {", ".join(missing)} matched this node within '
                                 f'{timeout:g} s {self.activity}')
            self.check_signals()
            time.sleep(0.01)

    # The graph -----------------------------------------------------------------------------

    def _graph(self):
        """(other nodes on the study's topics, what may be transient), as text.

        Transient: a second node of one of our names (a killed node stays in the graph until
        its DDS lease ends) or a publisher whose node the graph does not name yet.
        """
        names = node_names(self)
        ours = (*self.calls.names.values(), self.get_fully_qualified_name())
        transient = [f'{names.count(n)} nodes named {n}' for n in ours if names.count(n) > 1]
        foreign = []
        plant, controller = self.calls.names['plant'], self.calls.names['controller']
        for topic, owner in ((STATE_TOPIC, plant), (COMMAND_TOPIC, controller),
                             (CLOCK_TOPIC, plant)):
            others = sorted({n for n in publisher_names(self, topic) if n != owner})
            if UNNAMED in others:
                others.remove(UNNAMED)
                transient.append(f'{topic} has a publisher whose node is not named yet')
            if others:
                foreign.append(f'{topic} is also published by {", ".join(others)}')
        return foreign, transient

    def _settled_graph(self, grace):
        """_graph() once nothing transient is left, another node is seen, or `grace` [s] ends."""
        deadline = time.monotonic() + grace
        foreign, transient = self._graph()
        while transient and not foreign and time.monotonic() < deadline:
            self.get_logger().warning(
                f'{"; ".join(transient)}: waiting up to {grace:g} s for the graph to settle '
                '(a killed node stays in it until its DDS lease ends)',
                throttle_duration_sec=5.0)
            time.sleep(0.1)
            foreign, transient = self._graph()
        return foreign, transient

    def _check_graph(self, refusing, grace):
        """InterferedError (`refusing`: why) unless only our nodes are on the study's topics.

        What may be transient is waited for up to `grace` [s] first.
        """
        foreign, transient = self._settled_graph(grace)
        if foreign or transient:
            raise InterferedError(f'{refusing}: {"; ".join(foreign + transient)}')

    def check_graph_now(self):
        """What is wrong with the graph as a trial ends (texts), a new node named if it can be."""
        foreign, transient = self._settled_graph(UNNAMED_S)
        return foreign + transient

    def interference_names(self, values):
        """The nodes that may have interfered: from the plant's end values and the graph.

        While the graph names none, it is asked again for up to NAMING_S: this node discovers
        another's endpoints later than the node it acted on did, by seconds under load (CI: a
        client made 2.7 s before was not named 1 s after the act).
        """
        deadline = time.monotonic() + NAMING_S
        while (names := self._interference_names(values)) in (UNNAMED, NO_LONGER) and (
                time.monotonic() < deadline):
            time.sleep(0.1)
        return names

    def _interference_names(self, values):
        names = {n for n in values.get('foreign_publishers', '').split(', ') if n}
        unnamed = False
        plant, controller = self.calls.names['plant'], self.calls.names['controller']
        for topic, owner in ((STATE_TOPIC, plant), (COMMAND_TOPIC, controller),
                             (CLOCK_TOPIC, plant)):
            others = [n for n in publisher_names(self, topic) if n != owner]
            unnamed = unnamed or UNNAMED in others
            names.update(n for n in others if n != UNNAMED)
        services = [f'{node}/{service}' for node in (plant, controller) for service in SERVICES]
        names.update(client_names(self, services, exclude=(self.get_fully_qualified_name(),)))
        return ', '.join(sorted(names)) or (UNNAMED if unnamed else NO_LONGER)

    def wait_for_nodes(self):
        """Block until plant and controller are in the graph and alone on the study's topics.

        InterferedError if another node publishes on the study's topics, or if a second node
        of our names is still in the graph after GHOST_S.
        """
        deadline = time.monotonic() + NODES_S
        clients = [c for role in self.calls.names for c in self.calls.clients(
            role, {'reset': Trigger, 'set_parameters_atomically': SetParametersAtomically})]
        while time.monotonic() < deadline:
            ready = all(c.service_is_ready() for c in clients)
            ready = ready and self.count_publishers(STATE_TOPIC) >= 1
            ready = ready and self.count_publishers(COMMAND_TOPIC) >= 1
            if ready:
                break
            self.check_signals()
            time.sleep(0.05)
        else:
            raise TrialError(
                f'the plant and controller nodes did not appear within {NODES_S:g} s')
        self._check_graph('refusing to start the study', GHOST_S)

    # One trial -----------------------------------------------------------------------------

    def run_trial(self, config, payload):
        """The trial of `config.controller` at `payload` [kg], run over the ROS nodes.

        `config` carries the trial's truth (a robust draw's plant_error and sensing seed); the
        study asked the recordings (RecordedTrials.load) for this trial just before.
        """
        key = self._trials.current
        drawn = '' if key.draw is None else f' draw {key.draw}'
        self.activity = f'during trial {key.index} of {key.method}{drawn} ({payload:g} kg)'
        setup = setup_trial(config, payload)
        timeout = self.get_parameter('trial_timeout').value
        for attempt in range(RETRIES + 1):
            self._check_graph(f'refusing to run trial {key.index} of {key.method}{drawn}',
                              UNNAMED_S)
            self._setup = setup
            try:
                ran = self._plant.run(setup, timeout)
                break
            except TransientError as error:
                if attempt == RETRIES:
                    raise TrialError(f'{error}, {RETRIES + 1} times: the trial is not '
                                     'counted') from None
                self.get_logger().warning(f'{error}: running the trial again with a fresh '
                                          'handshake')
        trial = evaluate_recorded(setup, ran.states, ran.commands, ran.reason, ran.true_states)
        self._last = Recorded(setup, ran.states, ran.true_states, ran.commands, ran.clock,
                              ran.diagnostics, trial)
        return trial

    # Recording -----------------------------------------------------------------------------

    def recordings(self, folder):
        """The trials keeper of the recordings in `folder` (fjr_dlcc.resume.RecordedTrials).

        run_trial runs the trial its `load` was last asked for; its `save` records it.
        """
        self._trials = RecordedTrials(folder, self.record, self._stale)
        return self._trials

    def _stale(self, path):
        self.get_logger().warning(f'{path} is not a complete trial with a verdict (an '
                                  'interfered trial?): it is run again and replaced')

    def record(self, record, path):
        """Write the last trial's rosbag2 recording `path`, its verdict and reproduction data."""
        self.activity = (f'after trial {record.index} of {record.trial.method} (setting up the '
                         'next trial, or writing the summary and report)')
        outcome, status = verdict_data(record)
        key = TrialKey(record.trial.method, record.index, record.payload, record.draw)
        custom = reproduction_data(self._last.setup, self._last.trial, key, record.purpose)
        write_trial(path, self._last, custom, outcome, status, self._deferred)

    def record_interfered(self, ran, why, count, shown):
        """Record the trial being run as interfered (no verdict); returns its path."""
        setup, key = self._setup, self._trials.current
        trial = evaluate_recorded(setup, ran.states, ran.commands, ran.reason, ran.true_states)
        recorded = Recorded(setup, ran.states, ran.true_states, ran.commands, ran.clock,
                            ran.diagnostics, trial)
        path = self._trials.path(key)
        outcome, status = interference_data(why, count, shown)
        write_trial(path, recorded, reproduction_data(setup, trial, key, ''), outcome, status,
                    self._deferred)
        return path

    # The study -----------------------------------------------------------------------------

    def run_study(self):
        """The whole study; returns the summary dict."""
        sections = config_sections_from_parameters(self, tuple(SECTIONS), self._defaults)
        config = replace(self._defaults, **sections)
        out = self.get_parameter('out').value or f'results/{config.study.name}'
        self._folder, removed, lock = prepare_study_folder(
            self.get_parameter('bags').value, config, self.get_parameter('fresh').value)
        with lock:  # no other study writes into the folder while this one runs
            for path in removed:
                self.get_logger().info(f'removed {path}')
            self.activity = 'while waiting for the plant and controller'
            self.wait_for_nodes()
            self.get_logger().info(
                f'study {config.study.name}: {", ".join(config.study.methods)}')
            summary = run_and_report(config, out, runner=self.run_trial,
                                     trials=self.recordings(self._folder),
                                     show_progress=self.get_parameter('progress').value,
                                     fresh=self.get_parameter('fresh').value)
            print_table(summary)
            if self._trials.reused:
                self.get_logger().info(
                    f'{self._trials.reused} trial(s) reused from {self._folder}')
            print(f'recordings: {self._folder}/   report: {Path(out) / "report.md"}')
            return summary


def main(args=None):
    """`ros2 run fjr dlcc`: run the study over the plant and controller nodes, then exit."""
    ensure_localhost_discovery()
    interruption = Interruption()
    interruption.install()
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    node = spinner = None
    executor = SingleThreadedExecutor()
    code = 0
    try:
        node = SupervisorNode(interruption)
        executor.add_node(node)
        spinner = threading.Thread(target=executor.spin, name='dlcc-executor')
        spinner.start()
        node.run_study()
    except Interrupted as stop:
        interruption.hold()
        what = node.activity if node is not None else 'while starting'
        resume = ('; rerun the same command to resume'
                  if node is not None and node._folder is not None else '')
        rclpy.logging.get_logger('dlcc').error(
            f'interrupted by {stop} {what}: an unfinished trial is not recorded{resume}')
        code = 128 + stop.signum
    except (ConfigError, PathError, InvalidParameterTypeException,
            InvalidParameterValueException) as error:
        rclpy.logging.get_logger('dlcc').fatal(f'bad configuration: {error}')
        code = 2
    except (StudyFolderError, OutputFolderError) as error:
        rclpy.logging.get_logger('dlcc').fatal(str(error))
        code = 2
    except (TrialError, CallError, OSError) as error:
        rclpy.logging.get_logger('dlcc').error(str(error))
        code = 1
    finally:
        interruption.hold()
        executor.shutdown()
        if spinner is not None:
            spinner.join()
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    sys.exit(code)


if __name__ == '__main__':
    main()
