"""Run the DLCC study over ROS 2: the plant, controller and supervisor as three processes.

    python -m fjr_dlcc.launch_study --config config/paper.yaml --out results/paper --bags bags

What `ros2 launch fjr study.launch.py` does with a full ROS 2 install (launch/), for machines
that have only the Python wheels: each executable is resolved through the ament index exactly as
`ros2 run fjr <exe>` does (`<prefix of fjr>/lib/fjr/<exe>`), started with the same parameters
file, and stopped when the supervisor exits; the exit code is the supervisor's.
"""

import argparse
import ctypes
import os
from pathlib import Path
import signal
import subprocess
import sys

from fjr_sim.params import ConfigError, default_config_path, load_config

DISCOVERY_RANGE = 'ROS_AUTOMATIC_DISCOVERY_RANGE'
PR_SET_PDEATHSIG = 1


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


def start(name, ros_args, env):
    """Start `ros2 run fjr <name> --ros-args …`."""
    return subprocess.Popen([str(executable(name)), '--ros-args', *ros_args], env=env,
                            preexec_fn=_die_with_parent)


def stop(process, timeout=5.0):
    """SIGINT (as Ctrl-C in a launch), then SIGTERM, then SIGKILL."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if process.poll() is not None:
            return
        process.send_signal(sig)
        try:
            process.wait(timeout)
        except subprocess.TimeoutExpired:
            continue


def main(argv=None):
    """Start plant and controller, run the supervisor to its end, stop everything."""
    parser = argparse.ArgumentParser(prog='python -m fjr_dlcc.launch_study', description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', default=str(default_config_path()),
                        help='ROS 2 parameters YAML for all three nodes (default: paper.yaml)')
    parser.add_argument('--out', default='', help='report folder (default results/<study>)')
    parser.add_argument('--bags', default='bags', help='recordings root (default bags)')
    parser.add_argument('--no-progress', action='store_true', help='no progress bar')
    args = parser.parse_args(argv)
    try:
        load_config(args.config)
        names = [executable(n) for n in ('plant', 'controller', 'dlcc')]
    except (ConfigError, OSError, ExecutableNotFoundError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    env = dict(os.environ)
    env.setdefault(DISCOVERY_RANGE, 'LOCALHOST')
    common = ['--params-file', args.config, '-p', 'use_sim_time:=true']
    print(f'starting {", ".join(str(n) for n in names)} ({DISCOVERY_RANGE}='
          f'{env[DISCOVERY_RANGE]}, ROS_DOMAIN_ID={env.get("ROS_DOMAIN_ID", "0")})', flush=True)
    processes = []
    try:
        processes.append(start('plant', common, env))
        processes.append(start('controller', common, env))
        options = ['-p', f'bags:={args.bags}', '-p',
                   f'progress:={str(not args.no_progress).lower()}']
        if args.out:
            options += ['-p', f'out:={args.out}']
        supervisor = start('dlcc', [*common, *options], env)
        processes.append(supervisor)
        code = supervisor.wait()
    except KeyboardInterrupt:
        code = 130
    finally:
        for process in reversed(processes):
            stop(process)
    return code


if __name__ == '__main__':
    sys.exit(main())
