"""runs.csv: its columns, a run's row, and the file that gains each row as its run finishes.

Columns (docs/studies.md): ``run``, each parameter key as written, then the [derived] keys,
``completed``, ``passed``, ``stop_reason``, ``t_end``, ``wall_time_s``, every metric of
summary.json (a scalar by name, a per-axis list as ``<name>_<i>``, a dict such as
``peak_deformation`` as ``<name>_<key>``), and last ``outcome`` (the run's class). The metric
columns are those the scenario's recorded signals give; they are found before any run, from the
loaded scenario, so that the header is written once and every row has the same columns.

Numbers are written with Python's ``repr`` (17 significant digits), so reading them back with a
round-trip parser gives the same doubles: a row's metrics equal the summary's bit for bit.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

FIXED = ("completed", "passed", "stop_reason", "t_end", "wall_time_s")


def flatten(metrics: dict) -> dict:
    """A summary's metrics as columns: scalars by name, lists as name_i, dicts as name_key."""
    out = {}
    for name, value in metrics.items():
        if isinstance(value, (list, tuple)):
            out.update({f"{name}_{i}": v for i, v in enumerate(value)})
        elif isinstance(value, dict):
            out.update({f"{name}_{k}": v for k, v in value.items()})
        else:
            out[name] = value
    return out


def metric_columns(scenario) -> list[str]:
    """The metric columns of every run of ``scenario``: its metrics on stand-in signals of two
    samples and a stand-in eq. 49 bound where it has one (which signals exist and whether there
    is a bound, not their values, decide the metrics)."""
    from ..robot.metrics import AXES, has_torque_bound, metric_signals, metrics, signals

    refs = metric_signals(scenario)
    sig = signals({ref: np.zeros(2) for ref in refs.values()}, refs)
    bound = [0.0] * len(AXES) if has_torque_bound(scenario) else None
    return list(flatten(metrics(np.array([0.0, 1.0]), sig, bound)))


def columns(sweep, metric_cols: list[str]) -> list[str]:
    return ["run", *sweep.keys, *FIXED, *metric_cols, "outcome"]


def numeric_columns(sweep, metric_cols: list[str]) -> list[str]:
    """The columns a check may take a statistic of."""
    return [*sweep.keys, "t_end", "wall_time_s", *metric_cols]


def row(index: int, values: dict, result: dict, outcome: str) -> dict:
    """runs.csv's row of run ``index`` (values: its parameters and derived keys; result: what the
    worker returned, see :func:`flexrobot.sweeps.worker.run_one`)."""
    return {"run": index, **values, "completed": result["completed"], "passed": result["passed"],
            "stop_reason": result["stop_reason"], "t_end": result["t_end"],
            "wall_time_s": result["wall_time_s"], **flatten(result["metrics"] or {}), "outcome": outcome}


def _cell(value) -> str:
    if value is None:
        return ""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value)  # round-trips; nan and inf as 'nan', 'inf'
    return " ".join(str(value).split()) if isinstance(value, str) else str(value)


class RunsFile:
    """runs.csv, open for appending: the header once, then one flushed line per row, so that a
    sweep killed at any point keeps every row it finished."""

    def __init__(self, path: Path, cols: list[str]):
        self.path, self.cols = Path(path), cols
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._file = open(self.path, "a", newline="", encoding="utf-8")
        self._csv = csv.writer(self._file)
        if new:
            self._write(cols)

    def _write(self, cells) -> None:
        self._csv.writerow(cells)
        self._file.flush()

    def append(self, values: dict) -> None:
        self._write([_cell(values.get(c)) for c in self.cols])

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


def finished_runs(path: Path, cols: list[str]) -> set[int] | str:
    """The run indices runs.csv holds, or why it cannot be resumed. A last line cut short (the
    sweep was killed while writing it) is removed first."""
    text = path.read_text(encoding="utf-8")
    if text and not text.endswith("\n"):
        text = text[: text.rfind("\n") + 1]
        path.write_text(text, encoding="utf-8")
    lines = list(csv.reader(text.splitlines()))
    if not lines:
        return set()
    if lines[0] != cols:
        return f"{path}: its columns are not those of this sweep"
    return {int(line[0]) for line in lines[1:] if line}
