"""Fixtures of the tests that run fjr over ROS 2: a colcon-built workspace, a domain, nodes.

* `ros_workspace` (session): `colcon build` of this repository into a temporary workspace, its
  environment as `source install/setup.bash` leaves it (plus the venv's own ament prefix), and
  the node executables resolved through the ament index exactly as `ros2 run fjr <exe>` does.
* `ros_domain_id` (session): a ROS_DOMAIN_ID in 10…100 that no other test run on this machine
  holds (an exclusive flock on /tmp/fjr_ros_domain_<id>.lock while the session lasts), no
  launcher runs in (they hold that lock shared: fjr_dlcc.domain_lock), that is not the
  caller's own ROS_DOMAIN_ID, and in which no node of anyone else is seen.
* `ros_env`: the environment of every process the ROS tests start (workspace, domain,
  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST, unbuffered logs).
* `ros_nodes`: starts node executables in their own process groups and always stops them
  (SIGINT, then SIGTERM, then SIGKILL), asserting that no process of theirs remains.
* `ros_probe`: a test-side rclpy node in its own context, spun from the test's thread.

rclpy is imported inside the fixtures only: the pure tests load conftest.py, and with it this
module, without loading ROS.
"""

import atexit
from contextlib import contextmanager
from dataclasses import dataclass, field
import errno
import fcntl
import json
import os
from pathlib import Path
import shutil
import signal
import subprocess
import sys
import time

import pytest

from fjr_dlcc.domain_lock import HELD_ENV
from fjr_dlcc.domain_lock import LOCK_PATTERN as DOMAIN_LOCK

REPO = Path(__file__).resolve().parent.parent
PAPER_YAML = REPO / 'config' / 'paper.yaml'
PACKAGE = 'fjr'
EXECUTABLES = ('plant', 'controller', 'dlcc', 'dlcc_hardware', 'state_publisher')
DISCOVERY_RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
LOCALHOST = 'LOCALHOST'
DOMAIN_IDS = range(10, 101)
LOCK_PATTERN = DOMAIN_LOCK  # launchers hold it shared: their domain is skipped
BUILD_TIMEOUT_S = 300
STOP_TIMEOUT_S = 5.0
DOMAIN_CHECK_S = 1.5  # how long a candidate domain is watched for other nodes [s]
# Variables that could carry DDS traffic off this host or into another ROS graph.
NOT_INHERITED = ('ROS_STATIC_PEERS', 'ROS_LOCALHOST_ONLY', 'ROS_DISCOVERY_SERVER',
                 'FASTRTPS_DEFAULT_PROFILES_FILE', 'FASTDDS_DEFAULT_PROFILES_FILE')


def report(config, text):
    """Write a line to the terminal now, also under output capture (measured numbers)."""
    reporter = config.pluginmanager.get_plugin('terminalreporter')
    capture = config.pluginmanager.get_plugin('capturemanager')
    if reporter is None:
        return
    if capture is None:
        reporter.write_line(text)
        return
    with capture.global_and_fixture_disabled():
        reporter.write_line(text)


# -- the workspace -------------------------------------------------------------------------------

@dataclass(frozen=True)
class Workspace:
    """A colcon workspace holding the built package, and how a shell that sourced it looks."""

    root: Path
    install: Path  # colcon --install-base (isolated layout: <install>/fjr is the prefix)
    build_seconds: float  # wall time of `colcon build`
    env: dict  # os.environ after `source <install>/setup.bash`, venv prefix appended
    resolved: dict  # what the ament index gives in `env`: prefix, executables, modules, config

    @property
    def prefix(self):
        """The package's install prefix, <install>/fjr."""
        return self.install / PACKAGE

    def executable(self, name):
        """`ros2 run fjr <name>` as the ament index resolved it in the workspace's env."""
        return Path(self.resolved['executables'][name])


def colcon_command():
    """The venv's colcon (beside this interpreter), else the one on PATH."""
    beside = Path(sys.executable).parent / 'colcon'
    if beside.exists():
        return str(beside)
    found = shutil.which('colcon')
    if found is None:
        pytest.skip('colcon is not installed (pip install colcon-common-extensions)')
    return found


def colcon(root, verb, *args, timeout=BUILD_TIMEOUT_S):
    """Run `colcon --log-base <root>/log <verb> --base-paths <repo> …` in `root`."""
    command = [colcon_command(), '--log-base', str(root / 'log'), verb, '--base-paths', str(REPO),
               '--build-base', str(root / 'build'), '--install-base', str(root / 'install'),
               *args]
    return subprocess.run(command, cwd=root, capture_output=True, text=True, timeout=timeout,
                          env=dict(os.environ, PYTHONDONTWRITEBYTECODE='1'))


