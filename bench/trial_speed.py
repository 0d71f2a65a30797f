"""In-process speed of fjr (no ROS): one trial per method, the whole study, and a profile.

    python bench/trial_speed.py                  # all figures (the study takes a few minutes)
    python bench/trial_speed.py --skip-study     # trials, path cache and profile only

Prints, as one table measured in one run (the machine may be shared: ratios between rows are
what to read, since every row saw the same load):

- the one-off cost of the path cache (inverse kinematics and its derivatives at every control
  sample, built once per path and control period, fjr_controller.trial.path_reference);
- one 5 s trial (5001 samples at 1 kHz) per method, best and median of --repeat runs after a
  warm-up, split into setup, lockstep loop and evaluation, and control steps per second;
- the default study in one process, fjr_dlcc.study.run_study on the config (trials only), and
  fjr_dlcc.study.run_and_report (trials, .npz samples, summary.json, report.md and its plots);

then a cProfile summary of one trial (top functions by their own time).
"""

import argparse
import cProfile
import io
import os
from pathlib import Path
import pstats
import statistics
import sys
import tempfile
import time

os.environ.setdefault('MPLBACKEND', 'Agg')
REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from fjr_controller.trial import (  # noqa: E402
    evaluate_samples,
    path_reference,
    run_trial,
    setup_trial,
    simulate,
)
from fjr_dlcc.study import method_config, run_and_report, run_study  # noqa: E402
from fjr_sim.params import load_config  # noqa: E402


def timed(function, *args):
    """(wall time [s], result) of one call."""
    start = time.perf_counter()
    result = function(*args)
    return time.perf_counter() - start, result


def path_cache_cost(config, repeat):
    """Best wall time [s] of building the path cache from cold (the cache is left warm)."""
    times = []
    for _ in range(repeat):
        path_reference.cache_clear()
        elapsed, _ = timed(path_reference, config.path, config.robot,
                           config.controller.period_ns)
        times.append(elapsed)
    return times


def trial_phases(config, payload):
    """Wall times [s] of setup, lockstep loop and evaluation of one trial, and its samples."""
    t_setup, setup = timed(setup_trial, config, payload)
    t_loop, (states, commands, reason, _) = timed(simulate, setup)
    t_eval, trial = timed(evaluate_samples, setup, states, commands, reason)
    return t_setup, t_loop, t_eval, len(trial.t)


def trial_times(config, methods, payload, repeat):
    """Per method: list of (setup, loop, evaluation, samples), runs interleaved across methods."""
    configs = {m: method_config(config, m) for m in methods}
    for m in methods:  # warm-up: path cache, imports, first-call costs
        run_trial(configs[m], payload)
    runs = {m: [] for m in methods}
    for _ in range(repeat):
        for m in methods:  # round robin, so that a burst of load hits every method alike
            runs[m].append(trial_phases(configs[m], payload))
    return runs


def profile_trial(config, method, payload, top):
    """Profile of one (warm) trial as text: the `top` functions by tottime."""
    cfg = method_config(config, method)
    run_trial(cfg, payload)
    profiler = cProfile.Profile()
    profiler.enable()
    run_trial(cfg, payload)
    profiler.disable()
    text = io.StringIO()
    stats = pstats.Stats(profiler, stream=text)
    stats.strip_dirs().sort_stats('tottime').print_stats(top)
    return text.getvalue()


def row(name, best, median=None, runs=1, note=''):
    """One table line."""
    med = '' if median is None else f'{median:.3f}'
    return f'{name:<34} {best:>9.3f} {med:>9} {runs:>4}  {note}'


def main(argv=None):
    """Run the measurements and print the table and the profile."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument('--config', default=str(REPO / 'config' / 'paper.yaml'))
    parser.add_argument('--payload', type=float, default=1.0, help='trial payload [kg]')
    parser.add_argument('--repeat', type=int, default=5, help='timed runs per trial')
    parser.add_argument('--profile-method', default='link_fl')
    parser.add_argument('--top', type=int, default=20, help='profile lines')
    parser.add_argument('--skip-study', action='store_true', help='no whole-study figures')
    args = parser.parse_args(argv)

    config = load_config(args.config)
    methods = list(config.study.methods)
    print(f'python {sys.version.split()[0]}, {os.cpu_count()} CPUs, load average '
          f'{os.getloadavg()[0]:.2f}; config {args.config}; payload {args.payload:g} kg',
          flush=True)
    lines = [f'{"what":<34} {"best [s]":>9} {"median":>9} {"runs":>4}  note', '-' * 78]

    cache = path_cache_cost(config, 3)
    lines.append(row('path cache (one-off per path)', min(cache), statistics.median(cache),
                     len(cache), f'{config.path.duration:g} s path, '
                     f'{config.controller.rate_hz:g} Hz'))
    runs = trial_times(config, methods, args.payload, args.repeat)
    best_trial = {}
    for m in methods:
        totals = [sum(r[:3]) for r in runs[m]]
        best = min(totals)
        best_trial[m] = best
        i = totals.index(best)
        setup, loop, evaluation, samples = runs[m][i]
        lines.append(row(f'trial {m}', best, statistics.median(totals), len(totals),
                         f'setup {setup:.3f} + loop {loop:.3f} + eval {evaluation:.3f}; '
                         f'{(samples - 1) / loop:,.0f} steps/s'))
    print('\n'.join(lines), flush=True)

    if not args.skip_study:
        count = 0

        def counter(record):
            nonlocal count
            count += 1

        t_study, (results, _) = timed(run_study, config, run_trial, counter)
        per = {r.method: len(r.records) for r in results}
        expected = sum(per[m] * best_trial[m] for m in methods)
        line = row('study, run_study (trials only)', t_study, None, 1,
                   f'{count} trials ({", ".join(f"{m} {n}" for m, n in per.items())}); '
                   f'sum of best trial times {expected:.1f} s')
        print(line, flush=True)
        lines.append(line)
        with tempfile.TemporaryDirectory(prefix='fjr_bench_') as out:
            t_report, _ = timed(lambda: run_and_report(config, out, show_progress=False))
        line = row('study, run_and_report (+report)', t_report, None, 1,
                   f'report writing ≈ {t_report - t_study:.1f} s (difference)')
        print(line, flush=True)
        lines.append(line)

    print('\nSummary (one run, side by side):')
    print('\n'.join(lines))
    print(f'\ncProfile of one {args.profile_method} trial (warm path cache), top {args.top} by '
          'tottime:')
    print(profile_trial(config, args.profile_method, args.payload, args.top))
    return 0


if __name__ == '__main__':
    sys.exit(main())
