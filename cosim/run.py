"""Running a scenario: the library function behind ``flexrobot run``.

:func:`run_scenario` takes a scenario file (or parsed dict) and parameter overrides, runs it on
the chosen engine and returns its summary; it writes ``results.csv``, ``summary.json`` and the
plots when given an output folder. It is the unit of work for sweeps and Monte Carlo studies:
everything a run depends on is in the scenario and the overrides.
"""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from .engine import Master, RunResult, coupling_report
from .scenario import Scenario, load_scenario

ENGINES = ("fmpy", "direct")
_AXES = ("0", "1", "2")


def _components(scenario: Scenario, engine: str, fmu_dir: Path | None):
    from .fmu import FMUComponent

    comps = {}
    if engine == "direct":
        from .direct import unit_component

        for name, spec in scenario.components.items():
            if not spec.builtin:
                raise ValueError(f"{scenario.source}: components.{name}: the direct engine runs only "
                                 f"the built-in units, not {spec.fmu}; use --engine fmpy")
            comps[name] = unit_component(name, spec.fmu)
        return comps
    built = {}
    if any(s.builtin for s in scenario.components.values()):
        from .build import DEFAULT_OUT, ensure_fmus

        built = ensure_fmus(fmu_dir or DEFAULT_OUT)
    for name, spec in scenario.components.items():
        comps[name] = FMUComponent(name, built[spec.fmu] if spec.builtin else spec.fmu)
    return comps


def _find(scenario: Scenario, comps, variable: str, causality="output") -> str | None:
    """The first '<instance>.<variable>' of that causality in the scenario."""
    for name in scenario.components:
        v = comps[name].variables.get(variable)
        if v is not None and v.causality == causality:
            return f"{name}.{variable}"
    return None


def _metric_signals(scenario, comps) -> dict:
    names = ["q_b", "sigma_1", "sigma_2", "delta_11", "delta_12", "delta_21", "delta_22",
             "tau_0", "tau_ns1", "tau_ns2", "tau_m1", "tau_m2"]
    names += [f"q_{i}" for i in _AXES] + [f"qd_{i}" for i in _AXES]
    return {n: ref for n in names if (ref := _find(scenario, comps, n))}


def _torque_bound(scenario) -> list | None:
    """k0 + k1 + k2 + gamma (eq. 49) of the first built-in SlowRLC."""
    from ..controllers import SlowController
    from ..controllers.units import SlowUnit

    for spec in scenario.components.values():
        if spec.builtin and spec.fmu == "SlowRLC":
            ctl = SlowController(SlowUnit(**spec.parameters).slow_params())
            p = ctl.params
            return (np.add(np.add(p.K_0, p.K_1), p.K_2) + ctl.gamma).tolist()
    return None


def _stat(values: np.ndarray, stat: str) -> float:
    if values.size == 0:
        return math.nan
    return {"final": lambda v: v[-1], "max_abs": lambda v: np.max(np.abs(v)),
            "rms": lambda v: np.sqrt(np.mean(v**2)), "max": np.max, "min": np.min,
            "mean": np.mean}[stat](values).item()


def _signals(result: RunResult, sig: dict) -> dict:
    """Recorded arrays by metric name, plus tracking_error_i = qd_i - q_i."""
    data = result.array()
    col = {c: data[:, i] for i, c in enumerate(result.columns)}
    out = {n: col[ref] for n, ref in sig.items() if ref in col}
    for i in _AXES:
        if f"qd_{i}" in out and f"q_{i}" in out:
            out[f"tracking_error_{i}"] = out[f"qd_{i}"] - out[f"q_{i}"]
    return out


def metrics(times: np.ndarray, s: dict, bound) -> dict:
    """The summary metrics of DESIGN.md from the recorded signals (absent signals are skipped)."""
    m = {}
    err = [s.get(f"tracking_error_{i}") for i in _AXES]
    if all(e is not None for e in err) and len(times):
        m["final_error"] = [abs(float(e[-1])) for e in err]
        m["rms_error"] = [_stat(e, "rms") for e in err]
        half = times >= times[0] + 0.5 * (times[-1] - times[0])
        m["rms_error_second_half"] = [_stat(e[half], "rms") for e in err]
    tau = [s.get(n) for n in ("tau_0", "tau_ns1", "tau_ns2")]
    if all(t is not None for t in tau):
        m["peak_tau_oj"] = [_stat(t, "max_abs") for t in tau]
        if bound is not None:
            m["tau_oj_bound"] = bound
            m["tau_oj_within_bound"] = bool(all(p <= b + 1e-9 for p, b in zip(m["peak_tau_oj"], bound)))
    tm = [s.get(n) for n in ("tau_m1", "tau_m2")]
    if all(t is not None for t in tm):
        m["peak_tau_m"] = [_stat(t, "max_abs") for t in tm]
    deform = {n: s[n] for n in ("q_b", "sigma_1", "sigma_2", "delta_11", "delta_12", "delta_21", "delta_22") if n in s}
    if deform:
        m["peak_deformation"] = {n: _stat(v, "max_abs") for n, v in deform.items()}
        m["rms_deformation"] = {n: _stat(v, "rms") for n, v in deform.items()}
    return m


