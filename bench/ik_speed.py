"""What a Cartesian task costs: the inverse kinematics per path against the trials it feeds.

    .venv/bin/python bench/ik_speed.py [--runs 5] [--method link_fl]

For each arm, its joint-path preset and its Cartesian preset (config/*_cartesian.yaml; the
paper's arm: its analytic path and the same path by numerical inverse kinematics, path.seed_q
given), side by side in this process, best of --runs rounds after a warm-up (which compiles,
or loads from the disk cache); each round runs every measurement of an arm once, in turn:

- reference: the path's joint reference at every control sample (fjr_sim.reference.
  CachedReference: inverse kinematics and its checks, the desired tips and rotations), built
  from a new path object each run (the solver's compiled Functions are built once per process);
- trial: one trial with the reference cached (fjr_controller.trial.run_trial: the compiled engine
  and the evaluation, the orientation error included), as every trial of a study after the first;
- first trial: reference + trial, what a path's first trial costs, against the joint path's trial.

The build of the solver's Functions (symbolic, then gcc or the disk cache) is timed once, first,
in this process.
"""

import argparse
from dataclasses import replace
import math
import os
from pathlib import Path
import sys
import time

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from fjr_controller.trial import run_trial  # noqa: E402
from fjr_dlcc.study import method_config  # noqa: E402
from fjr_sim.ik import task_solver  # noqa: E402
from fjr_sim.params import load_config  # noqa: E402
from fjr_sim.reference import CachedReference, desired_path, path_reference  # noqa: E402

ARMS = (
    ('paper arm (2 joints; x, y)', 'paper.yaml', None),
    ('vertical 3-joint arm (x, y, yaw)', 'planar3_vertical.yaml', 'planar3_cartesian.yaml'),
    ('PUMA 560 (6 joints; x, y, z, roll, pitch, yaw)', 'puma560.yaml',
     'puma560_cartesian.yaml'),
)


def interleaved(fs, runs):
    """Best wall time [s] of each of the calls `fs` over `runs` rounds, after one warm-up each.

    Each round calls every f once, in turn, so that a load that comes and goes on a shared
    machine falls on all of them alike.
    """
    for f in fs:
        f()
    times = [[] for _ in fs]
    for _ in range(runs):
        for f, spent in zip(fs, times):
            t0 = time.perf_counter()
            f()
            spent.append(time.perf_counter() - t0)
    return [min(spent) for spent in times]


def cartesian_of(joint, cartesian):
    """The Cartesian config of an arm: its preset, or the paper's path by numerical IK."""
    if cartesian is not None:
        return load_config(REPO / 'config' / cartesian)
    config = load_config(REPO / 'config' / joint)
    start = path_reference(config.path, config.robot, config.controller.period_ns).R[:2, 0]
    return replace(config, path=replace(config.path, seed_q=tuple(float(q) for q in start)))


def build_time(config):
    """Seconds to build (or load) the solver's Functions of a Cartesian config, once."""
    path = config.path
    t0 = time.perf_counter()
    task_solver.cache_clear()
    if not path.analytic_planar:
        desired_path(path, config.robot)
    return time.perf_counter() - t0


def reference_call(config):
    """A call that builds the path's reference at every control sample, from a new path."""
    period = config.controller.period_ns
    return lambda: CachedReference(desired_path(config.path, config.robot), config.robot, period)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--runs', type=int, default=5)
    parser.add_argument('--method', default='link_fl')
    args = parser.parse_args()
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    print(f'one 5 s trial at 1 kHz (5001 samples) of {args.method}, no payload; best of '
          f'{args.runs}\n')
    print('| arm | path | build, once [s] | reference [ms] | trial [ms] | first trial [ms] | '
          'first trial / joint trial | trial / joint trial |')
    print('|---|---|---:|---:|---:|---:|---:|---:|')
    for name, joint, cartesian in ARMS:
        kinds = ('joint' if cartesian else 'cartesian, analytic', 'cartesian, numerical IK')
        configs = [method_config(c, args.method) for c in (
            load_config(REPO / 'config' / joint), cartesian_of(joint, cartesian))]
        built = [build_time(c) for c in configs]
        calls = []
        for config in configs:
            calls += [reference_call(config), lambda c=config: run_trial(c, 0.0)]
        spent = interleaved(calls, args.runs)
        base = spent[1]
        for kind, build, reference, trial in zip(kinds, built, spent[0::2], spent[1::2]):
            first = reference + trial
            shown = '—' if math.isclose(build, 0.0, abs_tol=1e-3) else f'{build:.2f}'
            print(f'| {name} | {kind} | {shown} | {reference * 1e3:.1f} | {trial * 1e3:.1f} | '
                  f'{first * 1e3:.1f} | {first / base:.2f} | {trial / base:.2f} |', flush=True)


if __name__ == '__main__':
    main()
