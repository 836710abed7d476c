"""What the forkserver of a local cluster imports before it forks the Dask workers
(:mod:`.cluster`): Dask's worker, the code of a run on either engine and, imported with
``FLEXROBOT_SWEEP_PRELOAD`` set (the cluster sets it for the forkserver alone), the compiled
kernels of every registered unit, loaded from numba's disk cache (or compiled there once, for
a new version of the code). Every worker forked from it starts with all of that in memory; what a
sweep's own scenario needs beyond it (the FMUs extracted and loaded, a kernel no unit's default
steps use) is paid by the warm-up plugin (:class:`.worker.WarmUp`), once per worker.
"""

import atexit
import os

import distributed.nanny  # noqa: F401 - what a worker process runs
import fmpy  # noqa: F401 - the FMU engine

from ..contract.registry import units
from ..cosim.components import fmu, warm_up  # noqa: F401
from ..robot import run  # noqa: F401
from . import table, worker  # noqa: F401
from .cluster import PRELOAD

if os.environ.get(PRELOAD):
    try:
        warm_up(units())
    except Exception:  # noqa: BLE001 - the forkserver must start whatever a unit does; the warm-up plugin tells
        pass
    # The forkserver leaves when the process that started it does; it holds nothing to flush,
    # so it skips the teardown of all it loaded (half a second, with the terminal's stderr open).
    # Its forked workers inherit the handler, but they leave by os._exit before atexit runs.
    atexit.register(os._exit, 0)
