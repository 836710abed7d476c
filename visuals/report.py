"""The report pages: ``report.html`` of a run's results folder and of a sweep's folder.

One self-contained page each: the CSS is inline, every image is embedded as a data URI, there is
no JavaScript, and nothing refers outside the page (links are in-page anchors only), so the page
can be mailed, archived or opened offline. Every text that comes from a scenario, a sweep or a
result (names, descriptions, check details, override keys) is HTML-escaped: it is user input.

* :func:`write_report` (``out_dir, summary, files``): the run's scenario (name, description,
  source), its outcome (completed, stop reason, wall time, engine, overrides, experiment), the
  checks (pass / fail / skipped with their details), the metrics with the eq. 49 bounds
  (``tau_oj_bound``), the plant parameters, the coupling report (order, each connection's delay),
  the figures and the animation.
* :func:`write_sweep_report` (``out_dir, runs, sweep, images``): a sweep's definition and
  counts, its checks, each column of its runs table summarised (min, median, mean, max; counts of
  completed, passed and stop reasons), the runs table itself, and its plots.
"""

from __future__ import annotations

import base64
import csv
import json
import math
import statistics
from html import escape
from importlib.metadata import version
from pathlib import Path

__all__ = ["render_report", "render_sweep_report", "write_report", "write_sweep_report"]

REPORT = "report.html"
#: embedded file types: suffix -> MIME type
MEDIA = {".png": "image/png", ".gif": "image/gif", ".mp4": "video/mp4"}
#: runs shown in a sweep's table (all are summarised); up to OPEN_ROWS it is shown unfolded
MAX_ROWS, OPEN_ROWS = 500, 50
_AXES = ("base attitude q<sub>0</sub>", "joint 1 q<sub>1</sub>", "joint 2 q<sub>2</sub>")
#: deformation name -> (HTML symbol, unit)
_DEFORMATIONS = {"q_b": ("q<sub>b</sub>", "m"), "sigma_1": ("σ<sub>1</sub>", "rad"),
                 "sigma_2": ("σ<sub>2</sub>", "rad"), "delta_11": ("δ<sub>11</sub>", "m"),
                 "delta_12": ("δ<sub>12</sub>", "m"), "delta_21": ("δ<sub>21</sub>", "m"),
                 "delta_22": ("δ<sub>22</sub>", "m")}
#: per-axis metric -> (label, unit)
_PER_AXIS = {"final_error": ("final tracking error |q<sub>d</sub> − q|", "rad"),
             "rms_error": ("RMS tracking error", "rad"),
             "rms_error_second_half": ("RMS tracking error, second half of the run", "rad"),
             "peak_tau_oj": ("peak |τ<sub>oj</sub>| (τ<sub>0</sub>, τ<sub>ns1</sub>, τ<sub>ns2</sub>)", "N·m"),
             "tau_oj_bound": ("eq. 49 bound k<sub>0</sub> + k<sub>1</sub> + k<sub>2</sub> + γ", "N·m")}

_CSS = """
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; color: #1d1d1f;
       max-width: 1120px; margin: 0 auto; padding: 1.2em 1.5em 3em; background: #fff; }
h1 { font-size: 1.7em; margin: 0.2em 0 0.1em; } h2 { font-size: 1.25em; margin: 1.6em 0 0.5em;
     border-bottom: 1px solid #d0d0d5; padding-bottom: 0.2em; }
p.description { white-space: pre-line; color: #333; margin: 0.3em 0 0.8em; }
nav a { margin-right: 1em; color: #0b57a4; text-decoration: none; } nav a:hover { text-decoration: underline; }
table { border-collapse: collapse; margin: 0.4em 0 1em; font-size: 0.93em; }
th, td { border: 1px solid #d6d6db; padding: 0.28em 0.65em; text-align: left; vertical-align: top; }
th { background: #f2f3f6; font-weight: 600; } td.num { text-align: right; font-variant-numeric: tabular-nums; }
.status { display: inline-block; padding: 0.05em 0.6em; border-radius: 0.8em; font-weight: 600;
          font-size: 0.9em; white-space: nowrap; }
.pass { background: #dcf3e2; color: #11602b; } .fail { background: #fbe0e0; color: #9b1c1c; }
.skipped { background: #eceef2; color: #50545c; }
figure { margin: 1em 0 1.6em; } figure img, figure video { max-width: 100%; height: auto;
         border: 1px solid #e0e0e4; } figcaption { color: #555; font-size: 0.9em; }
details summary { cursor: pointer; color: #0b57a4; } code { font-size: 0.92em; }
footer { margin-top: 2.5em; color: #777; font-size: 0.85em; }
"""


