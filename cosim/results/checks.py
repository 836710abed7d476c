"""A scenario's [[checks]] evaluated on a run: each passes, fails or is skipped, with the reason.

A check applies only where the run covers it: a window (or, without one, the whole run) that the
run did not reach, because the stop time is earlier or the run stopped, is *skipped*, not failed;
``diverges_before = t`` is skipped when the run completed but ended before t. ``passed`` of a
summary counts only the checks that apply.
"""

from __future__ import annotations

import math

import numpy as np

_EPS = 1e-12
#: the statistics a check (or a metric) takes of a series
STATS = {"final": lambda v: v[-1], "max_abs": lambda v: np.max(np.abs(v)),
         "rms": lambda v: np.sqrt(np.mean(v**2)), "max": np.max, "min": np.min, "mean": np.mean}


def stat(values: np.ndarray, name: str) -> float:
    """One statistic of a series (a name of STATS; nan when empty)."""
    if values.size == 0:
        return math.nan
    return STATS[name](values).item()


def _skip(check, reason: str) -> dict:
    return {"name": check.name, "status": "skipped", "passed": None, "detail": reason}


def _diverges(check, result, stop_time: float) -> dict:
    if result.completed and stop_time < check.diverges_before:
        return _skip(check, f"the run ends at t = {stop_time:g} s, before {check.diverges_before:g} s")
    passed = (not result.completed) and result.t_end < check.diverges_before
    detail = (f"stopped at t = {result.t_end:g} s ({result.stop_reason})" if not result.completed
              else f"completed to t = {result.t_end:g} s without diverging")
    return {"name": check.name, "status": "pass" if passed else "fail", "passed": passed, "detail": detail}


def _statistic(check, result, times, series, stop_time: float) -> dict:
    covered = result.t_end if not result.completed else stop_time
    end = check.window[1] if check.window else stop_time
    if end > covered + _EPS or (not result.completed and check.window is None):
        why = (f"the run stopped at t = {result.t_end:g} s" if not result.completed
               else f"the run ends at t = {stop_time:g} s")
        return _skip(check, f"{why}; the window ends at {end:g} s")
    sel = np.ones(len(times), bool) if check.window is None else (
        (times >= check.window[0] - _EPS) & (times <= check.window[1] + _EPS))
    value = stat(series[sel], check.stat)
    passed = math.isfinite(value) and (check.max is None or value <= check.max) and (
        check.min is None or value >= check.min)
    limits = " and ".join(x for x in (f">= {check.min:g}" if check.min is not None else "",
                                      f"<= {check.max:g}" if check.max is not None else "") if x)
    window = f" over [{check.window[0]:g}, {check.window[1]:g}] s" if check.window else ""
    return {"name": check.name, "status": "pass" if passed else "fail", "passed": bool(passed),
            "value": value, "detail": f"{check.stat}({check.variable}){window} = {value:.6g}, required {limits}"}


def evaluate_checks(scenario, result, columns: dict, signals: dict) -> list[dict]:
    """One row per check: name, status ("pass", "fail" or "skipped"), passed (None if skipped),
    value (statistics), detail. ``columns``: the recorded series by "<instance>.<variable>";
    ``signals``: the series a check may name without an instance (the scenario's derived
    signals, computed by the layer that declared them)."""
    times = np.asarray(result.times)
    out = []
    for c in scenario.checks:
        if c.diverges_before is not None:
            out.append(_diverges(c, result, scenario.stop_time))
            continue
        series = columns.get(c.variable, signals.get(c.variable))
        if series is None:
            out.append({"name": c.name, "status": "fail", "passed": False, "detail": f"{c.variable} was not recorded"})
        else:
            out.append(_statistic(c, result, times, series, scenario.stop_time))
    return out


def run_passed(result, checks: list[dict], scenario) -> bool:
    """The run is as the scenario expects: it completed (or one of its checks expects it to
    diverge), and every check that applies passed."""
    expects_stop = any(c.diverges_before is not None for c in scenario.checks)
    return (result.completed or expects_stop) and all(c["passed"] for c in checks if c["status"] != "skipped")
