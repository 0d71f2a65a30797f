"""What the best path costs: fjr_dlcc.optimize's solve per preset task, in one process.

    .venv/bin/python bench/optimize_speed.py [--runs 3]

For each preset task (config/paper_task.yaml: the paper's arm, 8 s at 1 kHz, 8,000 control
periods; config/planar3_vertical_task.yaml: the vertical 3-joint arm, 5 s at 1 kHz), best and
median wall time of fjr_dlcc.optimize.optimize over --runs rounds after a warm-up (which
compiles the transcription's Functions or loads them from the disk cache): the 9th-order
polynomial's payload, the NLP by exchange with IPOPT, the torque table made and replayed in the
plant (and any re-solve the replay asks). Each round solves every task once, in turn. Also the
IPOPT iterations and exchange rounds of the last solve, and the part of the wall time inside
IPOPT. The command's own outputs (report plots, closed loop) are not included.
"""

import argparse
from pathlib import Path
import statistics
import sys
import time

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from fjr_dlcc import optimize  # noqa: E402
from fjr_sim.params import load_config  # noqa: E402

TASKS = (
    ('paper arm, 8 s at 1 kHz', 'paper.yaml', 'paper_task.yaml'),
    ('vertical 3-joint arm, 5 s at 1 kHz', 'planar3_vertical.yaml', 'planar3_vertical_task.yaml'),
)


def solve(config):
    """(wall [s], the Optimum) of one optimize() of `config`'s task."""
    start = time.perf_counter()
    outcome, _ = optimize.optimize(config)
    return time.perf_counter() - start, outcome


def main(argv=None):
    """Print one row per preset task."""
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument('--runs', type=int, default=3, help='timed rounds after the warm-up')
    args = p.parse_args(argv)
    configs = [load_config(REPO / 'config' / base, REPO / 'config' / task)
               for _, base, task in TASKS]
    for config in configs:
        solve(config)
    times = [[] for _ in configs]
    last = [None] * len(configs)
    for _ in range(args.runs):
        for i, config in enumerate(configs):
            wall, last[i] = solve(config)
            times[i].append(wall)
    print('| task | payload [kg] | best [s] | median [s] | IPOPT iterations | exchange rounds '
          '| in IPOPT (last) [s] |')
    print('|---|---:|---:|---:|---:|---:|---:|')
    for (name, _, _), spent, outcome in zip(TASKS, times, last):
        solution = outcome.solution
        ipopt = sum(r.wall_s for r in solution.rounds)
        print(f'| {name} | {solution.objective:.4f} | {min(spent):.2f} | '
              f'{statistics.median(spent):.2f} | {solution.iterations} | '
              f'{len(solution.rounds)} | {ipopt:.2f} |')
    return 0


if __name__ == '__main__':
    sys.exit(main())