# ---- small pieces -------------------------------------------------------------------------------

def _text(value) -> str:
    """A value as escaped page text: numbers to 6 significant digits, None as a dash."""
    if value is None:
        return "–"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, float):
        return escape(f"{value:.6g}") if math.isfinite(value) else escape(str(value))
    if isinstance(value, (list, tuple)):
        return ", ".join(_text(v) for v in value)
    if isinstance(value, dict):
        return escape(json.dumps(value, default=str))
    return escape(str(value))


def _cell(value, tag: str = "td") -> str:
    numeric = isinstance(value, (int, float)) and not isinstance(value, bool)
    return f'<{tag} class="num">{_text(value)}</{tag}>' if numeric else f"<{tag}>{_text(value)}</{tag}>"


def _table(header: list[str], rows: list[list[str]]) -> str:
    """A table from HTML header cells (already escaped) and rows of finished <td> cells."""
    head = "".join(f"<th>{h}</th>" for h in header)
    body = "".join("<tr>" + "".join(r) + "</tr>" for r in rows)
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _pairs(items: list[tuple[str, object]]) -> str:
    """A two-column table of (HTML label, value)."""
    return "<table>" + "".join(f"<tr><th>{k}</th><td>{_text(v)}</td></tr>" for k, v in items) + "</table>"


def _status(status: str) -> str:
    kind = status if status in ("pass", "fail", "skipped") else "fail"
    return f'<span class="status {kind}">{escape(status)}</span>'


def _data_uri(path: Path) -> str:
    return f"data:{MEDIA[path.suffix.lower()]};base64,{base64.b64encode(path.read_bytes()).decode()}"


def _media(path: Path, caption: str) -> str:
    """A figure of one embedded image or video (caption: HTML)."""
    uri, alt = _data_uri(path), escape(path.name)
    tag = (f'<video controls loop src="{uri}" title="{alt}"></video>' if path.suffix.lower() == ".mp4"
           else f'<img src="{uri}" alt="{alt}">')
    return f"<figure>{tag}<figcaption>{caption}</figcaption></figure>"


def _page(title: str, nav: list[tuple[str, str]], body: str) -> str:
    links = "".join(f'<a href="#{anchor}">{escape(label)}</a>' for anchor, label in nav)
    return (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8">'
            f'<meta name="viewport" content="width=device-width, initial-scale=1">'
            f"<title>{escape(title)}</title><style>{_CSS}</style></head><body>"
            f"<nav>{links}</nav>{body}<footer>Written by flexrobot {escape(version('flexrobot'))}; "
            f"self-contained: every image is embedded in this page.</footer></body></html>\n")


def _section(anchor: str, title: str, content: str) -> str:
    return f'<section id="{anchor}"><h2>{escape(title)}</h2>{content}</section>'


def _checks(checks: list[dict] | None) -> str:
    """The checks table, pass / fail / skipped counted above it."""
    if not checks:
        return "<p>No checks were evaluated.</p>"
    counts = {s: sum(c.get("status") == s for c in checks) for s in ("pass", "fail", "skipped")}
    rows = [[f"<td>{_status(str(c.get('status')))}</td>", _cell(c.get("name")), _cell(c.get("value")),
             _cell(c.get("detail"))] for c in checks]
    summary = ", ".join(f"{n} {s}" for s, n in counts.items())
    return f"<p>{escape(summary)}.</p>" + _table(["status", "check", "value", "detail"], rows)


def _images(folder: Path, names, captions: dict | None = None) -> str:
    names = [n for n in names if Path(n).suffix.lower() == ".png" and (folder / n).is_file()]
    if not names:
        return "<p>No figures were written.</p>"
    return "".join(_media(folder / n, (captions or {}).get(n, escape(n))) for n in names)


# ---- a run --------------------------------------------------------------------------------------

def _outcome(summary: dict) -> str:
    ex = summary.get("experiment") or {}
    overrides = summary.get("overrides") or {}
    host = summary.get("host") or {}
    items = [("outcome", "completed" if summary.get("completed") else "stopped"),
             ("stop reason", summary.get("stop_reason")),
             ("passed (completed and every applicable check passed)", summary.get("passed")),
             ("failed component", summary.get("failed_component")),
             ("t<sub>end</sub> (s)", summary.get("t_end")), ("steps", summary.get("steps")),
             ("wall time (s)", summary.get("wall_time_s")), ("engine", summary.get("engine")),
             ("overrides", ", ".join(f"{k} = {v}" for k, v in overrides.items()) or "none"),
             ("start, stop time (s)", [ex.get("start_time"), ex.get("stop_time")]),
             ("communication step (s)", ex.get("step_size")), ("algorithm", ex.get("algorithm")),
             ("initialization", ex.get("initialization")),
             ("output interval (s)", ex.get("output_interval")),
             ("scenario file", summary.get("source")),
             ("host", f"Python {host.get('python', '?')}, {host.get('machine', '?')}")]
    return _pairs(items)


