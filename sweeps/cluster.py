"""The Dask client of a sweep: a local cluster of worker processes, or a running scheduler.

Locally, every listener (scheduler, workers, dashboard) binds to 127.0.0.1; each worker is a
process with one thread, because a run is single-threaded Python and numba and two threads of one
process would only share its GIL.

The local workers are forked from multiprocessing's forkserver (where the platform has one, as
Linux does), which imports :mod:`.preload` first: one process imports Dask's worker and the code
of a run and loads every registered unit's compiled kernels, and every worker forked from it
(also one that replaces a lost worker) starts with them, in a few milliseconds. Spawned, as Dask
starts workers by default, each worker paid all of that itself (about 2.5 s of CPU) and the
teardown of its interpreter at the end (about 1 s). The forkserver starts when
:func:`start_local_workers` is first called, loads while the client does other work, and serves
every later local cluster of this process; it leaves when this process does.
"""

from __future__ import annotations

import contextlib
import logging
import multiprocessing
import os
from pathlib import Path

from ..contract import UsageError

#: where the local cluster's dashboard listens (Dask picks another port if it is taken)
DASHBOARD = "127.0.0.1:8787"
#: set in the forkserver's environment: :mod:`.preload` then loads the kernels too
PRELOAD = "FLEXROBOT_SWEEP_PRELOAD"
#: how often a local worker's statistical profiler (the dashboard's Profile page) samples its
#: threads; at Dask's 10 ms each run was about 5 % slower
PROFILE_INTERVAL = "100ms"


def start_local_workers() -> str:
    """Start the forkserver the local cluster's workers fork from, if it is not running yet, and
    return the start method the workers get: "forkserver", or "spawn" where there is none.
    It starts in the background: the client goes on while it loads."""
    import dask
    import distributed  # noqa: F401 - its configuration

    if "forkserver" not in multiprocessing.get_all_start_methods():
        return "spawn"
    from multiprocessing import forkserver

    # What Dask's nanny sets in this process before it starts a worker (threads of the numerical
    # libraries, malloc trimming), set before the forkserver starts, whose environment the
    # workers inherit.
    os.environ.update({k: str(v) for k, v in dask.config.get("distributed.nanny.pre-spawn-environ").items()})
    multiprocessing.get_context("forkserver").set_forkserver_preload([f"{__package__}.preload"])
    os.environ[PRELOAD] = "1"
    try:
        forkserver.ensure_running()
    finally:
        del os.environ[PRELOAD]
    return "forkserver"


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, dashboard: str | None = DASHBOARD):
    """A connected ``distributed.Client``. scheduler: an address (``tcp://HOST:PORT``) or a
    scheduler file written by ``dask scheduler --scheduler-file F``, where ``workers`` (if
    given) is how many workers to wait for; None: a local cluster of ``workers`` processes
    (default one per core). dashboard: the local cluster's dashboard address, None for none."""
    import dask
    from distributed import Client, LocalCluster

    if workers is not None and workers < 1:
        raise UsageError(f"--workers {workers}: at least one worker")
    if scheduler is not None:
        target = {"scheduler_file": scheduler} if Path(scheduler).is_file() else {"address": scheduler}
        try:
            client = Client(**target, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise UsageError(f"--scheduler {scheduler}: cannot connect ({exc})") from exc
        with client:
            if workers:
                client.wait_for_workers(workers, timeout=120)
            yield client
        return
    n = workers or os.cpu_count() or 1
    with dask.config.set({"distributed.worker.multiprocessing-method": start_local_workers(),
                          "distributed.worker.profile.interval": PROFILE_INTERVAL}), \
            LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                         dashboard_address=dashboard, silence_logs=logging.ERROR) as cluster, \
            Client(cluster) as client:
        yield client
