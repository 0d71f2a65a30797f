"""The controller on the wall clock against a 1 kHz arm: latency and states not answered in time.

    python bench/hardware_timing.py                 # 60 s idle, cores kept awake, CPU hog
    python bench/hardware_timing.py --seconds 20 --conditions idle,awake,idle,awake
    python bench/hardware_timing.py --seconds 20 --conditions idle,idle --echo

Builds the package (as run.sh does, bench/ros_speed.py's helpers), then per condition starts
fjr's emulated arm (`ros2 run fjr plant` in mode free: a simulated arm stepped at 1 kHz on the
wall clock, publishing /joint_states stamped by its clock) and fjr's controller in hardware
mode holding it (what it does before and after a run on a real arm: the same law, every
state), for --seconds, and reads the controller's own timing status (fjr_controller.timing, on
/diagnostics): states per second, the latency from a state's stamp to its command leaving
(p50, p99, max), the part of it spent in the controller (received → sent), the arrival split at
the middleware's timestamps (sent, transport, handoff: fjr_controller.timing), the states not
answered within their period, late and duplicated states. Beside them, what the controller is
not answerable for: how late the emulated arm sent its states after their stamps (its own
`timing` status: `arm_*`, counted from the controller's first command), and, just before each
condition starts its nodes, how late this machine wakes a lone real-time thread
(bench/host_wakeup.py, --host-seconds: `host_*`), the floor under any loop here. Conditions,
side by side in one run: `idle`; `awake`, the cores kept from halting as
`launch_hardware --keep-cores-awake` does (fjr_sim.cores_awake: an idle-priority spinner per
core, PM QoS); `hog`, one busy-looping process per core at normal priority. Spinners and hogs
are ended by pid after. DDS stays on this host; every process it starts is stopped.

`--echo`: per condition, after the controller, the emulated arm again for --seconds, answered
by bench/c_echo.py (a C thread that answers each state at once with zero torques, no
interpreter, no law: `echo_*`), and the ratio of its latency p99 to the controller's: the
floor under any controller on this machine, and how far fjr's is above it.
"""

import argparse
import contextlib
import json
import os
from pathlib import Path
import subprocess
import sys
import tempfile
import time

os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'  # before rclpy can load
REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))
sys.path.insert(0, str(REPO / 'bench'))

from ros_speed import build_workspace, workspace_environment  # noqa: E402

from fjr_dlcc.launch_study import start, stop  # noqa: E402  (no rclpy at import)
from fjr_sim.cores_awake import CoresAwake  # noqa: E402
from fjr_sim.realtime import make_realtime  # noqa: E402

PAPER = REPO / 'config' / 'paper.yaml'
ECHO_FIGURES = tuple(f'echo_{name}' for name in (
    'states', 'realtime', 'latency_p50_ms', 'latency_p99_ms', 'latency_max_ms', 'arrival_p50_ms',
    'arrival_p99_ms', 'sent_p99_ms', 'transport_p50_ms', 'transport_p99_ms', 'handoff_p50_ms',
    'handoff_p99_ms', 'processing_p50_ms', 'processing_p99_ms', 'unanswered_share'))
FIGURES = ('states', 'rate_hz', 'latency_p50_ms', 'latency_p99_ms', 'latency_max_ms',
           'arrival_p50_ms', 'arrival_p99_ms', 'sent_p50_ms', 'sent_p99_ms', 'transport_p50_ms',
           'transport_p99_ms', 'handoff_p50_ms', 'handoff_p99_ms', 'processing_p50_ms',
           'processing_p99_ms',
           'unanswered_share', 'late_states', 'duplicated_states', 'arm_sent_late_p50_ms',
           'arm_sent_late_p99_ms', 'arm_sent_after_period_share', 'host_late_p50_ms',
           'host_late_p99_ms', 'host_late_p999_ms', 'host_over_0.5ms_share')


def timing_status(domain, seconds):
    """The controller's timing (values) over `seconds` [s] once states flow.

    When its first timing status counts states, the controller is reset (its figures start
    again: everything before was start-up); the figures are its last status after `seconds`,
    with the emulated arm's last one (`arm_` before its keys).
    """
    from diagnostic_msgs.msg import DiagnosticArray
    import rclpy
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from std_srvs.srv import Trigger

    context = Context()
    rclpy.init(context=context, domain_id=domain)
    node = rclpy.create_node('fjr_timing_bench', context=context)
    statuses, arm = [], []

    def heard(array):
        for status in array.status:
            values = {kv.key: kv.value for kv in status.values}
            if values.get('event') != 'timing':
                continue
            if status.name == 'fjr/controller':
                statuses.append(values)
            elif status.name == 'fjr/plant':
                arm.append(values)

    node.create_subscription(DiagnosticArray, '/diagnostics', heard, 100)
    reset = node.create_client(Trigger, '/controller/reset')
    executor = SingleThreadedExecutor(context=context)
    executor.add_node(node)

    def spin_until(done, timeout):
        deadline = time.monotonic() + timeout
        while not done() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
        return done()

    try:
        if not spin_until(lambda: any(int(v['states']) > 100 for v in statuses), 120.0):
            raise RuntimeError('no states reached the controller within 120 s')
        future = reset.call_async(Trigger.Request())
        spin_until(future.done, 30.0)
        statuses.clear()
        spin_until(lambda: False, seconds)
        final = [v for v in statuses if v.get('final') == 'false']
        return {**(final[-1] if final else {}),
                **{f'arm_{k}': v for k, v in (arm[-1] if arm else {}).items()}}
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=context)