def _metrics(m: dict) -> str:
    """Per-axis metrics with the eq. 49 bound, motor torques, deformations, then any other."""
    if not m:
        return "<p>No metrics (the signals they need were not recorded).</p>"
    out = []
    rows = [[f"<td>{label}</td>", f"<td>{unit}</td>", *(_cell(v) for v in m[key])]
            for key, (label, unit) in _PER_AXIS.items() if isinstance(m.get(key), list)]
    if rows:
        out.append(_table(["metric", "unit", *_AXES], rows))
    if "tau_oj_within_bound" in m:
        out.append(f"<p>Peak τ<sub>oj</sub> within the eq. 49 bound on every axis: "
                   f"<b>{_text(m['tau_oj_within_bound'])}</b>.</p>")
    if isinstance(m.get("peak_tau_m"), list):
        out.append(_table(["metric", "unit", "motor 1 τ<sub>m1</sub>", "motor 2 τ<sub>m2</sub>"],
                          [["<td>peak |τ<sub>m</sub>| (after flexibility compensation)</td>",
                            "<td>N·m</td>", *(_cell(v) for v in m["peak_tau_m"])]]))
    out.append(_deformations(m))
    known = set(_PER_AXIS) | {"tau_oj_within_bound", "peak_tau_m", "peak_deformation", "rms_deformation"}
    other = [(escape(k), v) for k, v in m.items() if k not in known]
    if other:
        out.append(_pairs(other))
    return "".join(out)


def _deformations(m: dict) -> str:
    peak, rms = m.get("peak_deformation") or {}, m.get("rms_deformation") or {}
    names = list(dict.fromkeys([*peak, *rms]))
    if not names:
        return ""
    rows = [[f"<td>{_DEFORMATIONS.get(n, (escape(n),))[0]}</td>",
             f"<td>{_DEFORMATIONS.get(n, ('', ''))[1]}</td>", _cell(peak.get(n)), _cell(rms.get(n))]
            for n in names]
    return _table(["deformation", "unit", "peak |·|", "RMS"], rows)


def _plant(summary: dict) -> str:
    from ..plant.params import DEFAULT_PARAMS, PARAMETER_INFO

    if "plant" not in summary:
        return "<p>Not recorded (summary.json of an earlier flexrobot).</p>"
    record = summary["plant"]
    if not record:
        return "<p>The scenario has no built-in FlexibleSpaceRobot plant.</p>"
    rows = []
    for name, value in record.get("parameters", {}).items():
        unit = PARAMETER_INFO.get(name, ("", ""))[0]
        default = getattr(DEFAULT_PARAMS, name, None)
        note = "paper's value" if value == default else f"changed (paper: {_text(default)})"
        rows.append([_cell(name), _cell(unit), _cell(value), _cell(note)])
    return (f"<p>Instance <code>{escape(str(record.get('instance')))}</code>.</p>"
            + _table(["parameter", "unit", "value", ""], rows))


def _coupling(report: dict | None) -> str:
    if not report:
        return "<p>No coupling report.</p>"
    conns = report.get("connections") or []
    delays: dict = {}
    for c in conns:
        delays[c.get("delay_steps")] = delays.get(c.get("delay_steps"), 0) + 1
    counts = ", ".join(f"{n} with delay {d} step(s)" for d, n in sorted(delays.items(), key=lambda kv: str(kv[0])))
    rows = [[_cell(c.get("connection")), _cell(c.get("delay_steps")),
             _cell("yes" if c.get("breaks_loop") else "")] for c in conns]
    head = _pairs([("algorithm", report.get("algorithm")),
                   ("evaluation order", " → ".join(map(str, report.get("order") or []))),
                   ("connections", f"{len(conns)}: {counts}" if conns else "none")])
    broken = "".join(f"<p>Algebraic loop broken at <code>{escape(str(b))}</code>.</p>"
                     for b in report.get("broken") or [])
    table = _table(["connection", "delay (steps)", "breaks an algebraic loop"], rows)
    return head + broken + f"<details><summary>every connection ({len(conns)})</summary>{table}</details>"


