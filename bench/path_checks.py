"""How long a path's checks and its cached reference take, for the paper path and long ones.

    .venv/bin/python bench/path_checks.py [--samples 5000 100000 10000000] [--runs 3] [--trial]

For each preset (config/paper.yaml: a cartesian path; config/puma560.yaml: a joint path) and
each sample count N, the preset's path is slowed to last N control periods at its rate (every
coefficient c_i divided by s^i, s = N·period / duration: the same geometric path, so it stays
valid), then `path.validate` (workspace, singularity and finiteness at every sample) and
`CachedReference` (the reference arrays a trial consumes) are timed, best of --runs (one run
above 10⁶ samples). The robot's model is built once before, untimed. With --trial, instead,
one `link_fl` trial of the paper arm at each N (fjr_controller.trial.run_trial: the checks, the
reference, the engine and the evaluation) is timed, with the growth of the process's peak
resident memory it caused per sample (one N at a time for that figure: the peak only grows).
"""

import argparse
from dataclasses import replace
import functools
from pathlib import Path
import resource
import sys
import time

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from fjr_controller.trial import run_trial  # noqa: E402
from fjr_sim import robot as robots  # noqa: E402
from fjr_sim.params import load_config  # noqa: E402
from fjr_sim.reference import CachedReference, desired_path  # noqa: E402

PRESETS = ('paper.yaml', 'puma560.yaml')


def slowed(spec, scale, samples):
    """`spec` lasting `scale` times longer along the same geometric path, of `samples` allowed."""
    def stretch(coefficients):
        return tuple(c / scale ** i for i, c in enumerate(coefficients))
    return replace(spec, duration=spec.duration * scale, x=stretch(spec.x), y=stretch(spec.y),
                   q={joint: stretch(c) for joint, c in spec.q},
                   max_samples=max(spec.max_samples, samples))


def best(f, runs):
    """Shortest wall time of `runs` calls of f() [s]."""
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        f()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    """Time the checks and the reference of each preset's path, or whole trials (--trial)."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--samples', type=int, nargs='+', default=[5000, 100_000, 10_000_000])
    parser.add_argument('--runs', type=int, default=3)
    parser.add_argument('--trial', action='store_true', help='time a whole link_fl trial instead')
    args = parser.parse_args()
    if args.trial:
        time_trials(args.samples)
    else:
        time_paths(args.samples, args.runs)
    print(f'peak resident memory {peak_mib():.0f} MiB')


def time_paths(counts, runs):
    """Print the time of each preset's checks and reference at each sample count."""
    for name in PRESETS:
        config = load_config(REPO / 'config' / name)
        period = config.controller.period_ns
        if not config.robot.planar:
            robots.numeric(config.robot)  # the model, built (or loaded) once, untimed
        for samples in counts:
            spec = slowed(config.path, samples * period / 1e9 / config.path.duration, samples)
            path = desired_path(spec, config.robot)
            repeat = runs if samples <= 1_000_000 else 1
            check = best(functools.partial(path.validate, period), repeat)
            build = best(functools.partial(CachedReference, path, config.robot, period), repeat)
            print(f'{name:13} N = {samples:>10,}: validate {check * 1e3:10.1f} ms, '
                  f'reference {build * 1e3:10.1f} ms', flush=True)


def time_trials(counts):
    """Print the time and memory of one link_fl trial of the paper arm at each sample count."""
    config = load_config(REPO / 'config' / 'paper.yaml')
    run_trial(config, 0.0)  # the law built (or loaded), untimed
    for samples in counts:
        scale = samples * config.controller.period_ns / 1e9 / config.path.duration
        long = replace(config, path=slowed(config.path, scale, samples))
        before = peak_mib()
        start = time.perf_counter()
        trial = run_trial(long, 0.0)
        elapsed = time.perf_counter() - start
        grown = (peak_mib() - before) * (1 << 20) / samples
        print(f'trial paper.yaml N = {samples:>10,}: {elapsed:8.2f} s, complete '
              f'{trial.complete}, peak memory +{grown:.0f} B per sample', flush=True)


def peak_mib():
    """Peak resident memory of this process so far [MiB]."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


if __name__ == '__main__':
    main()