def measure_echo(env, domain, seconds):
    """The emulated arm answered by bench/c_echo.py for `seconds`: its figures, `echo_` before."""
    env = dict(env, ROS_DOMAIN_ID=str(domain))
    arm = start('plant', ['--params-file', str(PAPER), '-p', 'use_sim_time:=false', '-p',
                          'mode:=free', '-p', 'command_timeout:=0.1'], env, no_stdin=True,
                realtime=True)
    try:
        done = subprocess.run([sys.executable, str(REPO / 'bench' / 'c_echo.py'), '--seconds',
                               str(seconds), '--joints', '2', '--period-ns', '1000000'],
                              env=env, check=True, capture_output=True, text=True,
                              preexec_fn=make_realtime)  # all of it, as the controller's
    finally:
        stop(arm)
    return {f'echo_{k}': f'{v:.4g}' if isinstance(v, float) else str(v)
            for k, v in json.loads(done.stdout.splitlines()[-1]).items()}


def measure(env, domain, seconds):
    """Run the emulated arm and the holding controller `seconds`; the last timing figures."""
    env = dict(env, ROS_DOMAIN_ID=str(domain))
    common = ['--params-file', str(PAPER), '-p', 'use_sim_time:=false']
    arm = start('plant', [*common, '-p', 'mode:=free', '-p', 'command_timeout:=0.1'], env,
                no_stdin=True, realtime=True)
    controller = start('controller', [*common, '-p', 'reference:=hold', '-p', 'hardware:=true'],
                       env, no_stdin=True, realtime=True)
    try:
        return timing_status(domain, seconds)
    finally:
        stop(controller)
        stop(arm)


CONDITIONS = ('idle', 'awake', 'hog')


@contextlib.contextmanager
def load(condition):
    """The machine as `condition` (CONDITIONS) has it, while held."""
    if condition == 'awake':
        with CoresAwake():
            yield
        return
    hogs = ([subprocess.Popen([sys.executable, '-c', 'while True: pass'])
             for _ in range(os.cpu_count())] if condition == 'hog' else [])
    try:
        yield
    finally:
        for hog in hogs:
            hog.kill()
            hog.wait()


def conditions(text):
    """--conditions: names of CONDITIONS, comma-separated."""
    names = text.split(',')
    unknown = [n for n in names if n not in CONDITIONS]
    if unknown:
        raise argparse.ArgumentTypeError(f'{unknown[0]!r} is not one of {", ".join(CONDITIONS)}')
    return names


def host_wakeups(seconds):
    """bench/host_wakeup.py's figures over `seconds` [s], keys with `host_` before them."""
    done = subprocess.run([sys.executable, str(REPO / 'bench' / 'host_wakeup.py'), '--seconds',
                           str(seconds), '--json'], check=True, capture_output=True, text=True)
    return {f'host_{k}': f'{v:.4g}' if isinstance(v, float) else str(v)
            for k, v in json.loads(done.stdout).items()}


def main(argv=None):
    """Print the timing figures under each condition."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--seconds', type=float, default=60.0, help='per condition [s]')
    parser.add_argument('--conditions', type=conditions, default=list(CONDITIONS),
                        help=f'comma-separated, run in this order, repeats allowed (of '
                             f'{", ".join(CONDITIONS)})')
    parser.add_argument('--host-seconds', type=float, default=10.0,
                        help="the machine's own wake-ups before each condition [s]")
    parser.add_argument('--echo', action='store_true',
                        help='per condition, the arm answered by bench/c_echo.py as well: the '
                             'floor under a controller here (`echo_`)')
    parser.add_argument('--domain', type=int, default=150 + os.getpid() % 80)
    args = parser.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix='fjr-timing-') as top:
        top = Path(top)
        build_workspace(top)
        env = workspace_environment(top, args.domain)
        os.environ.update(env)  # the ament index of this process too (executable lookups)
        results = {}
        for k, condition in enumerate(args.conditions):
            label = condition + (f' {args.conditions[:k].count(condition) + 1}'
                                 if args.conditions.count(condition) > 1 else '')
            with load(condition):
                host = host_wakeups(args.host_seconds)
                results[label] = {**measure(env, args.domain, args.seconds), **host}
                if args.echo:
                    results[label].update(measure_echo(env, args.domain, args.seconds))
                    ratio = (float(results[label]['echo_latency_p99_ms'])
                             / float(results[label]['latency_p99_ms']))
                    results[label]['echo_over_fjr_latency_p99'] = f'{ratio:.3g}'
    print(f'\nthe controller at 1 kHz against the emulated arm, {args.seconds:g} s each')
    print('| figure | ' + ' | '.join(results) + ' |')
    print('|---|' + '---:|' * len(results))
    shown = FIGURES + ((*ECHO_FIGURES, 'echo_over_fjr_latency_p99') if args.echo else ())
    for figure in shown:
        print(f'| {figure} | ' + ' | '.join(r.get(figure, '-') for r in results.values()) + ' |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
