"""The animation of a run of this robot, from its results folder or as the run writes it: the
plant parameters the run used are found (:func:`run_parameters`) and the robot drawn
(:func:`flexrobot.visuals.animate.write_animation`)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..contract import ResultsError
from ..cosim.results import read_csv
from ..plant.params import DEFAULT_PARAMS, PlantParams
from ..visuals.animate import Animation, check_options, write_animation
from .record import plant_record


def read_results(results_dir) -> tuple[np.ndarray, dict, dict]:
    """(times (n,), {column: (n,) array}, summary) of a results folder; ResultsError naming the
    folder and the file where results.csv or summary.json is missing or unreadable."""
    folder = Path(results_dir)
    if not folder.is_dir():
        raise ResultsError(f"{folder}: not a results folder (no such folder)")
    try:
        columns = read_csv(folder / "results.csv")
        summary = json.loads((folder / "summary.json").read_text())
    except OSError as exc:
        raise ResultsError(f"{folder}: cannot read {Path(exc.filename).name} ({exc.strerror})") from exc
    except ValueError as exc:
        raise ResultsError(f"{folder}: results.csv or summary.json is not readable ({exc})") from exc
    times = columns.pop("time", None)
    if times is None or not len(times) or times.dtype == object:
        raise ResultsError(f"{folder}: results.csv has no recorded rows under a 'time' column")
    return times, columns, summary


def run_parameters(summary: dict) -> tuple[PlantParams, str]:
    """The plant parameters a run used and where they were found: summary.json["plant"], else
    the scenario read again (summary["source"] with summary["overrides"]), else the paper's
    defaults where that scenario has no built-in FlexibleSpaceRobot. A scenario that cannot be
    read again raises its ScenarioError."""
    if "plant" in summary:  # written by every run since it was added: None = no built-in plant
        record = summary["plant"]
        if record is None:
            return DEFAULT_PARAMS, "the paper's defaults (the run has no built-in plant)"
        return PlantParams(**record["parameters"]), "summary.json"
    from .scenario import load_scenario

    record = plant_record(load_scenario(summary.get("source"), summary.get("overrides") or {}))
    if record is None:
        return DEFAULT_PARAMS, "the paper's defaults (the scenario has no built-in plant)"
    return PlantParams(**record["parameters"]), f"the scenario {summary.get('source')}"


def animate_results(results_dir, out=None, *, scale: float | None = None,
                    joint_scale: float | None = None, fps: float = 20.0,
                    speed: float = 1.0) -> Animation:
    """The animation of a results folder (results.csv and summary.json), written to ``out``
    (default RESULTS_DIR/animation.gif); see :func:`write_animation` for the options."""
    folder = Path(results_dir)
    out = Path(out) if out is not None else folder / "animation.gif"
    check_options(out, fps, speed, scale, joint_scale)
    times, columns, summary = read_results(folder)
    params, origin = run_parameters(summary)
    plant = summary.get("plant") or {}
    return write_animation(out, times, columns, params, title=str(summary.get("scenario", "")),
                           instance=plant.get("instance"), scale=scale, joint_scale=joint_scale,
                           fps=fps, speed=speed, parameters=origin, source=str(folder))


def run_animation(path, times, columns: dict, summary: dict) -> dict:
    """The animation a run writes with its results (``output.animation``), with the defaults:
    its summary.json entry (:meth:`Animation.record`), or ``{"error": reason}`` where the
    recorded variables cannot be drawn (the run's other files are written all the same)."""
    params, origin = run_parameters(summary)
    plant = summary.get("plant") or {}
    try:
        anim = write_animation(path, times, columns, params, title=str(summary.get("scenario", "")),
                               instance=plant.get("instance"), parameters=origin,
                               source=str(Path(path).parent))
    except ResultsError as exc:
        return {"error": str(exc)}
    return anim.record()