def _animation(folder: Path, summary: dict, files) -> str:
    info = summary.get("animation") or {}
    names = [n for n in files if Path(n).suffix.lower() in (".gif", ".mp4") and (folder / n).is_file()]
    if not names:
        why = info.get("error") if isinstance(info, dict) else None
        if why:
            return f"<p>Not written: {escape(str(why))}</p>"
        return "<p>Not written (flexrobot run --animate, output.animation = true, or flexrobot animate).</p>"
    caption = ("The robot drawn from the recorded states (centre of mass at the origin); "
               f"{_text(info.get('frames'))} frames at {_text(info.get('fps'))} fps, "
               f"{_text(info.get('speed'))} simulated s per s; link deflection ×{_text(info.get('scale'))}, "
               f"joint deformation σ ×{_text(info.get('joint_scale'))}; plant parameters from "
               f"{_text(info.get('parameters'))}.") if info.get("frames") else escape(names[0])
    return "".join(_media(folder / n, caption) for n in names)


_CAPTIONS = {
    "tracking.png": "Trajectory tracking of q<sub>0</sub>, q<sub>1</sub>, q<sub>2</sub> (rad): actual, desired q<sub>d</sub>, hybrid q<sub>h</sub> (paper Fig. 2).",
    "error_log10.png": "Tracking error convergence, |q<sub>d</sub> − q| (rad) on a log scale (Fig. 3).",
    "base_joint_deformation.png": "Base deformation q<sub>b</sub> (m) and joint deformations σ<sub>1</sub>, σ<sub>2</sub> (rad) (Fig. 4).",
    "modal_coordinates.png": "Modal coordinates δ<sub>ij</sub> of the links (m) (Fig. 5).",
    "torques.png": "Driving torques (N·m) with the eq. 49 bounds; motor torques after compensation (Fig. 7). "
                   "A torque recorded with its envelope: its mean over each output interval, over the band of its "
                   "minimum to maximum there.",
    "energy.png": "Total mechanical energy E (J); with its envelope, as the torques.",
}


def render_report(out_dir, summary: dict, files) -> str:
    """The HTML of a run's report page, embedding the files (names in out_dir) it shows."""
    folder = Path(out_dir)
    name = str(summary.get("scenario", "run"))
    badge = ('<span class="status pass">passed</span>' if summary.get("passed")
             else '<span class="status fail">not passed</span>')
    head = (f"<header><h1>{escape(name)} {badge}</h1>"
            f'<p class="description">{escape(str(summary.get("description") or "").strip())}</p></header>')
    parts = [head, _section("outcome", "Outcome", _outcome(summary)),
             _section("checks", "Checks", _checks(summary.get("checks"))),
             _section("metrics", "Metrics", _metrics(summary.get("metrics") or {})),
             _section("plant", "Plant parameters", _plant(summary)),
             _section("coupling", "Coupling", _coupling(summary.get("coupling"))),
             _section("figures", "Figures", _images(folder, files, _CAPTIONS)),
             _section("animation", "Animation", _animation(folder, summary, files)),
             f"<p>Files of this run: {escape(', '.join(map(str, files)))}.</p>"]
    nav = [("outcome", "outcome"), ("checks", "checks"), ("metrics", "metrics"), ("plant", "plant"),
           ("coupling", "coupling"), ("figures", "figures"), ("animation", "animation")]
    return _page(f"{name}: flexrobot run", nav, "".join(parts))


def write_report(out_dir, summary: dict, files) -> Path:
    """Write ``out_dir/report.html`` for a run (summary as in summary.json; files: the names of
    the files of the run in out_dir, whose PNG, GIF and MP4 are embedded); return its path."""
    path = Path(out_dir) / REPORT
    path.write_text(render_report(out_dir, summary, list(files)), encoding="utf-8")
    return path


# ---- a sweep ------------------------------------------------------------------------------------

def _value(text: str):
    """A runs.csv cell as a number, a Boolean, None (empty) or the text itself."""
    low = text.strip().lower()
    if low in ("", "nan", "none"):
        return None if low != "nan" else math.nan
    if low in ("true", "false"):
        return low == "true"
    try:
        return float(text)
    except ValueError:
        return text