def sourced_env(setup_bash, base):
    """`base` as a bash that ran `source <setup_bash>` leaves it (changed variables only)."""
    shell = subprocess.run(['bash', '-c', 'source "$1" >/dev/null && env -0', 'bash',
                            str(setup_bash)], env=base, capture_output=True, timeout=60)
    assert shell.returncode == 0, f'sourcing {setup_bash} failed: {shell.stderr.decode()}'
    env = dict(base)
    for item in shell.stdout.split(b'\0'):
        name, sep, value = item.decode().partition('=')
        if sep and name not in ('_', 'SHLVL', 'PWD', 'OLDPWD') and base.get(name) != value:
            env[name] = value
    return env


def with_venv_prefix(env):
    """AMENT_PREFIX_PATH with this venv's prefix appended: the ROS wheels' own ament index."""
    paths = [p for p in env.get('AMENT_PREFIX_PATH', '').split(os.pathsep) if p]
    if sys.prefix not in paths:
        paths.append(sys.prefix)
    return dict(env, AMENT_PREFIX_PATH=os.pathsep.join(paths))


RESOLVE = """
import json, sys
import ament_index_python, fjr_controller, fjr_dlcc, fjr_sim
from ament_index_python.packages import get_package_prefix, get_package_share_directory
from fjr_dlcc.launch_study import executable
from fjr_sim.params import default_config_path
print(json.dumps({
    'prefix': get_package_prefix('fjr'),
    'share': get_package_share_directory('fjr'),
    'executables': {n: str(executable(n)) for n in sys.argv[1:]},
    'modules': {m.__name__: m.__file__ for m in (fjr_sim, fjr_controller, fjr_dlcc)},
    'config': str(default_config_path()),
}))
"""


def resolve_in(env, cwd):
    """Package prefix, executables, module files and default config as `env` resolves them."""
    result = subprocess.run([sys.executable, '-c', RESOLVE, *EXECUTABLES], env=env,
                            cwd=cwd, capture_output=True, text=True, timeout=60)
    assert result.returncode == 0, f'resolving fjr in the workspace failed:\n{result.stderr}'
    return json.loads(result.stdout)


def build_workspace(root, *args):
    """`colcon build` of this repository into `root`; the Workspace, or a failed assertion."""
    root.mkdir(parents=True, exist_ok=True)
    start = time.monotonic()
    build = colcon(root, 'build', '--event-handlers', 'console_direct-', *args)
    seconds = time.monotonic() - start
    assert build.returncode == 0, (
        f'colcon build failed ({build.returncode}):\n{build.stdout}\n{build.stderr}')
    install = root / 'install'
    base = {k: v for k, v in os.environ.items() if k not in NOT_INHERITED}
    env = with_venv_prefix(sourced_env(install / 'setup.bash', base))
    return Workspace(root, install, seconds, env, resolve_in(env, root))


@pytest.fixture(scope='session')
def ros_workspace(tmp_path_factory, pytestconfig):
    """The package built once per test session (plain install: the files a release installs)."""
    workspace = build_workspace(tmp_path_factory.mktemp('colcon_ws'))
    report(pytestconfig, f'\ncolcon build of fjr: {workspace.build_seconds:.1f} s '
                         f'into {workspace.install}')
    return workspace


# -- a private ROS domain ------------------------------------------------------------------------

@contextmanager
def localhost_dds():
    """Set os.environ for DDS on this host only while the block runs, then restore it."""
    saved = {k: os.environ.get(k) for k in (DISCOVERY_RANGE, *NOT_INHERITED)}
    os.environ[DISCOVERY_RANGE] = LOCALHOST
    for variable in NOT_INHERITED:
        os.environ.pop(variable, None)
    try:
        yield
    finally:
        for variable, value in saved.items():
            if value is None:
                os.environ.pop(variable, None)
            else:
                os.environ[variable] = value


def nodes_in_domain(domain, wait=DOMAIN_CHECK_S):
    """Names of ROS nodes that other processes run in `domain` (as seen within `wait` s)."""
    import rclpy
    from rclpy.context import Context

    name = f'fjr_domain_check_{os.getpid()}'
    with localhost_dds():
        context = Context()
        rclpy.init(context=context, domain_id=domain)
        try:
            node = rclpy.create_node(name, context=context)
            try:
                deadline = time.monotonic() + wait
                while True:
                    others = sorted({n for n, _ in node.get_node_names_and_namespaces()
                                     if n != name})
                    if others or time.monotonic() >= deadline:
                        return others
                    time.sleep(0.1)
            finally:
                node.destroy_node()
        finally:
            rclpy.try_shutdown(context=context)


