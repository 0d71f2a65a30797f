"""Where a study's independent searches run: in this process, or on a Dask cluster.

    serial()                       one after the other, here (`--workers 1`)
    dask_cluster(workers=N)        a LocalCluster of N single-threaded worker processes on this
                                   machine (default N: the cores this process may use)
    dask_cluster(scheduler=ADDR)   an existing cluster; its workers need fjr importable and the
                                   output folder on a filesystem they share with this process

Every task is a pure function of its arguments (seeds included) and results come back in task
order, so a study gives the same numbers bit for bit whatever runs it.
"""

import logging
import os

LOCALHOST = '127.0.0.1'


def cores():
    """Cores this process may run on."""
    return len(os.sched_getaffinity(0))


class Serial:
    """Runs tasks one after the other in this process."""

    workers = 1

    def map(self, fn, tasks, done=None):
        """[fn(t) for t in tasks]; `done(i, result)` as each finishes."""
        results = []
        for i, task in enumerate(tasks):
            results.append(fn(task))
            if done is not None:
                done(i, results[-1])
        return results

    def close(self):
        """Nothing to release."""


class DaskCluster:
    """Runs tasks on a dask.distributed cluster: a LocalCluster of its own, or one it joins."""

    def __init__(self, workers=None, scheduler=None):
        from distributed import Client, LocalCluster

        self._cluster = None
        logging.getLogger('distributed').setLevel(logging.WARNING)
        if scheduler:
            self.client = Client(scheduler)
        else:
            self._cluster = LocalCluster(
                n_workers=workers or cores(), threads_per_worker=1, processes=True,
                host=LOCALHOST, dashboard_address=None, silence_logs=logging.WARNING)
            self.client = Client(self._cluster)
        self.workers = len(self.client.scheduler_info()['workers'])

    def map(self, fn, tasks, done=None):
        """[fn(t) for t in tasks], computed on the workers; `done(i, result)` as each finishes."""
        from distributed import as_completed

        if not tasks:
            return []
        futures = self.client.map(fn, tasks, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        results = [None] * len(tasks)
        for future in as_completed(futures):
            i = index[future.key]
            results[i] = future.result()
            future.release()
            if done is not None:
                done(i, results[i])
        return results

    def close(self):
        """Disconnect, and stop the LocalCluster if this object started it."""
        self.client.close()
        if self._cluster is not None:
            self._cluster.close()


def executor(workers=None, scheduler=None):
    """Serial for `workers` == 1 (and no scheduler), else a DaskCluster.

    Without a scheduler, `workers` is at most cores(): a LocalCluster's workers are processes
    of this machine, one per core (more only share the cores and each takes ~100 MB).
    """
    if workers is not None and workers < 1:
        raise ValueError(f'--workers = {workers} must be at least 1')
    if workers is not None and not scheduler and workers > cores():
        raise ValueError(
            f'--workers = {workers} is more than the {cores()} cores this process may use: a '
            f'local cluster takes at most {cores()} workers (one per core); for more, start a '
            'Dask cluster and give --scheduler ADDRESS')
    if workers == 1 and not scheduler:
        return Serial()
    return DaskCluster(workers, scheduler)
