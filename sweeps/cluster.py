"""The Dask client of a sweep: a local cluster of worker processes, or a running scheduler.

Locally, every listener (scheduler, workers, dashboard) binds to 127.0.0.1; each worker is a
process with one thread, because a run is single-threaded Python and numba and two threads of one
process would only share its GIL.
"""

from __future__ import annotations

import contextlib
import logging
import os
from pathlib import Path

from ..contract import UsageError

#: where the local cluster's dashboard listens (Dask picks another port if it is taken)
DASHBOARD = "127.0.0.1:8787"


@contextlib.contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None, dashboard: str | None = DASHBOARD):
    """A connected ``distributed.Client``. scheduler: an address (``tcp://HOST:PORT``) or a
    scheduler file written by ``dask scheduler --scheduler-file F``, where ``workers`` (if
    given) is how many workers to wait for; None: a local cluster of ``workers`` processes
    (default one per core). dashboard: the local cluster's dashboard address, None for none."""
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
    with LocalCluster(n_workers=n, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=dashboard, silence_logs=logging.ERROR) as cluster, Client(cluster) as client:
        yield client
