"""A run's outcome, and a sweep's [[checks]] over the whole table.

Outcome (the ``outcome`` column), from the ``[classify]`` table of the sweep file
(:class:`~flexrobot.sweeps.spec.Classify`), with m the classification metric (a column of
runs.csv such as ``rms_deformation_sigma_2``, or a per-axis metric such as ``final_error``, whose
largest |axis| counts):

* ``failed``: the run left no result (it raised, or killed the workers that ran it);
* ``diverged``: the run stopped before its stop time (non-finite values, a failing unit), or m
  is above ``diverged_above`` (default 3 rad) or not finite;
* ``converged``: m at or below ``converged_below`` (default 0.01 rad);
* ``limit_cycle``: completed and bounded, but m above ``converged_below``: the loop still moves
  (a limit cycle, or a transient slower than the horizon; a longer horizon tells them apart).

A check is ``{ name, stat, where?, column?, q?, filter?, max?, min? }``:

* ``filter = { "<parameter key>" = value | [values] | { min = a, max = b } }`` picks the runs the
  check is about (all of them without it);
* ``stat = "fraction"`` or ``"count"``: of those runs, the fraction (or number) for which
  ``where`` holds: ``completed``, ``passed`` (the scenario's own checks), an outcome
  (``converged``, ``limit_cycle``, ``diverged``, ``failed``), or ``not`` one of them;
* ``stat = "max" | "min" | "mean" | "median" | "quantile"`` (with ``q``, 0 to 1) of ``column``
  over those runs, and only those where ``where`` holds if it is given. A run without a value
  there (a failed run) makes the statistic NaN, which fails: say ``where = "completed"`` to
  leave such runs out;
* ``max`` and/or ``min``: the bounds the statistic must keep. No run to take it over fails.
"""

from __future__ import annotations

import math

import numpy as np

from .spec import OUTCOMES
from .table import flatten

WHERE = ("completed", "passed", *OUTCOMES)


def parse_where(text: str) -> tuple[bool, str] | None:
    """(negated, name) of a ``where`` condition ("converged", "not completed"), or None."""
    words = text.split()
    negated = bool(words) and words[0] == "not"
    name = " ".join(words[1:] if negated else words)
    return (negated, name) if name in WHERE else None


def outcome(result: dict | None, classify) -> str:
    """The class of a run from what its worker returned (None: no result)."""
    if result is None or result.get("metrics") is None:
        return "failed"
    if not result["completed"]:
        return "diverged"
    value = classification_value(flatten(result["metrics"]), classify.metric)
    if not math.isfinite(value) or value > classify.diverged_above:
        return "diverged"
    return "converged" if value <= classify.converged_below else "limit_cycle"


def classification_value(columns: dict, metric: str) -> float:
    """The metric as one number: a column by its name (``rms_deformation_sigma_2``), a per-axis
    metric (``final_error``) by its largest |axis|; NaN where a value is missing."""
    if metric in columns:
        values = [columns[metric]]
    else:
        values = [v for k, v in columns.items() if k.startswith(metric + "_") and k[len(metric) + 1:].isdigit()]
    values = [math.nan if v is None else abs(float(v)) for v in values]
    return math.nan if not values or any(math.isnan(v) for v in values) else max(values)


def holds(table, where: str) -> np.ndarray:
    """Boolean mask of the rows of ``table`` (a DataFrame) where the condition holds."""
    negated, name = parse_where(where)
    mask = (table[name].astype(bool) if name in ("completed", "passed") else table["outcome"] == name).to_numpy()
    return ~mask if negated else mask


def _filtered(table, filters: dict) -> np.ndarray:
    mask = np.ones(len(table), bool)
    for key, want in filters.items():
        col = table[key]
        if isinstance(want, dict):
            mask &= (col >= want.get("min", -np.inf)).to_numpy() & (col <= want.get("max", np.inf)).to_numpy()
        else:
            mask &= col.isin(want if isinstance(want, list) else [want]).to_numpy()
    return mask


def _statistic(check, table, rows: np.ndarray) -> tuple[float, str]:
    if check.stat in ("fraction", "count"):
        hit = holds(table, check.where)[rows]
        value = float(hit.sum()) if check.stat == "count" else float(hit.mean())
        return value, f"{int(hit.sum())} of {int(rows.sum())} runs {check.where}"
    if check.where:
        rows = rows & holds(table, check.where)
    values = table[check.column].to_numpy(dtype=float)[rows]
    if values.size == 0 or np.isnan(values).any():
        missing = int(np.isnan(values).sum())
        return math.nan, f"{missing} of {values.size} runs have no {check.column}"
    fn = {"max": np.max, "min": np.min, "mean": np.mean, "median": np.median,
          "quantile": lambda v: np.quantile(v, check.q)}[check.stat]
    what = f"quantile {check.q:g}" if check.stat == "quantile" else check.stat
    return float(fn(values)), f"{what} of {check.column} over {values.size} runs"


def evaluate(checks, table) -> list[dict]:
    """One dict per check: name, status ("pass" or "fail"), passed, value, detail."""
    out = []
    for c in checks:
        rows = _filtered(table, c.filter)
        if not rows.any():
            out.append({"name": c.name, "status": "fail", "passed": False, "value": None,
                        "detail": "no run matches the filter"})
            continue
        value, detail = _statistic(c, table, rows)
        passed = math.isfinite(value) and (c.max is None or value <= c.max) and (c.min is None or value >= c.min)
        limits = " and ".join(x for x in (f">= {c.min:g}" if c.min is not None else "",
                                          f"<= {c.max:g}" if c.max is not None else "") if x)
        out.append({"name": c.name, "status": "pass" if passed else "fail", "passed": bool(passed),
                    "value": value, "detail": f"{detail}: {value:.6g}, required {limits}"})
    return out
