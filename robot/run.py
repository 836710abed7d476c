"""Running a scenario of this robot: the library function behind ``flexrobot run``.

:func:`run_scenario` takes a scenario (a file, a shipped scenario's name, a parsed dict, or a
Scenario already loaded) and parameter overrides, runs it on the generic master and the chosen
engine and returns its summary, with this robot's metrics (:mod:`.metrics`); given an output
folder it writes ``results.csv``, ``summary.json``, the figures, the report page and the
animation there. It is the unit of work of sweeps and Monte Carlo studies: everything a run
depends on is in the scenario and the overrides.
"""

from __future__ import annotations

import platform
from pathlib import Path

import numpy as np

from ..cosim.components import make_components, warm_up
from ..cosim.master import Master, Recording, coupling_report
from ..cosim.results import evaluate_checks, prepare_output_dir, run_passed, write_csv, write_envelope, write_json
from ..cosim.scenario import Scenario
from ..plant.declaration import COORDINATES
from .metrics import metric_signals, metrics, signals, torque_bound
from .record import plant_record
from .scenario import load_scenario, told_delays


def run_scenario(source, overrides: dict | None = None, *, out_dir: Path | str | None = None,
                 engine: str = "fmpy", fmu_dir: Path | str | None = None, progress: bool = False,
                 plots: bool = True, checks: bool = True, animation: bool | None = None,
                 notify=None) -> dict:
    """Run a scenario with parameter overrides (``{"slow.Qs_ddelta": 1.0}``; none when ``source``
    is a Scenario loaded already, which carries its own) and return its summary; with ``out_dir``, also write results.csv, summary.json, the plots, report.html and,
    with ``animation`` (default: the scenario's ``output.animation``), animation.gif there (the
    folder is checked for writing before the run).

    Raises ScenarioError for an invalid scenario, override, engine or output folder; a failing
    component or a diverging simulation is not an exception: the summary says so. ``checks =
    False`` leaves the scenario's [[checks]] out. ``notify(message)``, if given, is told what
    takes long before the run: building the FMUs, compiling the physics kernels.
    """
    if isinstance(source, Scenario):
        if overrides:
            raise TypeError("run_scenario: a loaded Scenario carries its overrides; give none")
        scenario = source
    else:
        scenario = load_scenario(source, overrides)
    out = prepare_output_dir(out_dir, scenario.source) if out_dir is not None else None
    comps = make_components(scenario, engine, fmu_dir, notify)
    warm_up([s.fmu for s in scenario.components.values() if s.builtin], scenario.step_size, notify)
    refs = metric_signals(scenario)
    animation = scenario.animation if animation is None else bool(animation)
    needed = list(refs.values()) + (_animated(scenario) if animation and out is not None else [])
    record = scenario.record + [r for r in dict.fromkeys(needed) if r not in scenario.record]
    bar = _progress_bar(scenario.n_steps) if progress else None
    master = Master(comps, scenario.connections, algorithm=scenario.algorithm, order=scenario.order,
                    initialization=scenario.initialization, iterations=scenario.iterations,
                    tolerance=scenario.tolerance, record=record, record_every=scenario.record_every,
                    envelope=scenario.envelope, events=scenario.events,
                    progress=bar.update_to if bar else None, real_time=scenario.real_time)
    try:
        result = master.run(scenario.start_time, scenario.stop_time, scenario.step_size,
                            {n: s.parameters for n, s in scenario.components.items()})
    finally:
        if bar:
            bar.close()
    summary = _summary(scenario, engine, master, result, refs, checks)
    if out is not None:
        summary["files"] = _write(out, scenario, result, summary, plots, animation)
    return summary


def _summary(scenario: Scenario, engine, master, result, refs, with_checks) -> dict:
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
        "overrides": dict(scenario.overrides),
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
        **({"real_time": result.real_time} if result.real_time else {}),
    }


def _coupling(master, scenario: Scenario, result) -> dict:
    """The order and delays of the connections (as the algorithm states them), the iterations
    used (iterative coupling), and the host delays the controllers were told."""
    report = coupling_report(master.components, scenario.connections, master.algorithm, scenario.order)
    if result.iterations is not None:
        report["iterations"] = result.iterations
    told = told_delays(scenario)
    if told:
        report["input_delay"] = told
    return report


def _animated(scenario: Scenario) -> list[str]:
    """The plant's coordinates (see plant_record), which the animation draws: recorded whatever
    output.variables says."""
    plant = plant_record(scenario)
    return [f"{plant['instance']}.{n}" for n in COORDINATES] if plant else []


def _write(out: Path, scenario: Scenario, result, summary: dict, plots: bool, animation: bool) -> list[str]:
    """Write the run's files and return their names. A file that cannot be written is left out,
    the reason kept in ``summary["write_errors"]``, and every other file is written all the same."""
    from ..visuals.report import write_report

    recording = result.recording or Recording([])
    data, text = recording.array(), set(recording.text)
    cols = {c: recording.column(c) if i in text else data[:, i] for i, c in enumerate(recording.columns)}
    errors = []

    def attempt(what, write) -> list[str]:
        try:
            return write()
        except Exception as exc:  # noqa: BLE001 - one file's failure must not lose the others
            errors.append(f"{what}: {type(exc).__name__}: {exc}")
            return []

    files = attempt("results.csv", lambda: write_csv(out / "results.csv", recording) or ["results.csv"])
    if recording.envelope:
        files += attempt("envelope.csv", lambda: write_envelope(out / "envelope.csv", recording) or ["envelope.csv"])
    files.append("summary.json")
    if plots and recording.times:
        from ..visuals.plots import plot_results

        bound = summary["metrics"].get("tau_oj_bound")
        files += attempt("figures", lambda: [p.name for p in plot_results(
            np.asarray(recording.times), cols, out, {"tau_oj": bound} if bound else None, title=scenario.name,
            envelope=recording.envelope)])
    if animation and recording.times:
        from .animation import run_animation

        summary["animation"] = run_animation(out / "animation.gif", recording.times, cols, summary)
        files += ["animation.gif"] if "error" not in summary["animation"] else []
    summary["files"] = files + ["report.html"]
    if not attempt("report.html", lambda: write_report(out, summary, files) and ["report.html"]):
        summary["files"].remove("report.html")
    if errors:
        summary["write_errors"] = errors
    write_json(out / "summary.json", summary)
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
