"""Run the DLCC study over ROS 2: the plant, controller and supervisor as three processes.

    python -m fjr_dlcc.launch_study --config config/paper.yaml --out results/paper --bags bags

What `ros2 launch fjr study.launch.py` does with a full ROS 2 install (launch/), for machines
that have only the Python wheels: each executable is resolved through the ament index exactly as
`ros2 run fjr <exe>` does (`<prefix of fjr>/lib/fjr/<exe>`), started with the same parameters
file, and stopped when the supervisor exits; the exit code is the supervisor's.

The bags and report folders are checked before anything starts (fjr_dlcc.resume,
fjr_dlcc.store): a folder another study holds, or one of another study's fingerprint without
`--fresh`, is refused, naming the holder's pid or what differs. While the study runs, every
process is watched: one that exits, or stays stopped (SIGSTOP) for STOPPED_S, ends the study,
named with how it ended (`plant killed by SIGKILL`); the supervisor, told by SIGTERM, names the
trial it interrupted. SIGINT, SIGTERM and SIGHUP to this process end the study the same way
(the supervisor gets the same signal). Every process is gone within STOP_S of wall time.

Exit codes: the supervisor's (0 done, 1 a trial could not be run, 2 bad configuration or bags
folder), 1 if a process of the study died or stopped, 128 + n if this process got signal n.
"""

import argparse
from contextlib import contextmanager
import ctypes
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile
import time

from fjr_dlcc.domain_lock import DomainInUseError, domain_claim
from fjr_dlcc.resume import StudyFolderError, check_study_folder
from fjr_dlcc.store import check_folder
from fjr_sim.params import ConfigError, default_config_path, load_config, params_document
from fjr_sim.params_yaml import dump_yaml
from fjr_sim.realtime import make_realtime

DISCOVERY_RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PR_SET_PDEATHSIG = 1
POLL_S = 0.05  # how often the processes are looked at [s]
STOPPED_S = 1.0  # a process stopped (state T) this long counts as not answering [s]
STOP_S = (2.0, 0.5, 1.0)  # waits after the first signal, SIGTERM and SIGKILL when stopping [s]
SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class ExecutableNotFoundError(LookupError):
    """`fjr` is not in the ament index, or lacks an executable."""


