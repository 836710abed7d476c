"""What runs on a Dask worker: one run of the sweep (:func:`run_one`), and the warm-up each worker
process pays once (:class:`WarmUp`).

The costly first use of a process is process-wide state that every later run reuses: the plant
kernels (numba, loaded from its disk cache or compiled), each FMU extracted once with its binary
kept loaded (:func:`flexrobot.cosim.components.fmu.extracted`), the imported modules. The plugin
runs one short run of the sweep's scenario when the worker starts (also a worker that replaces a
lost one), so the runs that follow pay none of it; the FMUs themselves are built once, in the
client, before anything is submitted, and every worker loads those files. A local cluster's
workers start with the modules and the units' kernels loaded already (:mod:`.preload`): there
the plugin's run costs what is left, mostly the FMUs' extraction.
"""

from __future__ import annotations

import asyncio
import atexit
import logging
import multiprocessing.util
import os
import shutil
import time

from distributed import WorkerPlugin

log = logging.getLogger(__name__)


def run_one(scenario: str, overrides: dict, engine: str, fmu_dir: str | None) -> dict:
    """One run: run_scenario(scenario, overrides) on ``engine``, no files, no plots. Returns
    completed, passed, stop_reason, t_end, wall_time_s and metrics; a run that raises returns
    completed = False with the exception as the reason and metrics None."""
    from ..robot.run import run_scenario

    start = time.perf_counter()
    try:
        s = run_scenario(scenario, overrides, engine=engine, fmu_dir=fmu_dir, plots=False)
    except Exception as exc:  # noqa: BLE001 - a run's failure is a row of the table
        return {"completed": False, "passed": False, "stop_reason": f"error: {type(exc).__name__}: {exc}",
                "t_end": None, "wall_time_s": time.perf_counter() - start, "metrics": None}
    return {k: s[k] for k in ("completed", "passed", "stop_reason", "t_end", "wall_time_s", "metrics")}


class WarmUp(WorkerPlugin):
    """Pays a worker process's first-use costs once, with a run of a few steps of the sweep's
    scenario (no events, no checks), off the worker's event loop."""

    def __init__(self, name: str, scenario: str, overrides: dict, engine: str, fmu_dir: str | None):
        self.name = name  # Dask keeps one plugin per name: one per sweep
        self.args = (scenario, overrides, engine, fmu_dir)

    async def setup(self, worker) -> None:
        await asyncio.get_running_loop().run_in_executor(None, self.warm)

    def warm(self) -> None:
        result = run_one(*self.args)
        if result["metrics"] is None:  # the sweep's runs will say why, row by row
            log.warning("flexrobot warm-up run failed: %s", result["stop_reason"])
        if self.args[2] == "fmpy":
            # a forked worker (the local cluster's) leaves by os._exit: no atexit handler runs
            # there, multiprocessing's finalizers do
            multiprocessing.util.Finalize(None, _remove_extracted_fmus, exitpriority=0)
            atexit.register(_leave_before_fmu_teardown)


def _remove_extracted_fmus() -> None:
    from ..cosim.components.fmu import extracted_folders

    for folder in extracted_folders():
        shutil.rmtree(folder, ignore_errors=True)


def _leave_before_fmu_teardown() -> None:
    """pythonfmu 0.7.0's binaries can corrupt the heap when the interpreter tears them down
    (glibc then prints 'free(): corrupted ...'; tests/fmu_worker.py leaves early for the same
    reason). Registered last, this runs first at the exit of a spawned worker (``dask worker``'s):
    it removes the extracted FMUs, which the skipped handlers would have, and leaves the worker
    process before the teardown."""
    _remove_extracted_fmus()
    logging.shutdown()
    os._exit(0)
