"""Running a scenario: the library function behind ``flexrobot run``.

:func:`run_scenario` takes a scenario (a file, a shipped scenario's name, or a parsed dict) and
parameter overrides, runs it on the chosen engine and returns its summary; given an output folder
it writes ``results.csv``, ``summary.json``, the plots and the report page there. It is the unit
of work of sweeps and Monte Carlo studies: everything a run depends on is in the scenario and the
overrides.
"""

from __future__ import annotations

import platform
import threading
import time
from pathlib import Path

import numpy as np

from ..contract import unit_class
from .components import make_components
from .master import Master, coupling_report
from .results import (evaluate_checks, metric_signals, metrics, plant_record, prepare_output_dir,
                      run_passed, signals, torque_bound, write_csv, write_json)
from .scenario import Scenario, load_scenario


def run_scenario(source, overrides: dict | None = None, *, out_dir: Path | str | None = None,
                 engine: str = "fmpy", fmu_dir: Path | str | None = None, progress: bool = False,
                 plots: bool = True, checks: bool = True, animation: bool | None = None,
                 notify=None) -> dict:
    """Run a scenario with parameter overrides (``{"slow.Qs_ddelta": 1.0}``) and return its
    summary; with ``out_dir``, also write results.csv, summary.json, the plots, report.html and,
    with ``animation`` (default: the scenario's ``output.animation``), animation.gif there (the
    folder is checked for writing before the run).

    Raises ScenarioError for an invalid scenario, override, engine or output folder; a failing
    component or a diverging simulation is not an exception: the summary says so. ``checks =
    False`` leaves the scenario's [[checks]] out. ``notify(message)``, if given, is told what
    takes long before the run: building the FMUs, compiling the physics kernels.
    """
    scenario = load_scenario(source, overrides)
    out = prepare_output_dir(out_dir, scenario.source) if out_dir is not None else None
    comps = make_components(scenario, engine, fmu_dir, notify)
    warm_up(scenario, notify)
    refs = metric_signals(scenario)
    animation = scenario.animation if animation is None else bool(animation)
    needed = list(refs.values()) + (_animated(scenario) if animation and out is not None else [])
    record = scenario.record + [r for r in dict.fromkeys(needed) if r not in scenario.record]
    bar = _progress_bar(scenario.n_steps) if progress else None
    master = Master(comps, scenario.connections, algorithm=scenario.algorithm, order=scenario.order,
                    initialization=scenario.initialization, iterations=scenario.iterations,
                    tolerance=scenario.tolerance, record=record,
                    record_every=scenario.record_every, events=scenario.events,
                    progress=bar.update_to if bar else None)
    try:
        result = master.run(scenario.start_time, scenario.stop_time, scenario.step_size,
                            {n: s.parameters for n, s in scenario.components.items()})
    finally:
        if bar:
            bar.close()
    summary = _summary(scenario, overrides, engine, master, result, refs, checks)
    if out is not None:
        summary["files"] = _write(out, scenario, result, summary, plots, animation)
    return summary


def warm_up(scenario: Scenario, notify=None, after: float = 1.0) -> None:
    """Compile the kernels of the built-in units the scenario uses (numba, cached on disk: long
    only on a first run), or load them in this process, by two steps of each with its defaults
    (a unit's first step takes another path than the steps after it) and a read of its lazy
    outputs, so that the run's own steps pay neither; the FMUs of a Python host share them.
    ``notify`` hears of it when it takes longer than ``after`` seconds."""
    mids = sorted({s.fmu for s in scenario.components.values() if s.builtin})
    if not mids:
        return
    start, told = time.perf_counter(), []

    def tell():
        told.append(True)
        notify("compiling the physics kernels (first run only) ...")

    timer = threading.Timer(after, tell) if notify else None
    if timer:
        timer.start()
    for mid in mids:
        unit = unit_class(mid)()
        unit.initialize(0.0)
        for k in range(2):
            unit.do_step(k * scenario.step_size, scenario.step_size)
        unit.refresh_outputs()
    if timer:
        timer.cancel()
        timer.join()
        if told:
            notify(f"compiled in {time.perf_counter() - start:.1f} s")


def _summary(scenario: Scenario, overrides, engine, master, result, refs, with_checks) -> dict:
    data = result.array()
    columns = {c: data[:, i] for i, c in enumerate(result.columns)}
    sig = signals(columns, refs)
    times = np.asarray(result.times)
    bound = torque_bound(scenario)
    checks = evaluate_checks(scenario, result, columns, sig) if with_checks else []
    return {
        "scenario": scenario.name,
        "description": scenario.description,
        "source": scenario.source,
        "overrides": dict(overrides or {}),
        "engine": engine,
        "completed": result.completed,
        "stop_reason": result.stop_reason,
        "failed_component": result.failed_component,
        "t_end": result.t_end,
        "steps": result.steps,
        "wall_time_s": result.wall_time_s,
        "metrics": metrics(times, sig, bound),
        "checks": checks,
        "passed": run_passed(result, checks, scenario),
        "plant": plant_record(scenario),
        "coupling": _coupling(master, scenario, result),
        "experiment": {"start_time": scenario.start_time, "stop_time": scenario.stop_time,
                       "step_size": scenario.step_size, "algorithm": scenario.algorithm,
                       "initialization": scenario.initialization,
                       "output_interval": scenario.step_size * scenario.record_every},
        "host": {"python": platform.python_version(), "machine": platform.machine()},
    }


def _coupling(master, scenario: Scenario, result) -> dict:
    """The order and delays of the connections, and the iterations used (iterative coupling)."""
    report = coupling_report(master.components, scenario.connections, scenario.algorithm, scenario.order)
    if result.iterations is not None:
        report["iterations"] = result.iterations
    if scenario.host_delays:
        report["input_delay"] = scenario.host_delays
    return report


def _animated(scenario: Scenario) -> list[str]:
    """The plant's coordinates (see plant_record), which the animation draws: recorded whatever
    output.variables says."""
    from ..plant.declaration import COORDINATES

    plant = plant_record(scenario)
    return [f"{plant['instance']}.{n}" for n in COORDINATES] if plant else []


def _write(out: Path, scenario: Scenario, result, summary: dict, plots: bool, animation: bool) -> list[str]:
    data = result.array()
    write_csv(out / "results.csv", result.times, result.columns, data)
    files = ["results.csv", "summary.json"]
    cols = {c: data[:, i] for i, c in enumerate(result.columns)}
    if plots and result.times:
        from ..visuals.plots import plot_results

        bound = summary["metrics"].get("tau_oj_bound")
        files += [p.name for p in plot_results(np.asarray(result.times), cols, out,
                                               {"tau_oj": bound} if bound else None, title=scenario.name)]
    if animation and result.times:
        from ..visuals.animate import run_animation

        summary["animation"] = run_animation(out / "animation.gif", result.times, cols, summary)
        files += ["animation.gif"] if "error" not in summary["animation"] else []
    from ..visuals.report import write_report

    summary["files"] = files + ["report.html"]
    write_json(out / "summary.json", summary)
    write_report(out, summary, files)
    return summary["files"]


def _progress_bar(n_steps: int):
    from tqdm import tqdm

    bar = tqdm(total=n_steps, unit="step", delay=2.0, mininterval=0.5, leave=False, dynamic_ncols=True)
    stride = max(1, n_steps // 200)

    def update_to(k, n):
        if k % stride == 0 or k == n:
            bar.update(k - bar.n)

    bar.update_to = update_to
    return bar
