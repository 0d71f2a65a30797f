"""Where the searches run does not change a number: serial and a 2-worker Dask LocalCluster.

Reference: the serial run in this process; equality of the whole summaries (exact). The cluster
is a real dask.distributed LocalCluster of two single-threaded worker processes on 127.0.0.1.
"""

from dataclasses import replace

import pytest

from fjr_dlcc import parallel, study
from fjr_dlcc.progress import Progress
from fjr_sim.params import Robust, Sensing
from fjr_sim.params_yaml import dump_yaml


def small(config):
    """rotor_fl and joint_fl, 3 draws with noise and model error, the first 2 s, coarse."""
    return replace(
        config, path=replace(config.path, duration=2.0),
        controller=replace(config.controller, model_knows_payload=False, model_payload=0.0),
        sensing=Sensing(delay_steps=1, velocity_noise=2e-5, seed=1),
        robust=Robust(draws=3, seed=2, K=0.1, Jr=0.1),
        study=replace(config.study, methods=('rotor_fl', 'joint_fl'), tolerance=0.05,
                      payload_step=0.5, probe_steps=0))


def test_two_dask_workers_give_the_serial_results(paper_config, tmp_path):
    """run_and_report on a LocalCluster(2) and serially: identical summary.json bytes."""
    config = small(paper_config)
    serial = study.run_and_report(config, tmp_path / 'serial', show_progress=False)
    cluster = parallel.executor(workers=2)
    try:
        assert cluster.workers == 2
        distributed = study.run_and_report(config, tmp_path / 'dask', show_progress=False,
                                           executor=cluster)
    finally:
        cluster.close()
    assert distributed == serial
    assert ((tmp_path / 'dask' / 'summary.json').read_bytes()
            == (tmp_path / 'serial' / 'summary.json').read_bytes())


def test_workers_below_one_are_refused():
    """--workers 0 is refused before any cluster starts."""
    with pytest.raises(ValueError, match='--workers = 0 must be at least 1'):
        parallel.executor(workers=0)
    assert isinstance(parallel.executor(workers=1), parallel.Serial)


def test_the_progress_counts_searches_of_a_known_total_and_the_trials_beside():
    """The total is the number of searches from the start; trials are counted as they end.

    Reference: the counts written out by hand (2 searches; 3 trials shown one by one, then 5
    of a search run elsewhere).
    """
    bar = Progress(2, show=False)
    for _ in range(3):
        bar.trial(None)
    bar.task(3)
    bar.task(5, counted=False)
    assert (bar.searches, bar.done, bar.trials) == (2, 2, 8)


def test_the_cli_joins_an_existing_scheduler(paper_config, tmp_path):
    """`--scheduler ADDRESS` runs the searches on a cluster started elsewhere (here).

    Reference: run_and_report serially in this process; equal summaries.
    """
    import json
    import os
    from pathlib import Path
    import subprocess
    import sys

    from distributed import LocalCluster

    config = small(paper_config)
    config = replace(config, robust=replace(config.robust, draws=2),
                     study=replace(config.study, methods=('rotor_fl',)))
    serial = study.run_and_report(config, tmp_path / 'serial', show_progress=False)
    path = tmp_path / 'small.yaml'
    path.write_text(dump_yaml({'/**': {'ros__parameters': config.to_dict()}}))
    repo = Path(__file__).resolve().parent.parent
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host='127.0.0.1',
                      dashboard_address=None) as cluster:
        done = subprocess.run(
            [sys.executable, '-m', 'fjr_dlcc.study', '--config', str(path), '--out',
             str(tmp_path / 'joined'), '--scheduler', cluster.scheduler_address,
             '--no-progress'], cwd=repo, capture_output=True, text=True, timeout=300,
            env=dict(os.environ, PYTHONPATH=str(repo), MPLBACKEND='Agg'))
    assert done.returncode == 0, done.stderr
    assert json.loads((tmp_path / 'joined' / 'summary.json').read_text()) == serial