def evaluate_checks(scenario: Scenario, result: RunResult, signals: dict) -> list[dict]:
    out = []
    times = np.asarray(result.times)
    data = result.array()
    for c in scenario.checks:
        if c.diverges_before is not None:
            passed = (not result.completed) and result.t_end < c.diverges_before
            out.append({"name": c.name, "passed": passed, "detail":
                        f"stopped at t = {result.t_end:g} s ({result.stop_reason})" if not result.completed
                        else f"completed to t = {result.t_end:g} s without diverging"})
            continue
        series = signals.get(c.variable) if c.variable.startswith("tracking_error_") else (
            data[:, result.columns.index(c.variable)] if c.variable in result.columns else None)
        if series is None:
            out.append({"name": c.name, "passed": False, "detail": f"{c.variable} was not recorded"})
            continue
        sel = np.ones(len(times), bool) if c.window is None else (times >= c.window[0] - 1e-12) & (times <= c.window[1] + 1e-12)
        value = _stat(series[sel], c.stat)
        ok = math.isfinite(value) and (c.max is None or value <= c.max) and (c.min is None or value >= c.min)
        if c.window is not None and c.window[1] > scenario.stop_time + 1e-12:
            ok, note = False, f"; the window ends after stop_time = {scenario.stop_time:g} s"
        elif not result.completed and (c.window is None or result.t_end < c.window[1] - 1e-12):
            ok, note = False, f"; the run stopped at t = {result.t_end:g} s"
        else:
            note = ""
        limits = " and ".join(x for x in (f">= {c.min:g}" if c.min is not None else "",
                                          f"<= {c.max:g}" if c.max is not None else "") if x)
        window = f" over [{c.window[0]:g}, {c.window[1]:g}] s" if c.window else ""
        out.append({"name": c.name, "passed": bool(ok), "value": value,
                    "detail": f"{c.stat}({c.variable}){window} = {value:.6g}, required {limits}{note}"})
    return out


def write_csv(path: Path, result: RunResult) -> None:
    data = np.column_stack([np.asarray(result.times), result.array()]) if result.times else np.zeros((0, 1 + len(result.columns)))
    header = ",".join(["time", *result.columns])
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.17g")


def run_scenario(source, overrides: dict | None = None, *, out_dir: Path | str | None = None,
                 engine: str = "fmpy", fmu_dir: Path | str | None = None, progress: bool = False,
                 plots: bool = True) -> dict:
    """Run a scenario (path or dict) with parameter overrides (``{"slow.Qs_ddelta": 1.0}``) and
    return its summary; with ``out_dir``, also write results.csv, summary.json and the plots.

    Raises ScenarioError for an invalid scenario, ValueError for an unknown engine; a failing
    component or a diverging simulation is not an exception: the summary says so.
    """
    if engine not in ENGINES:
        raise ValueError(f"unknown engine {engine!r} (one of {', '.join(ENGINES)})")
    scenario = load_scenario(source, overrides)
    comps = _components(scenario, engine, Path(fmu_dir) if fmu_dir else None)
    signals = _metric_signals(scenario, comps)
    record = scenario.record + [r for r in signals.values() if r not in scenario.record]
    bar = _progress_bar(scenario.n_steps) if progress else None
    master = Master(comps, scenario.connections, algorithm=scenario.algorithm,
                    initialization=scenario.initialization, record=record,
                    record_every=scenario.record_every, events=scenario.events,
                    progress=bar.update_to if bar else None)
    try:
        result = master.run(scenario.start_time, scenario.stop_time, scenario.step_size,
                            {n: s.parameters for n, s in scenario.components.items()})
    finally:
        if bar:
            bar.close()
    sig = _signals(result, signals)
    times = np.asarray(result.times)
    bound = _torque_bound(scenario)
    checks = evaluate_checks(scenario, result, sig)
    summary = {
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
        "passed": (result.completed or any(c.diverges_before is not None for c in scenario.checks))
                  and all(c["passed"] for c in checks),
        "coupling": coupling_report(comps, scenario.connections, scenario.algorithm),
        "experiment": {"start_time": scenario.start_time, "stop_time": scenario.stop_time,
                       "step_size": scenario.step_size, "algorithm": scenario.algorithm,
                       "initialization": scenario.initialization,
                       "output_interval": scenario.step_size * scenario.record_every},
        "host": {"python": platform.python_version(), "machine": platform.machine()},
    }
    if out_dir is not None:
        out = Path(out_dir)
        out.mkdir(parents=True, exist_ok=True)
        write_csv(out / "results.csv", result)
        files = ["results.csv", "summary.json"]
        if plots and len(times):
            from .plots import plot_results

            cols = {c: result.array()[:, i] for i, c in enumerate(result.columns)}
            files += [p.name for p in plot_results(times, cols, out, {"tau_oj": bound} if bound else None,
                                                   title=scenario.name)]
        summary["files"] = files
        (out / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default))
    return summary


def _json_default(x):
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    raise TypeError(type(x).__name__)


def _progress_bar(n_steps: int):
    from tqdm import tqdm

    bar = tqdm(total=n_steps, unit="step", delay=2.0, mininterval=0.5, leave=False, dynamic_ncols=True)
    stride = max(1, n_steps // 200)

    def update_to(k, n):
        if k % stride == 0 or k == n:
            bar.update(k - bar.n)

    bar.update_to = update_to
    return bar