def claim_domain(ids=DOMAIN_IDS, pattern=LOCK_PATTERN, in_use=nodes_in_domain):
    """(domain id, open lock file) of the first id no other test run holds and nobody uses.

    A test run holds an exclusive flock on the id's lock file; a domain whose graph already has
    nodes (a process that did not take the lock) is skipped too.
    """
    busy = {}
    own = os.environ.get('ROS_DOMAIN_ID', '')  # the caller's own graph (a robot, a study)
    for domain in ids:
        if own == str(domain):
            continue
        lock = open(pattern.format(domain), 'a')  # held for the session
        try:
            fcntl.flock(lock, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as error:
            lock.close()
            if error.errno in (errno.EAGAIN, errno.EACCES, errno.EWOULDBLOCK):
                continue
            raise
        others = in_use(domain)
        if not others:
            return domain, lock
        busy[domain] = others
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()
    pytest.fail(f'every ROS domain id in {ids.start}…{ids.stop - 1} is held by another test '
                f'run or in use (nodes seen: {busy})')


@pytest.fixture(scope='session')
def ros_domain_id():
    """A ROS_DOMAIN_ID no other test run on this machine uses while this session lasts."""
    domain, lock = claim_domain()
    try:
        yield domain
    finally:
        fcntl.flock(lock, fcntl.LOCK_UN)
        lock.close()


def node_env(workspace, domain_id, log_dir):
    """Environment of a process the ROS tests start: DDS on this host, in the private domain."""
    env = {k: v for k, v in workspace.env.items() if k not in NOT_INHERITED}
    env.update({
        'ROS_DOMAIN_ID': str(domain_id),
        HELD_ENV: str(domain_id),  # this test run holds it: its launchers need not claim it
        DISCOVERY_RANGE: LOCALHOST,
        'ROS_LOG_DIR': str(log_dir),
        'RCUTILS_LOGGING_BUFFERED_STREAM': '0',
        'RCUTILS_COLORIZED_OUTPUT': '0',
        'PYTHONUNBUFFERED': '1',
        'MPLBACKEND': 'Agg',
    })
    return env


@pytest.fixture
def ros_env(ros_workspace, ros_domain_id, tmp_path):
    """node_env of this test (node logs under tmp_path/ros_log)."""
    return node_env(ros_workspace, ros_domain_id, tmp_path / 'ros_log')


# -- node processes ------------------------------------------------------------------------------

_LIVE_GROUPS = set()


def group_exists(pgid):
    """Whether any process is left in process group `pgid`."""
    try:
        os.killpg(pgid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def stop_group(popen, timeout=STOP_TIMEOUT_S):
    """Stop the process group led by `popen`: SIGINT, then SIGTERM, then SIGKILL.

    Returns the signal that ended it (None if it had already exited). The leader is reaped.
    """
    pgid = popen.pid
    used = None
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if popen.poll() is not None and not group_exists(pgid):
            break
        try:
            os.killpg(pgid, sig)
        except ProcessLookupError:
            break
        used = sig
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if popen.poll() is not None and not group_exists(pgid):
                break
            time.sleep(0.02)
    popen.poll()
    _LIVE_GROUPS.discard(pgid)
    return used


def start_in_own_group(command, env, cwd, stdout_path, stderr_path):
    """Popen of `command` in a new session (its own process group), output into two files."""
    with open(stdout_path, 'wb') as out, open(stderr_path, 'wb') as err:
        popen = subprocess.Popen(command, env=env, cwd=cwd, stdin=subprocess.DEVNULL,
                                 stdout=out, stderr=err, start_new_session=True)
    _LIVE_GROUPS.add(popen.pid)
    return popen


@atexit.register
def _kill_leftovers():
    """Last resort if a session ends without its finalizers (e.g. a second Ctrl-C)."""
    for pgid in list(_LIVE_GROUPS):
        try:
            os.killpg(pgid, signal.SIGKILL)
        except ProcessLookupError:
            pass


@dataclass
class NodeProcess:
    """One started executable: its Popen, where its output goes, how it was stopped."""

    name: str
    command: list
    popen: subprocess.Popen
    stdout_path: Path
    stderr_path: Path
    stopped_by: object = None  # the signal that stopped it, None if it exited by itself

    @property
    def pid(self):
        """Process id (and process group id)."""
        return self.popen.pid

    def output(self):
        """Everything it wrote so far, stdout then stderr."""
        return (self.stdout_path.read_text(errors='replace')
                + self.stderr_path.read_text(errors='replace'))

    def wait_for_output(self, text, timeout=30.0):
        """Wait until `text` appears in its output; False on timeout or if it exited first."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if self.popen.poll() is not None:
                return text in self.output()
            time.sleep(0.05)
        return False

    def alive(self):
        """Whether it is still running."""
        return self.popen.poll() is None


@dataclass
class NodeProcesses:
    """Starts node executables of the built workspace; `stop_all` ends every one of them."""

    workspace: Workspace
    env: dict
    directory: Path
    started: list = field(default_factory=list)

    def start(self, name, *parameters, params_file=PAPER_YAML, env=None, unset=(),
              ros_args=()):
        """Start `ros2 run fjr <name> --ros-args --params-file … -p use_sim_time:=true -p …`.

        `parameters` are 'name:=value' strings; `env` entries replace the test's environment,
        `unset` names variables removed from it. Output goes to files under `directory`.
        """
        environment = dict(self.env, **(env or {}))
        for variable in unset:
            environment.pop(variable, None)
        command = [str(self.workspace.executable(name)), '--ros-args',
                   '--params-file', str(params_file), '-p', 'use_sim_time:=true']
        for parameter in parameters:
            command += ['-p', parameter]
        command += list(ros_args)
        self.directory.mkdir(parents=True, exist_ok=True)
        n = len(self.started)
        stdout_path = self.directory / f'{n:02d}_{name}.stdout'
        stderr_path = self.directory / f'{n:02d}_{name}.stderr'
        popen = start_in_own_group(command, environment, self.directory, stdout_path,
                                   stderr_path)
        process = NodeProcess(name, command, popen, stdout_path, stderr_path)
        self.started.append(process)
        return process

    def stop(self, process):
        """Stop one process (SIGINT, SIGTERM, SIGKILL); returns its exit code."""
        if process.popen.returncode is None or group_exists(process.pid):
            process.stopped_by = stop_group(process.popen)
        return process.popen.returncode

    def stop_all(self):
        """Stop every started process, newest first; the names of any whose group remains."""
        for process in reversed(self.started):
            self.stop(process)
        return [f'{p.name} (pid {p.pid})' for p in self.started if group_exists(p.pid)
                or p.popen.returncode is None]


@pytest.fixture
def ros_nodes(ros_workspace, ros_env, tmp_path):
    """Start node executables; at the end of the test they are stopped and none may remain."""
    nodes = NodeProcesses(ros_workspace, ros_env, tmp_path / 'nodes')
    try:
        yield nodes
    finally:
        remaining = nodes.stop_all()
    assert not remaining, f'node processes remain after SIGINT, SIGTERM, SIGKILL: {remaining}'


# -- the test-side node --------------------------------------------------------------------------

class Probe:
    """A node in its own rclpy context in this process; spun only from the calling thread."""

    def __init__(self, domain_id, name='fjr_test_probe'):
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy

        assert os.environ.get(DISCOVERY_RANGE) == LOCALHOST
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        try:
            self.node = rclpy.create_node(name, context=self.context)
            self.executor = SingleThreadedExecutor(context=self.context)
            self.executor.add_node(self.node)
        except BaseException:
            rclpy.try_shutdown(context=self.context)
            raise
        self.qos = QoSProfile(depth=10000, reliability=ReliabilityPolicy.RELIABLE)
        self._clients = {}
        self._collecting = {}  # topic: this node's subscriptions made by collect()

    def close(self):
        """Destroy the node and shut its context down."""
        import rclpy

        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)

    # Topics ------------------------------------------------------------------------------------

    def collect(self, topic, msg_type):
        """(subscription, list) that receives every message on `topic` while spinning."""
        received = []
        subscription = self.node.create_subscription(msg_type, topic, received.append, self.qos)
        self._collecting.setdefault(topic, []).append(subscription)
        return subscription, received

    def publisher(self, topic, msg_type):
        """A reliable publisher on `topic`."""
        return self.node.create_publisher(msg_type, topic, self.qos)

    # Spinning ----------------------------------------------------------------------------------

    def spin_until(self, predicate, timeout=10.0):
        """Spin until `predicate()` holds; returns whether it did within `timeout` [s]."""
        deadline = time.monotonic() + timeout
        while not predicate():
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            self.executor.spin_once(timeout_sec=min(0.05, remaining))
        return True

    def spin_for(self, seconds):
        """Spin for `seconds` of wall time."""
        self.spin_until(lambda: False, seconds)

    def wait_for_graph(self, publishers=None, subscribers=None, timeout=30.0, settle=0.5):
        """Wait until the named nodes publish and subscribe the given topics, then settle.

        `publishers` and `subscribers` map topics to node names, e.g. {'/clock': {'plant'}}, as
        this node's view of the graph shows them, and until this node's own `collect`
        subscriptions on those topics are matched with as many publishers (a message sent before
        would not reach them). The settle time lets DDS finish matching the endpoints it has
        discovered between the other nodes.
        """
        def nodes_on(info):
            return {endpoint.node_name for endpoint in info}

        def ready():
            return (all(set(names) <= nodes_on(self.node.get_publishers_info_by_topic(topic))
                        and all(s.get_publisher_count() >= len(names)
                                for s in self._collecting.get(topic, ()))
                        for topic, names in (publishers or {}).items())
                    and all(set(names) <= nodes_on(self.node.get_subscriptions_info_by_topic(
                        topic)) for topic, names in (subscribers or {}).items()))

        ok = self.spin_until(ready, timeout)
        if ok:
            self.spin_for(settle)
        return ok

    # Services ----------------------------------------------------------------------------------

    def call(self, srv_type, name, request=None, timeout=15.0):
        """Call service `name` and return its response (fails the test on timeout)."""
        client = self._clients.get(name)
        if client is None:
            client = self._clients[name] = self.node.create_client(srv_type, name)
        assert self.spin_until(client.service_is_ready, timeout), f'no service {name}'
        future = client.call_async(request if request is not None else srv_type.Request())
        assert self.spin_until(future.done, timeout), f'{name}: no answer within {timeout} s'
        return future.result()

    def trigger(self, name, timeout=15.0):
        """Call std_srvs/Trigger service `name`; (success, message)."""
        from std_srvs.srv import Trigger

        response = self.call(Trigger, name, timeout=timeout)
        return response.success, response.message

    def start_plant(self, node='plant', timeout=30.0):
        """`~/start` of the plant, again while it is not ready (endpoints not matched yet).

        (success, message) of the last call.
        """
        deadline = time.monotonic() + timeout
        while True:
            ok, message = self.trigger(f'/{node}/start')
            if ok or not message.startswith('not ready') or time.monotonic() > deadline:
                return ok, message
            self.spin_for(0.02)

    def set_parameters(self, node, parameters):
        """rcl_interfaces SetParameters on `/<node>/set_parameters`: one result per parameter.

        `parameters` maps names to values (rclpy infers the type; lists of floats are
        DOUBLE_ARRAY).
        """
        from rcl_interfaces.srv import SetParameters
        from rclpy.parameter import Parameter

        request = SetParameters.Request(parameters=[
            Parameter(k, value=v).to_parameter_msg() for k, v in parameters.items()])
        return self.call(SetParameters, f'/{node}/set_parameters', request).results

    def get_parameters(self, node, names):
        """Values of parameters `names` of `node` (rcl_interfaces GetParameters)."""
        from rcl_interfaces.srv import GetParameters
        from rclpy.parameter import parameter_value_to_python

        request = GetParameters.Request(names=list(names))
        values = self.call(GetParameters, f'/{node}/get_parameters', request).values
        return {n: parameter_value_to_python(v) for n, v in zip(names, values)}


@pytest.fixture
def ros_probe(ros_domain_id, monkeypatch):
    """A test-side node in the private domain (its own context, shut down after the test)."""
    monkeypatch.setenv(DISCOVERY_RANGE, LOCALHOST)
    for variable in NOT_INHERITED:
        monkeypatch.delenv(variable, raising=False)
    probe = Probe(ros_domain_id)
    try:
        yield probe
    finally:
        probe.close()


# -- helpers for ROS messages --------------------------------------------------------------------

def stamp_ns(stamp):
    """Integer nanoseconds of a builtin_interfaces/Time."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def plant_status(diagnostics, run_id, event):
    """The plant's `event` status (DiagnosticStatus, its values) of run `run_id`, or None."""
    for array in diagnostics:
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            if (status.name == 'fjr/plant' and values.get('run') == repr(run_id)
                    and values.get('event') == event):
                return status, values
    return None


def plant_end(diagnostics, run_id):
    """The plant's end-of-trial (DiagnosticStatus, its values) of run `run_id`, or None."""
    return plant_status(diagnostics, run_id, 'end')
