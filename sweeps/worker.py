"""What runs on a Dask worker: one run of the sweep (:func:`run_one`), and the warm-up each worker
process pays once (:class:`WarmUp`).

The costly first use of a process is process-wide state that every later run reuses: the plant
kernels (numba, loaded from its disk cache or compiled), each FMU extracted once with its binary
kept loaded (:func:`flexrobot.cosim.components.fmu.extracted`), the imported modules. The plugin
runs one short run of the sweep's scenario when the worker starts (also a worker that replaces a
lost one), so the runs that follow pay none of it; the FMUs themselves are built once, in the
client, before anything is submitted, and every worker loads those files.
"""

from __future__ import annotations

import asyncio
import logging
import time

from distributed import WorkerPlugin

log = logging.getLogger(__name__)


def run_one(scenario: str, overrides: dict, engine: str, fmu_dir: str | None) -> dict:
    """One run: run_scenario(scenario, overrides) on ``engine``, no files, no plots. Returns
    completed, passed, stop_reason, t_end, wall_time_s and metrics; a run that raises returns
    completed = False with the exception as the reason and metrics None."""
    from ..cosim.run import run_scenario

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