def executable(name, package='fjr'):
    """Path of `ros2 run <package> <name>`: <package prefix>/lib/<package>/<name>."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix

    try:
        prefix = get_package_prefix(package)
    except (PackageNotFoundError, OSError) as error:
        raise ExecutableNotFoundError(
            f'package {package!r} is not in the ament index ({error}); build it with colcon '
            'and add its install prefix to AMENT_PREFIX_PATH (bash run.sh study does both)'
        ) from None
    path = Path(prefix) / 'lib' / package / name
    if not os.access(path, os.X_OK):
        raise ExecutableNotFoundError(f'no executable {path}')
    return path


def _die_with_parent():
    """Child processes get SIGTERM if this runner dies, so no node is left behind."""
    libc = ctypes.CDLL(None, use_errno=True)
    libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


def _realtime_child():
    """_die_with_parent, and SCHED_FIFO for the whole process where allowed (as `chrt -f`)."""
    _die_with_parent()
    make_realtime()  # not allowed: the child says so itself (fjr_sim.realtime)


def start(name, ros_args, env, no_stdin=False, realtime=False):
    """Start `ros2 run fjr <name> --ros-args …` (reading this process's stdin unless told).

    `realtime`: every thread of it under SCHED_FIFO (fjr_sim.realtime), where allowed: a
    control loop on the wall clock.
    """
    return subprocess.Popen([str(executable(name)), '--ros-args', *ros_args], env=env,
                            preexec_fn=_realtime_child if realtime else _die_with_parent,
                            stdin=subprocess.DEVNULL if no_stdin else None)


def stop(process, timeout=5.0):
    """SIGINT (as Ctrl-C in a launch), then SIGTERM, then SIGKILL."""
    stop_all([process], (timeout, timeout, timeout))


def stop_all(processes, waits=STOP_S, first=None):
    """End every process: `first` signal (else SIGINT), then SIGTERM, then SIGKILL.

    `first` maps a process to the signal it gets first. A stopped process is continued after
    each signal, so that it can handle it. `waits` [s] follow each round; all at once.
    """
    first = first or {}
    for round_, wait in enumerate(waits):
        running = [p for p in processes if p.poll() is None]
        for process in running:
            signum = ((first.get(process, signal.SIGINT), signal.SIGTERM, signal.SIGKILL)
                      [round_])
            try:
                process.send_signal(signum)
                process.send_signal(signal.SIGCONT)
            except ProcessLookupError:
                pass
        deadline = time.monotonic() + wait
        while running and time.monotonic() < deadline:
            running = [p for p in running if p.poll() is None]
            time.sleep(0.01)


def how_it_ended(returncode):
    """'exited with code 2' or 'killed by SIGKILL' of a Popen returncode."""
    if returncode < 0:
        try:
            return f'killed by {signal.Signals(-returncode).name}'
        except ValueError:
            return f'killed by signal {-returncode}'
    return f'exited with code {returncode}'


def is_stopped(pid):
    """Whether process `pid` is stopped (state T: SIGSTOP, SIGTSTP), from /proc."""
    try:
        stat = Path(f'/proc/{pid}/stat').read_text()
    except OSError:
        return False
    return stat.rpartition(')')[2].split()[0] == 'T'


class Signalled:
    """The first of SIGINT, SIGTERM, SIGHUP this process gets (handlers only note it)."""

    def __init__(self):
        self.signum = None
        for signum in SIGNALS:
            signal.signal(signum, self._note)

    def _note(self, signum, frame):
        if self.signum is None:
            self.signum = signum


def watch(named, supervisor, signalled):
    """Until the supervisor exits, a process dies or stops, or a signal came; returns code.

    `named` maps each Popen to its name. Prints what ended the study unless it is the
    supervisor's own exit.
    """
    stopped_since = {}
    while signalled.signum is None:
        code = supervisor.poll()
        if code is not None:
            if code < 0:
                print(f'error: dlcc {how_it_ended(code)} (pid {supervisor.pid}); the study '
                      'is stopped', file=sys.stderr, flush=True)
                return 1
            return code
        now = time.monotonic()
        for process, name in named.items():
            if process is not supervisor and process.poll() is not None:
                print(f'error: {name} {how_it_ended(process.returncode)} (pid {process.pid}); '
                      'the study is stopped', file=sys.stderr, flush=True)
                return 1
            if not is_stopped(process.pid):
                stopped_since.pop(process, None)
            elif now - stopped_since.setdefault(process, now) >= STOPPED_S:
                print(f'error: {name} is stopped (SIGSTOP?) for {STOPPED_S:g} s (pid '
                      f'{process.pid}); the study is stopped', file=sys.stderr, flush=True)
                return 1
        time.sleep(POLL_S)
    name = signal.Signals(signalled.signum).name
    print(f'interrupted by {name}: stopping the study (the supervisor names the trial)',
          file=sys.stderr, flush=True)
    return 128 + signalled.signum


def main(argv=None):
    """Start plant and controller, run the supervisor to its end, stop everything."""
    parser = argparse.ArgumentParser(prog='python -m fjr_dlcc.launch_study', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', action='append',
                        help='ROS 2 parameters YAML (default: paper.yaml); again: overrides on '
                             'top, as for python -m fjr_dlcc.study')
    parser.add_argument('--out', default='', help='report folder (default results/<study>)')
    parser.add_argument('--bags', default='bags', help='recordings root (default bags)')
    parser.add_argument('--fresh', action='store_true',
                        help="start over: remove this study's recordings first (default: a "
                             'rerun reuses every trial already recorded); never those of a '
                             'study that is running')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    args = parser.parse_args(argv)
    signalled = Signalled()
    try:
        config = load_config(*(args.config or [default_config_path()]))
        check_study_folder(args.bags, config, args.fresh)
        check_folder(args.out or f'results/{config.study.name}', config, args.fresh)
        names = [executable(n) for n in ('plant', 'controller', 'dlcc')]
    except (ConfigError, StudyFolderError, OSError, ExecutableNotFoundError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    env = dict(os.environ)
    env.setdefault(DISCOVERY_RANGE, 'LOCALHOST')
    try:
        with domain_claim(), merged_params(config) as params:
            return run(args, names, env, ['--params-file', params, '-p', 'use_sim_time:=true'],
                       signalled)
    except (DomainInUseError, ValueError) as error:  # ValueError: ROS_DOMAIN_ID not a number
        print(f'error: {error}', file=sys.stderr)
        return 2


@contextmanager
def merged_params(config):
    """A parameters file of the whole Config (overlays merged, robot.urdf absolute).

    Removed after the block: a node reads several --params-file key by key, which cannot
    replace a section as an overlay of fjr_sim.params.load_config may.
    """
    fd, path = tempfile.mkstemp(prefix='fjr-params-', suffix='.yaml')
    try:
        with os.fdopen(fd, 'w', encoding='utf-8') as f:
            f.write(dump_yaml(params_document(config), sort_keys=False))
        yield path
    finally:
        os.unlink(path)


def run(args, names, env, common, signalled):
    """Start the three processes with parameters `common`, watch them; the exit code."""
    print(f'starting {", ".join(str(n) for n in names)} ({DISCOVERY_RANGE}='
          f'{env[DISCOVERY_RANGE]}, ROS_DOMAIN_ID={env.get("ROS_DOMAIN_ID", "0")})', flush=True)
    named = {}
    supervisor = None
    code = 0
    try:
        # Under the progress bar the nodes log warnings only: their lines would break its line.
        nodes = common + ([] if args.no_progress else ['--log-level', 'warn'])
        named[start('plant', nodes, env)] = 'plant'
        named[start('controller', nodes, env)] = 'controller'
        options = ['-p', f'bags:={args.bags}', '-p', f'fresh:={str(args.fresh).lower()}',
                   '-p', f'progress:={str(not args.no_progress).lower()}']
        if args.out:
            options += ['-p', f'out:={args.out}']
        if signalled.signum is None:
            supervisor = start('dlcc', [*common, *options], env)
            named[supervisor] = 'dlcc'
            code = watch(named, supervisor, signalled)
        else:
            code = 128 + signalled.signum
    finally:
        # The supervisor first hears the signal this process got (SIGTERM if a node failed).
        first = {supervisor: signal.Signals(signalled.signum or signal.SIGTERM)}
        stop_all(list(named), first=first)
    return code


if __name__ == '__main__':
    sys.exit(main())
