"""Wall time of the robust study in one process: serial against a 2-worker Dask LocalCluster.

    python bench/robust_speed.py [--draws 32] [--repeat 1]

The study of the README (config/paper.yaml + config/robust.yaml: 4 methods × 32 draws, the
model without the payload, ±10 % K and Jr, noise and one period of delay) runs as
`python -m fjr_dlcc.study … --workers 1` and `… --workers 2`, each a fresh process into a new
folder, alternately (--repeat pairs). Prints each run's wall time, the median of each and their
ratio, and checks that both give the same summary.json, byte for byte.
"""

import argparse
import os
from pathlib import Path
import statistics
import subprocess
import sys
import tempfile
import time

REPO = Path(__file__).resolve().parent.parent


def run(workers, draws, out):
    """Wall time [s] of one study process into `out`."""
    command = [sys.executable, '-m', 'fjr_dlcc.study', '--config', 'config/paper.yaml',
               '--config', 'config/robust.yaml', '--out', str(out), '--workers', str(workers),
               '--draws', str(draws), '--no-progress']
    env = dict(os.environ, MPLBACKEND='Agg', PYTHONPATH=str(REPO))
    start = time.perf_counter()
    done = subprocess.run(command, cwd=REPO, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        sys.exit(f'{" ".join(command)} failed:\n{done.stderr}')
    return wall


def main():
    """Run the pairs and print the table."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--draws', type=int, default=32, help='draws per method')
    parser.add_argument('--repeat', type=int, default=1, help='pairs of runs')
    args = parser.parse_args()
    times = {1: [], 2: []}
    summaries = set()
    with tempfile.TemporaryDirectory(prefix='fjr_robust_bench_') as root:
        for i in range(args.repeat):
            for workers in (1, 2):
                out = Path(root) / f'w{workers}_{i}'
                times[workers].append(run(workers, args.draws, out))
                summaries.add((out / 'summary.json').read_bytes())
                print(f'run {i + 1}, --workers {workers}: {times[workers][-1]:.1f} s', flush=True)
    serial, pair = statistics.median(times[1]), statistics.median(times[2])
    print(f'\nrobust study, 4 methods × {args.draws} draws, in one process (load average '
          f'{os.getloadavg()[0]:.2f})')
    print(f'  serial (--workers 1)        {serial:7.1f} s  (median of {len(times[1])})')
    print(f'  LocalCluster (--workers 2)  {pair:7.1f} s  (median of {len(times[2])})')
    print(f'  serial / cluster            {serial / pair:7.2f}')
    print('  summaries identical:        ' + ('yes' if len(summaries) == 1 else 'NO'))
    return 0 if len(summaries) == 1 else 1


if __name__ == '__main__':
    sys.exit(main())
