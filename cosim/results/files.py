"""The files of a run (docs/results.md): ``results.csv``, ``summary.json`` (strict JSON), and where a
run writes them by default."""

from __future__ import annotations

import csv
import hashlib
import json
import math
import re
from pathlib import Path

import numpy as np

from ...contract import ScenarioError

RESULTS_ROOT = Path("results")
_SAFE = re.compile(r"^[A-Za-z0-9_.=+-]+$")
_MAX_SLUG = 60


def default_results_dir(scenario, engine: str = "fmpy") -> Path:
    """Where a run of ``scenario`` (a loaded Scenario) writes by default: ``results/<name>/`` for
    a shipped scenario run as it is; ``results/<name>--<file>-<hash>/`` for any other source (a
    scenario file elsewhere, an SSP package, exported from a shipped scenario or not: the file's
    name and a hash of its absolute path, so two files never share a folder, nor one with a
    shipped scenario); then ``--<overrides>`` when overrides are given (``key=value`` joined by
    ``,`` in the order given, or a hash of them where that is long or not a safe file name), and
    ``--direct`` for the direct engine. Runs that differ in what ran, overrides or engine so
    never share a folder (docs/results.md)."""
    parts = [scenario.name if _is_shipped(scenario.source) else f"{scenario.name}--{_file_tag(scenario)}"]
    overrides = scenario.overrides
    if overrides:
        text = ",".join(f"{k}={_text(v)}" for k, v in overrides.items())
        if len(text) > _MAX_SLUG or not _SAFE.match(text.replace(",", "")):
            text = "set-" + hashlib.sha1(json.dumps(overrides, sort_keys=True, default=str).encode()).hexdigest()[:10]
        parts.append(text)
    if engine != "fmpy":
        parts.append(engine)
    return RESULTS_ROOT / "--".join(parts)


def _is_shipped(source: str) -> bool:
    from ..scenario import shipped_scenarios

    path = Path(source)
    return path.is_file() and any(path.resolve() == p.resolve() for p in shipped_scenarios().values())


def _file_tag(scenario) -> str:
    """<file name>-<8 hex digits of its absolute path>; for a parsed dict, dict-<of its content>."""
    if scenario.source == "<scenario>":
        name, key = "dict", json.dumps(scenario.data, sort_keys=True, default=str)
    else:
        path = Path(scenario.source)
        name, key = (path.name if _SAFE.match(path.name) else "file"), str(path.resolve())
    return f"{name}-{hashlib.sha1(key.encode()).hexdigest()[:8]}"


def _text(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    return f"{value:g}" if isinstance(value, float) else str(value)


def prepare_output_dir(path: Path | str, source: str) -> Path:
    """Create the results folder and prove it writable, before a run spends any time; a
    ScenarioError naming the folder and the reason otherwise."""
    out = Path(path)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".flexrobot-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as exc:
        raise ScenarioError(source, [f"results folder {out}: cannot write there ({exc.strerror or exc})"]) from exc
    return out


def write_csv(path: Path, recording) -> None:
    """results.csv of a Recording: ``time`` and one column per recorded variable, numbers with 17
    significant digits (what reads back as the same double; an Integer or a Boolean as its whole
    number), a String as its text, quoted where it holds a comma, a quote or a line break
    (RFC 4180)."""
    header = ["time", *recording.columns]
    if not recording.text:
        data = recording.array()
        table = np.column_stack([np.asarray(recording.times), data]) if recording.times else np.zeros((0, len(header)))
        np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")
        return
    text = set(recording.text)
    with open(path, "w", newline="") as f:
        out = csv.writer(f, lineterminator="\n")
        out.writerow(header)
        for t, row in zip(recording.times, recording.rows):
            out.writerow(["%.17g" % t] + [v if i in text else "%.17g" % v for i, v in enumerate(row)])


def write_envelope(path: Path, recording) -> None:
    """envelope.csv of a Recording: ``time``, then for each variable with an envelope
    ``<name>.min``, ``<name>.max`` and ``<name>.mean`` over the output interval ending at that time
    (its steps' values), 17 significant digits."""
    names = list(recording.envelope)
    header = ["time"] + [f"{n}.{what}" for n in names for what in ("min", "max", "mean")]
    parts = [np.asarray(recording.times)] + [np.asarray(v) for n in names for v in recording.envelope[n]]
    table = np.column_stack(parts) if recording.times else np.zeros((0, len(header)))
    np.savetxt(path, table, delimiter=",", header=",".join(header), comments="", fmt="%.17g")


def read_csv(path: Path) -> dict[str, np.ndarray]:
    """The columns of a results.csv by name: floats (read back bit for bit), or the texts (object
    arrays) of a column that is not all numbers. ValueError if it is not such a table."""
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    if not rows or any(len(r) != len(rows[0]) for r in rows):
        raise ValueError("not a table with a header and rows of as many values")
    out = {}
    for j, name in enumerate(rows[0]):
        values = [r[j] for r in rows[1:]]
        try:
            out[name] = np.array([float(v) for v in values])
        except ValueError:
            out[name] = np.array(values, dtype=object)
    return out


def strict(obj):
    """``obj`` with numpy scalars and arrays as Python values and every NaN or infinity as None,
    so that json.dumps writes strict JSON (which JavaScript, for one, can parse)."""
    if isinstance(obj, dict):
        return {k: strict(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return strict(obj.tolist())
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def write_json(path: Path, data: dict) -> None:
    path.write_text(json.dumps(strict(data), indent=2, allow_nan=False))
