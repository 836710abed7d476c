"""Reading a scenario: the file (or a shipped scenario by name, or an SSP package), the
overrides, then the schema and the validators; one ScenarioError with every problem."""

from __future__ import annotations

import copy
import sys
from importlib import resources
from pathlib import Path

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from ...contract import ScenarioError
from . import validate
from .schema import SCHEMA, key_of, schema_errors
from .spec import Scenario

#: where the shipped scenarios are installed (the repository's scenarios/ folder)
SHIPPED_PACKAGE = "flexrobot.scenarios"


def shipped_scenarios(folder: str = "") -> dict[str, Path]:
    """name -> file of every scenario shipped with flexrobot (of its subfolder ``folder``, such
    as the sweeps')."""
    root = resources.files(SHIPPED_PACKAGE)
    root = root / folder if folder else root
    return {p.name[:-5]: Path(str(p)) for p in sorted(root.iterdir(), key=lambda p: p.name)
            if p.name.endswith(".toml")}


def scenario_path(source, folder: str = "", kind: str = "scenario") -> Path:
    """The file a source names: a path, or the name of a file shipped_scenarios(folder) lists."""
    path = Path(source)
    if path.exists() or path.suffix or len(path.parts) > 1:
        return path
    shipped = shipped_scenarios(folder)
    if str(source) in shipped:
        return shipped[str(source)]
    hint = "" if folder else " (flexrobot scenarios lists them)"
    raise ScenarioError(str(source), [f"no such file, and no shipped {kind} of that name"
                                      f"{validate.close(str(source), shipped)}{hint}"])


def read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except IsADirectoryError as exc:
        raise ScenarioError(str(path), ["is a folder, not a scenario file"]) from exc
    except OSError as exc:
        raise ScenarioError(str(path), [f"cannot read the file ({exc.strerror})"]) from exc
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioError(str(path), [f"not valid TOML: {exc}"]) from exc


def override_label(key: str, value) -> str:
    """How a problem names the override that caused it: ``--set KEY=VALUE``."""
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, str):
        text = value
    else:
        text = repr(value) if isinstance(value, float) else str(value)
    return f"--set {key}={text}"


def apply_overrides(data: dict, overrides: dict | None) -> tuple[dict, dict, list]:
    """A copy of the scenario data with overrides applied, by dotted key, the label of each key
    an override set (:func:`override_label`, for messages), and the problems with the keys
    themselves.

    ``{"slow.Qs_ddelta": 1.0}`` sets a component parameter, ``{"experiment.stop_time": 5.0}`` or
    ``{"name": "x"}`` a scenario key.
    """
    out = copy.deepcopy(data)
    labels, problems = {}, []
    comps = out.get("components", {}) if isinstance(out.get("components"), dict) else {}
    for key, value in (overrides or {}).items():
        label = override_label(key, value)
        head, _, rest = key.partition(".")
        if head in comps and rest:
            comps[head].setdefault("parameters", {})[rest] = value
            labels[f"components.{head}.parameters.{rest}"] = label
        elif head in SCHEMA["properties"] and head != "components":
            if rest:
                section = out.setdefault(head, {})
                if not isinstance(section, dict):
                    problems.append(f"{label}: {head} is not a table")
                    continue
                section[rest] = value
            else:
                out[key] = value
            labels[key] = label
        else:
            known = list(comps) + [k for k in SCHEMA["properties"] if k != "components"]
            problems.append(f"{label}: {head!r} is neither a component nor a section of "
                            f"the scenario{validate.close(head, known)}")
    return out, labels, problems


def _read(source) -> tuple[dict, str, Path]:
    """(raw data, origin for messages, folder relative paths start from)."""
    if isinstance(source, dict):
        return source, "<scenario>", Path.cwd()
    path = scenario_path(source)
    if path.suffix.lower() == ".ssp":
        from .ssp import import_ssp

        raw = import_ssp(path)
    else:
        raw = read_toml(path)
    return raw, str(path), path.resolve().parent


def load_scenario(source, overrides: dict | None = None, *, derived=()) -> Scenario:
    """Read, override and validate a scenario. ``source`` is a path (a TOML file, or an SSP 1.0
    package ``.ssp``), the name of a shipped scenario (``"paper-ilrci"``), or an already-parsed
    dict (with relative FMU paths taken from the current directory). ``derived``: the names of
    signals computed from the recorded ones that [[checks]] may name besides
    ``"<component>.<variable>"`` (a layer above the master computes them). Raises ScenarioError
    listing every problem, each naming the file, the key and the reason."""
    raw, origin, base = _read(source)
    data, labels, problems = apply_overrides(raw, overrides)
    errors = schema_errors(data)
    ctx = validate.Context(data, base, labels, derived, refused=[path for path, _ in errors])
    for path, text in errors:
        ctx.add(key_of(path), text)
    # every section validated as far as the schema let it through: all problems in one pass
    ex = validate.experiment(validate.table(data, "experiment"), ctx)
    specs = validate.components(ctx.components, ctx)
    validate.parameters(specs, ctx)
    validate.order(ex["order"], ctx)
    validate.iterations(ex["iterations"], ctx)
    connections = validate.connections(validate.items(data, "connections", ctx), ctx)
    record, every, envelope = validate.output(validate.table(data, "output"), ex, ctx)
    events = validate.events(validate.items(data, "events", ctx), ex, ctx)
    checks = validate.checks(validate.items(data, "checks", ctx), record, ex["t0"], ctx)
    problems += ctx.problems
    if problems:
        raise ScenarioError(origin, problems)
    return Scenario(
        name=data["name"], description=data.get("description", ""), start_time=ex["t0"],
        stop_time=ex["t1"], step_size=ex["h"], algorithm=ex["algorithm"], components=specs,
        connections=connections, record=record, record_every=every, envelope=envelope, events=events, checks=checks,
        source=origin, initialization=ex["initialization"], order=ex["order"],
        iterations=ex["iterations"], tolerance=ex["tolerance"], real_time=ex["real_time"],
        animation=bool(data.get("output", {}).get("animation", False)), data=data,
        variables=ctx.variables, overrides=dict(overrides or {}))
