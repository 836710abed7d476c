"""Running a sweep: the library function behind ``flexrobot sweep``.

:func:`run_sweep` validates the sweep file, builds the FMUs once, starts a local Dask cluster
(or connects to a scheduler), registers the warm-up plugin, submits every run that runs.csv does
not hold yet, appends each row as its run finishes, then evaluates the sweep's [[checks]],
draws the plots and writes sweep.json. It returns the table as a pandas DataFrame whose
``attrs`` hold what sweep.json holds.

Runs that fail are rows (``completed = false``, the reason in ``stop_reason``). A worker lost
while running a run has its runs rescheduled by Dask on the other workers (or its restarted
self); a run that was running on ``distributed.scheduler.allowed-failures`` + 1 workers (4 by
default) that all died is recorded as failed, with Dask's KilledWorker as the reason.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import threading
import time
import uuid
from dataclasses import dataclass
from pathlib import Path

from ..contract import ScenarioError
from ..cosim.components import ENGINES
from ..cosim.results import prepare_output_dir, write_json
from . import checks as sweep_checks
from . import designs
from .cluster import dask_client, start_local_workers
from .load import load_sweep
from .table import RunsFile, columns, finished_runs, metric_columns, row

RESULTS_ROOT = Path("results/sweeps")


@dataclass(frozen=True)
class Planned:
    """One run: its parameters and derived keys (the row's columns) and its overrides."""

    values: dict
    overrides: dict


def plan(sweep) -> list[Planned]:
    """Every run of the sweep in design order; ScenarioError if a [derived] expression cannot be
    evaluated at some point (e.g. a division by zero)."""
    out, problems = [], []
    for i, values in enumerate(designs.points(sweep)):
        try:
            derived = designs.derived_values(sweep, values)
        except ArithmeticError as exc:
            problems.append(f"derived: run {i} ({values}): {type(exc).__name__} ({exc})")
            continue
        out.append(Planned({**values, **derived}, designs.run_overrides(sweep, values)))
    if problems:
        raise ScenarioError(sweep.source, problems)
    return out


def _import_in_background(names) -> None:
    """Import the modules in a daemon thread (an import the main thread asks for meanwhile waits
    for it): on a cold start they cost about as much as a sweep of a few short runs, which leave
    this process waiting on the workers. A module that fails to import is left to the import
    that needs it, which says why."""

    def load():
        for name in names:
            try:
                importlib.import_module(name)
            except Exception:  # noqa: BLE001 - reported where it is used
                return

    threading.Thread(target=load, daemon=True, name="flexrobot-finish-imports").start()


def fingerprint(sweep, engine: str) -> str:
    """What decides the rows (the scenario file's bytes, [set], [parameters], [derived],
    [design], [classify], the engine), hashed: --resume refuses a sweep.json of another one,
    and accepts changed [[checks]] (they are evaluated on the whole table at the end)."""
    data = {"scenario": hashlib.sha256(Path(sweep.scenario).read_bytes()).hexdigest(),
            "set": sweep.set, "parameters": sweep.data["parameters"],
            "derived": {k: text for k, (text, _) in sweep.derived.items()},
            "design": [sweep.design, sweep.samples, sweep.seed], "classify": sweep.data.get("classify", {}),
            "engine": engine}
    return hashlib.sha256(json.dumps(data, sort_keys=True, default=str).encode()).hexdigest()


def run_sweep(source, *, scheduler: str | None = None, workers: int | None = None,
              engine: str = "fmpy", out_dir: Path | str | None = None, resume: bool = False,
              fmu_dir: Path | str | None = None, progress: bool = False, plots: bool = True,
              log=None):
    """Run a sweep file (a path, or a shipped sweep's name) on Dask and return runs.csv as a
    pandas DataFrame (sorted by ``run``; ``attrs`` holds sweep.json: counts, checks, passed).

    scheduler: a scheduler's address (``tcp://HOST:PORT``) or scheduler file; None starts a
    local cluster of ``workers`` processes (default: one per core), one thread each. resume:
    run only the rows runs.csv in ``out_dir`` lacks (the same sweep, checked by its
    fingerprint). log: called with lines for the user (the dashboard address, the counts).
    Raises ScenarioError for a bad sweep file, engine or output folder, before any run.
    """
    lap = _Laps()
    sweep = load_sweep(source)
    if engine not in ENGINES:
        raise ScenarioError(sweep.source, [f"engine: unknown engine {engine!r} (one of {', '.join(ENGINES)})"])
    runs = plan(sweep)
    scenario = sweep.probe
    cols = columns(sweep, metric_columns(scenario))
    out = prepare_output_dir(out_dir or RESULTS_ROOT / sweep.name, sweep.source)
    digest = fingerprint(sweep, engine)
    todo = _todo(out, sweep, cols, digest, resume, len(runs))
    lap("validation")
    if todo and scheduler is None:
        start_local_workers()  # they load in their own process while this one goes on
    fmus = _prepare_engine(sweep, scenario, engine, fmu_dir, log)
    earlier = _earlier(out) if len(todo) < len(runs) else {}
    info = {**earlier, **_info(sweep, engine, digest, len(runs), out)}
    write_json(out / "sweep.json", {**info, "status": "running"})
    lap("preparation")
    if todo:
        from ..visuals.sweep_plots import MATPLOTLIB_MODULES

        # what the finish imports (pandas reads runs.csv back; the plots), loaded while the runs run
        _import_in_background(("pandas",) + (MATPLOTLIB_MODULES if plots else ()))
        with dask_client(scheduler, workers) as client, RunsFile(out / "runs.csv", cols) as table:
            info.update(scheduler=client.scheduler.address, workers=len(client.scheduler_info()["workers"]),
                        dashboard=client.dashboard_link)
            (log or (lambda line: None))(f"dashboard: {client.dashboard_link}")
            lap("cluster")
            _execute(client, sweep, runs, todo, table, engine, fmus, _warm_overrides(sweep), digest, progress, lap)
        lap("close")
    return _finish(out, sweep, info, earlier.get("wall_time_s", 0.0), plots, lap)


class _Laps(dict):
    """name -> seconds since the previous lap: where a sweep's wall time went (sweep.json's
    ``phases_s``: this invocation's)."""

    def __init__(self):
        super().__init__()
        self.start = self._last = time.perf_counter()

    def __call__(self, name: str) -> None:
        now = time.perf_counter()
        self[name], self._last = now - self._last, now


def _todo(out: Path, sweep, cols, digest: str, resume: bool, n: int) -> list[int]:
    runs_csv, info_json = out / "runs.csv", out / "sweep.json"
    has_rows = runs_csv.exists() and runs_csv.stat().st_size > 0
    if not resume:
        if has_rows:
            raise ScenarioError(sweep.source, [f"--out {out}: holds runs.csv of an earlier sweep; --resume "
                                               f"finishes it, or remove it (or choose another --out) to start again"])
        return list(range(n))
    if not has_rows:
        return list(range(n))
    try:
        earlier = json.loads(info_json.read_text()).get("fingerprint")
    except (OSError, ValueError):
        earlier = None
    if earlier != digest:
        raise ScenarioError(sweep.source, [f"--resume: {out} holds a different sweep (its sweep.json "
                                           f"{'is missing or unreadable' if earlier is None else 'has another fingerprint'}: "
                                           f"the sweep file's runs, its scenario file or the engine changed)"])
    done = finished_runs(runs_csv, cols)
    if isinstance(done, str):
        raise ScenarioError(sweep.source, [f"--resume: {done}"])
    return [i for i in range(n) if i not in done]


def _earlier(out: Path) -> dict:
    """What the sweep.json of the sweep being resumed says about where and how long it ran."""
    data = json.loads((out / "sweep.json").read_text())
    return {k: data[k] for k in ("scheduler", "workers", "dashboard", "wall_time_s") if data.get(k) is not None}


def _prepare_engine(sweep, scenario, engine: str, fmu_dir, log=None) -> str | None:
    """The folder of the built FMUs (built here, once, where missing or stale), or None."""
    builtin = [s for s in scenario.components.values() if s.builtin]
    if engine == "direct":
        foreign = [f"components.{n}: the direct engine runs only the built-in units, not {s.fmu}"
                   for n, s in scenario.components.items() if not s.builtin]
        if foreign:
            raise ScenarioError(sweep.source, foreign)
        return None
    if not builtin:
        return None
    from ..cosim.build import DEFAULT_OUT, ensure_fmus

    folder = Path(fmu_dir or DEFAULT_OUT).resolve()
    ensure_fmus(folder, log)
    return str(folder)


def _warm_overrides(sweep) -> dict:
    """The probe's overrides (valid by construction) cut to two output intervals, without events
    or checks."""
    s = sweep.probe
    stop = s.start_time + 2 * s.record_every * s.step_size
    return {**sweep.probe_overrides, "experiment.stop_time": stop, "events": [], "checks": []}


def _execute(client, sweep, runs, todo, table: RunsFile, engine, fmus, warm, digest, progress, lap) -> None:
    """Warm the workers up, submit the runs in ``todo`` and append each row as it arrives."""
    from distributed import as_completed
    from tqdm import tqdm

    from .worker import WarmUp, run_one

    plugin = WarmUp(f"flexrobot-warm-up-{digest[:12]}", str(sweep.scenario), warm, engine, fmus)
    client.register_plugin(plugin)  # returns when every worker ran it
    lap("warm_up")
    token = uuid.uuid4().hex[:8]
    futures = {client.submit(run_one, str(sweep.scenario), runs[i].overrides, engine, fmus,
                             key=f"flexrobot-run-{token}-{i}", pure=False, priority=-i): i for i in todo}
    bar = tqdm(total=len(todo), unit="run", disable=not progress, dynamic_ncols=True)
    counts = {"completed": 0, "stopped": 0}
    try:
        for fut in as_completed(futures):
            i = futures.pop(fut)
            result = fut.result() if fut.status == "finished" else _lost(fut)
            counts["completed" if result["completed"] else "stopped"] += 1
            table.append(row(i, runs[i].values, result, sweep_checks.outcome(result, sweep.classify)))
            bar.set_postfix(counts, refresh=False)
            bar.update()
            fut.release()
    finally:
        bar.close()
        client.unregister_worker_plugin(plugin.name)
    lap("runs")


def _lost(fut) -> dict:
    """The row of a run that left no result: its workers died (KilledWorker), the task itself
    failed outside run_one's guard, or the scheduler dropped it."""
    if fut.status == "cancelled":
        reason = "cancelled: the scheduler dropped the run"
    else:
        exc = fut.exception()
        kind = "worker lost" if type(exc).__name__ == "KilledWorker" else "error"
        reason = f"{kind}: {type(exc).__name__}: {' '.join(str(exc).split())}"
    return {"completed": False, "passed": False, "stop_reason": reason, "t_end": None,
            "wall_time_s": None, "metrics": None}


def _info(sweep, engine: str, digest: str, n: int, out: Path) -> dict:
    c = sweep.classify
    return {"name": sweep.name, "description": sweep.description, "file": sweep.source, "out": str(out),
            "scenario": str(sweep.scenario), "fingerprint": digest, "engine": engine,
            "design": {"kind": sweep.design, "samples": sweep.samples, "seed": sweep.seed},
            "set": sweep.set, "parameters": sweep.data["parameters"],
            "derived": {k: text for k, (text, _) in sweep.derived.items()},
            "classify": {"metric": c.metric, "converged_below": c.converged_below,
                         "diverged_above": c.diverged_above}, "runs": n}


def _finish(out: Path, sweep, info: dict, wall_before: float, plots: bool, lap: _Laps):
    """Read runs.csv back, evaluate the checks, draw the plots, write sweep.json and report.html.
    wall_before: the wall time of the invocations before this one (--resume)."""
    import pandas as pd

    table = pd.read_csv(out / "runs.csv", engine="python")  # Python's float(): exact round trip
    table = table.sort_values("run", kind="stable").reset_index(drop=True)
    results = sweep_checks.evaluate(sweep.checks, table)
    files = ["runs.csv", "sweep.json"]
    if plots and len(table):
        from ..visuals.sweep_plots import plot_sweep

        from ..robot.metrics import metric_unit

        classify = {**info["classify"], "unit": metric_unit(info["classify"]["metric"])}
        files += [p.name for p in plot_sweep(table, [p.key for p in sweep.parameters], out,
                                             design=sweep.design, title=sweep.name, classify=classify)]
    outcomes = table["outcome"].value_counts()
    lap("finish")
    wall = wall_before + time.perf_counter() - lap.start
    info.update(status="done" if len(table) == info["runs"] else "incomplete", wall_time_s=wall,  # all invocations
                phases_s=dict(lap),
                counts={"rows": len(table), "completed": int(table["completed"].sum()),
                        "stopped": int((~table["completed"].astype(bool)).sum()),
                        "passed": int(table["passed"].sum()),
                        "outcomes": {k: int(outcomes.get(k, 0)) for k in sweep_checks.OUTCOMES}},
                checks=results, passed=all(r["passed"] for r in results), files=files + ["report.html"])
    write_json(out / "sweep.json", info)
    from ..visuals.report import write_sweep_report

    write_sweep_report(out, table, info, [f for f in files if f.endswith(".png")])
    table.attrs.update(info)
    return table
