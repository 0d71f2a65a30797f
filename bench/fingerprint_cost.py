"""What a study's fingerprint costs (fjr_dlcc.fingerprint), per preset, each in a fresh process.

    .venv/bin/python bench/fingerprint_cost.py [--configs config/paper.yaml config/puma560.yaml]

Per preset: the first fingerprint of the process (building the chunk, law, design and plant
step definitions of every method, generating their C and hashing it), the part of it spent
generating C, a second fingerprint (memoized), and then what the study itself spends on the
same Functions afterwards (fjr_controller.engine.chunk_function for each method, its library
already in the compile cache), with the definitions the fingerprint built (kept by
engine.chunk_definition's cache) and without them (cache cleared: built again).
"""

import argparse
import json
import os
from pathlib import Path
import subprocess
import sys

REPO = Path(__file__).resolve().parent.parent
PROBE = r"""
import json, sys, time
from fjr_sim import compiled
from fjr_sim.params import load_config
from fjr_sim import robot as robots
from fjr_controller import engine
from fjr_dlcc import fingerprint

config = load_config(sys.argv[1])
chain = robots.robot_chain(config.robot)
robots.arm(config.robot)  # the symbolic model, shared by everything below (not counted)
c_time = [0.0]
c_source = compiled.c_source
def timed_c_source(f):
    start = time.perf_counter()
    try:
        return c_source(f)
    finally:
        c_time[0] += time.perf_counter() - start
compiled.c_source = timed_c_source
start = time.perf_counter()
fingerprint.fingerprint(config)
first = time.perf_counter() - start
c_first = c_time[0]
start = time.perf_counter()
fingerprint.fingerprint(config)
again = time.perf_counter() - start
structure = engine.sensing_structure(config.sensing)
for method in config.study.methods:  # warm the compile cache (not counted)
    engine.chunk_function(chain, config.robot.gravity, method, config.plant.substeps, *structure)
engine.chunk_function.cache_clear()
start = time.perf_counter()
for method in config.study.methods:
    engine.chunk_function(chain, config.robot.gravity, method, config.plant.substeps, *structure)
study = time.perf_counter() - start
engine.chunk_function.cache_clear()
engine.chunk_definition.cache_clear()  # as if the definitions were not kept
start = time.perf_counter()
for method in config.study.methods:
    engine.chunk_function(chain, config.robot.gravity, method, config.plant.substeps, *structure)
rebuilt = time.perf_counter() - start
print(json.dumps({'n': chain.n, 'methods': len(config.study.methods), 'first': first,
                  'c': c_first, 'again': again, 'study': study, 'rebuilt': rebuilt}))
"""


def main():
    """Print one row per preset."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--configs', nargs='+',
                        default=['config/paper.yaml', 'config/paper_urdf.yaml',
                                 'config/puma560.yaml'])
    args = parser.parse_args()
    env = dict(os.environ, PYTHONPATH=str(REPO))
    print('| preset | n | methods | first fingerprint [s] | of it, C text [s] | again [s] | '
          "the study's chunk Functions after it [s] | the same, definitions rebuilt [s] |")
    print('|---|---:|---:|---:|---:|---:|---:|---:|')
    for config in args.configs:
        out = subprocess.run([sys.executable, '-c', PROBE, config], cwd=REPO, env=env,
                             capture_output=True, text=True, check=True)
        r = json.loads(out.stdout.strip().splitlines()[-1])
        print(f'| {config} | {r["n"]} | {r["methods"]} | {r["first"]:.2f} | {r["c"]:.2f} | '
              f'{r["again"]:.4f} | {r["study"]:.2f} | {r["rebuilt"]:.2f} |')


if __name__ == '__main__':
    main()