def _rows(runs) -> tuple[list[str], list[dict]]:
    """(columns, rows) of a runs table: a pandas DataFrame, a runs.csv path, or a list of dicts."""
    if hasattr(runs, "to_dict") and hasattr(runs, "columns"):
        return [str(c) for c in runs.columns], [{str(k): v for k, v in r.items()} for r in runs.to_dict("records")]
    if isinstance(runs, (str, Path)):
        with open(runs, newline="", encoding="utf-8") as f:
            reader = csv.DictReader(f)
            rows = [{k: _value(v or "") for k, v in r.items()} for r in reader]
            return list(reader.fieldnames or []), rows
    rows = [dict(r) for r in runs]
    return list(dict.fromkeys(k for r in rows for k in r)), rows


def _number(v) -> float | None:
    """v as a finite float, or None (Booleans and text are not numbers here)."""
    if isinstance(v, bool) or v is None:
        return None
    try:
        x = float(v)
    except (TypeError, ValueError):
        return None
    return x if math.isfinite(x) else None


def _column_summary(columns: list[str], rows: list[dict]) -> str:
    """One row per column: numbers as n, min, median, mean, max; other values counted."""
    out = []
    for c in columns:
        values = [r.get(c) for r in rows]
        nums = [x for x in map(_number, values) if x is not None]
        missing = sum(v is None or (isinstance(v, float) and math.isnan(v)) for v in values)
        if c != "run" and nums and len(nums) + missing == len(values):
            stats = [len(nums), min(nums), statistics.median(nums), statistics.fmean(nums), max(nums)]
            out.append([_cell(c), *(_cell(s) for s in stats), "<td></td>"])
        elif c != "run":
            counts: dict = {}
            for v in values:
                counts[_text(v)] = counts.get(_text(v), 0) + 1
            text = ", ".join(f"{k}: {n}" for k, n in sorted(counts.items(), key=lambda kv: -kv[1]))
            out.append([_cell(c), *["<td></td>"] * 5, f"<td>{text}</td>"])
    return _table(["column", "n", "min", "median", "mean", "max", "values (count)"], out)


def _runs_table(columns: list[str], rows: list[dict]) -> str:
    shown = rows[:MAX_ROWS]
    note = f"<p>The first {MAX_ROWS} of {len(rows)} runs (runs.csv holds them all).</p>" if len(rows) > MAX_ROWS else ""
    table = _table([escape(c) for c in columns], [[_cell(r.get(c)) for c in columns] for r in shown])
    opened = " open" if len(rows) <= OPEN_ROWS else ""
    return note + f"<details{opened}><summary>every run ({len(rows)})</summary>{table}</details>"


def _sweep_overview(sweep: dict, rows: list[dict]) -> str:
    """The sweep's definition (as sweep.json has it) and the counts of its runs."""
    counted = [("runs", len(rows)),
               ("completed", sum(r.get("completed") is True for r in rows)),
               ("passed", sum(r.get("passed") is True for r in rows))]
    shown = ("scenario", "set", "parameters", "design", "counts", "wall_time_s")
    items = [(escape(k), sweep[k]) for k in shown if k in sweep]
    rest = [(escape(k), v) for k, v in sweep.items() if k not in (*shown, "name", "description", "checks")]
    return _pairs(counted + items + rest)


def render_sweep_report(out_dir, runs, sweep: dict, images) -> str:
    """The HTML of a sweep's report page (arguments as :func:`write_sweep_report`)."""
    folder = Path(out_dir)
    columns, rows = _rows(runs)
    name = str(sweep.get("name", "sweep"))
    head = (f"<header><h1>{escape(name)}</h1>"
            f'<p class="description">{escape(str(sweep.get("description") or "").strip())}</p></header>')
    parts = [head, _section("overview", "Sweep", _sweep_overview(sweep, rows)),
             _section("checks", "Checks", _checks(sweep.get("checks"))),
             _section("summary", "Runs summarised", _column_summary(columns, rows)),
             _section("runs", "Runs", _runs_table(columns, rows)),
             _section("figures", "Figures", _images(folder, images))]
    nav = [("overview", "sweep"), ("checks", "checks"), ("summary", "summary"), ("runs", "runs"),
           ("figures", "figures")]
    return _page(f"{name}: flexrobot sweep", nav, "".join(parts))


def write_sweep_report(out_dir, runs, sweep: dict, images) -> Path:
    """Write ``out_dir/report.html`` for a sweep and return its path. runs: its runs table (a
    pandas DataFrame, the path of runs.csv, or a list of row dicts); sweep: the sweep.json dict
    (name, description, scenario, set, parameters, design, counts, wall_time_s, checks; other
    keys are listed as they are); images: the names of its PNG plots in out_dir."""
    path = Path(out_dir) / REPORT
    path.write_text(render_sweep_report(out_dir, runs, sweep, list(images)), encoding="utf-8")
    return path
