"""Run the DLCC supervisor on a real arm: fjr's controller and the hardware supervisor, no plant.

    python -m fjr_dlcc.launch_hardware --config config/paper.yaml --payload 1.0 \
        --out results/hardware --bags bags/hardware
    python -m fjr_dlcc.launch_hardware --config config/paper.yaml --search --emulated

The arm is whatever publishes /joint_states and takes /effort_controller/commands on this ROS
domain (docs/hardware.md). `--emulated` starts fjr's emulated arm too (the plant node in mode
free: a simulated arm on the wall clock, at rest at `--rest-pose`), which the supervisor
"mounts" payloads on. Each process is started as `ros2 run fjr <exe>` would (fjr_dlcc
.launch_study), with the same parameters files, and watched; the supervisor reads stdin (the
masses mounted, with --search). The `ros2 run` equivalent: docs/hardware.md, section 5.

Exit codes: the supervisor's (0 carried out, 1 aborted, 2 bad input, 128 + n signal n), 1 if
another process of the run died, 2 on bad arguments.
"""

import argparse
import contextlib
import os
import signal
import sys

from fjr_controller.trial import floats
from fjr_dlcc.domain_lock import DomainInUseError, domain_claim
from fjr_dlcc.launch_study import (
    DISCOVERY_RANGE,
    ExecutableNotFoundError,
    Signalled,
    executable,
    merged_params,
    start,
    stop_all,
    watch,
)
from fjr_sim.cores_awake import CoresAwake
from fjr_sim.params import ConfigError, default_config_path, load_config


def parser():
    """The launcher's arguments."""
    p = argparse.ArgumentParser(prog='python -m fjr_dlcc.launch_hardware', description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--config', action='append',
                   help='ROS 2 parameters YAML (default: paper.yaml); again: overrides on top')
    p.add_argument('--payload', type=float, default=0.0,
                   help='the payload mounted, declared to the controller [kg]')
    p.add_argument('--out', default='results/hardware', help='folder of summary.json')
    p.add_argument('--bags', default='bags/hardware', help='folder of the recordings')
    p.add_argument('--search', action='store_true',
                   help='the guided DLCC: mount each proposed payload, press Enter')
    p.add_argument('--emulated', action='store_true',
                   help="start fjr's emulated arm (the plant node in mode free) as the arm")
    p.add_argument('--keep-cores-awake', action='store_true',
                   help="keep this machine's cores from halting while the run lasts (PM QoS "
                        'and an idle spinner per core: fjr_sim.cores_awake); costs its idle '
                        'time')
    p.add_argument('--rest-pose', type=floats,
                   help="--emulated: link angles it starts at rest at [rad] (default: the "
                        "path's start)")
    return p


def main(argv=None):
    """Start the controller (and the emulated arm), run the supervisor, stop everything."""
    args = parser().parse_args(argv)
    signalled = Signalled()
    configs = args.config or [str(default_config_path())]
    try:
        config = load_config(*configs)
        names = [executable(n) for n in ('controller', 'dlcc_hardware')]
    except (ConfigError, OSError, ExecutableNotFoundError) as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    env = dict(os.environ)
    env.setdefault(DISCOVERY_RANGE, 'LOCALHOST')
    try:
        with domain_claim(), merged_params(config) as params, awake(args.keep_cores_awake):
            return run(args, names, env, ['--params-file', params, '-p', 'use_sim_time:=false'],
                       signalled)
    except (DomainInUseError, ValueError) as error:  # ValueError: ROS_DOMAIN_ID not a number
        print(f'error: {error}', file=sys.stderr)
        return 2


@contextlib.contextmanager
def awake(keep):
    """With `keep`, the machine's cores kept awake meanwhile (fjr_sim.cores_awake), said so."""
    if not keep:
        yield
        return
    with CoresAwake() as cores:
        print(f'keeping the cores awake: {"; ".join(cores.notes)}', flush=True)
        yield


def run(args, names, env, common, signalled):
    """Start the processes with parameters `common`, watch them; the exit code."""
    supervisor_args = [*common, '-p', f'payload:={args.payload!r}', '-p', f'out:={args.out}',
                       '-p', f'bags:={args.bags}', '-p', f'search:={str(args.search).lower()}',
                       '-p', f'emulated:={str(args.emulated).lower()}']
    print(f'starting {", ".join(str(n) for n in names)} ({DISCOVERY_RANGE}='
          f'{env[DISCOVERY_RANGE]}, ROS_DOMAIN_ID={env.get("ROS_DOMAIN_ID", "0")})', flush=True)
    named, supervisor, code = {}, None, 0
    try:
        if args.emulated:
            plant = ['-p', 'mode:=free', '-p', 'command_timeout:=0.1', '-p',
                     f'payload:={args.payload!r}']
            if args.rest_pose:
                plant += ['-p', f'rest_pose:={list(args.rest_pose)}']
            named[start('plant', [*common, *plant], env, no_stdin=True, realtime=True)] = 'plant'
        holding = ['-p', 'reference:=hold', '-p', 'hardware:=true']  # never moves on its own
        named[start('controller', [*common, *holding], env, no_stdin=True,
                    realtime=True)] = 'controller'
        if signalled.signum is None:
            supervisor = start('dlcc_hardware', supervisor_args, env)
            named[supervisor] = 'dlcc_hardware'
            code = watch(named, supervisor, signalled)
        else:
            code = 128 + signalled.signum
    finally:
        first = {supervisor: signal.Signals(signalled.signum or signal.SIGTERM)}
        stop_all(list(named), first=first)
    return code


if __name__ == '__main__':
    sys.exit(main())
