"""Scenario files (TOML): parsing, overrides and validation.

The skeleton is fixed by DESIGN.md (name, description, [experiment], [components.<name>] with
``fmu`` and ``parameters``, [[connections]] with ``from`` / ``to``, [output]). Added here:

* connections by pattern: ``from = "plant.*"``, ``to = ["slow.*", "fast.*"]`` connects every
  output of ``plant`` to the same-named input of ``slow`` and of ``fast`` (``*`` and ``?`` match
  as in shell patterns; every output matched must find at least one input);
* [[events]]: ``time``, ``variable = "<instance>.<variable>"``, ``value``: set an unconnected input
  or a tunable parameter at that time (applied before the step that starts there);
* [[checks]]: ``variable`` (a recorded variable, or ``tracking_error_<i>`` = qd_i - q_i),
  ``stat`` ("final", "max_abs", "rms", "max", "min", "mean"), optional ``window = [t0, t1]``,
  and ``max`` and/or ``min``; or ``diverges_before = t`` (the run must stop with a failure before
  t). A scenario whose checks fail makes ``flexrobot run`` exit non-zero;
* ``experiment.initialization``: ``"sequential"`` (default) or ``"simultaneous"`` (as libcosim and
  ecos initialize; see :class:`flexrobot.cosim.engine.Master`);
* a path ending in ``.ssp`` is read as an SSP 1.0 package (:mod:`flexrobot.cosim.ssp`).

Validation collects every problem and raises one :class:`ScenarioError` whose lines each name
the file, the key and the reason.
"""

from __future__ import annotations

import copy
import difflib
import fnmatch
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import jsonschema

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .engine import Connection

STATS = ("final", "max_abs", "rms", "max", "min", "mean")
_NUMBER = {"type": "number"}
_NAME = {"type": "string", "pattern": r"^[A-Za-z_][A-Za-z0-9_]*$"}
_REF = {"type": "string", "minLength": 3}

SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["name", "experiment", "components"],
    "properties": {
        "name": {"type": "string", "pattern": r"^[A-Za-z0-9_.-]+$"},
        "description": {"type": "string"},
        "experiment": {
            "type": "object", "additionalProperties": False,
            "required": ["stop_time", "step_size"],
            "properties": {
                "start_time": _NUMBER,
                "stop_time": _NUMBER,
                "step_size": {"type": "number", "exclusiveMinimum": 0},
                "algorithm": {"enum": ["gauss-seidel", "jacobi"]},
                "initialization": {"enum": ["sequential", "simultaneous"]},
            },
        },
        "components": {
            "type": "object", "minProperties": 1,
            "propertyNames": _NAME,
            "additionalProperties": {
                "type": "object", "additionalProperties": False, "required": ["fmu"],
                "properties": {
                    "fmu": {"type": "string", "minLength": 1},
                    "parameters": {"type": "object",
                                   "additionalProperties": {"type": ["number", "boolean", "string"]}},
                },
            },
        },
        "connections": {
            "type": "array",
            "items": {
                "type": "object", "additionalProperties": False, "required": ["from", "to"],
                "properties": {
                    "from": _REF,
                    "to": {"oneOf": [_REF, {"type": "array", "items": _REF, "minItems": 1}]},
                },
            },
        },
        "output": {
            "type": "object", "additionalProperties": False,
            "properties": {
                "interval": {"type": "number", "exclusiveMinimum": 0},
                "variables": {"type": "array", "items": _REF},
            },
        },
        "events": {
            "type": "array",
            "items": {
                "type": "object", "additionalProperties": False,
                "required": ["time", "variable", "value"],
                "properties": {"time": _NUMBER, "variable": _REF,
                               "value": {"type": ["number", "boolean"]}},
            },
        },
        "checks": {
            "type": "array",
            "items": {
                "type": "object", "additionalProperties": False,
                "properties": {
                    "name": {"type": "string"},
                    "variable": _REF,
                    "stat": {"enum": list(STATS)},
                    "window": {"type": "array", "items": _NUMBER, "minItems": 2, "maxItems": 2},
                    "max": _NUMBER,
                    "min": _NUMBER,
                    "diverges_before": _NUMBER,
                },
                "oneOf": [
                    {"required": ["variable", "stat"], "anyOf": [{"required": ["max"]}, {"required": ["min"]}],
                     "not": {"required": ["diverges_before"]}},
                    {"required": ["diverges_before"], "not": {"anyOf": [{"required": ["variable"]}, {"required": ["stat"]}]}},
                ],
            },
        },
    },
}


class ScenarioError(ValueError):
    """A scenario file is invalid; ``problems`` lists every problem found."""

    def __init__(self, source: str, problems: list[str]):
        self.source, self.problems = source, problems
        lines = "\n".join(f"{source}: {p}" for p in problems)
        super().__init__(lines if len(problems) == 1 else f"{len(problems)} problems:\n{lines}")


@dataclass
class ComponentSpec:
    name: str
    fmu: str  #: a built-in model identifier, or an FMU path (resolved)
    builtin: bool
    parameters: dict


@dataclass
class Check:
    name: str
    variable: str | None = None
    stat: str | None = None
    window: tuple | None = None
    max: float | None = None
    min: float | None = None
    diverges_before: float | None = None


@dataclass
class Scenario:
    name: str
    description: str
    start_time: float
    stop_time: float
    step_size: float
    algorithm: str
    components: dict[str, ComponentSpec]
    connections: list[Connection]
    record: list[str]
    record_every: int
    events: list[tuple]  #: (step index, instance, variable, value)
    checks: list[Check]
    source: str
    initialization: str = "sequential"  #: see engine.Master ("simultaneous": as libcosim and ecos)
    data: dict = field(repr=False, default_factory=dict)  #: the (overridden) TOML content

    @property
    def n_steps(self) -> int:
        return int(round((self.stop_time - self.start_time) / self.step_size))


def read_toml(path: Path) -> dict:
    try:
        with open(path, "rb") as f:
            return tomllib.load(f)
    except OSError as exc:
        raise ScenarioError(str(path), [f"cannot read the file ({exc.strerror})"]) from exc
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(str(path), [f"not valid TOML: {exc}"]) from exc


def apply_overrides(data: dict, overrides: dict | None) -> dict:
    """A copy of the scenario data with overrides applied, by dotted key:

    ``{"slow.Qs_ddelta": 1.0}`` sets a component parameter, ``{"experiment.stop_time": 5.0}`` or
    ``{"name": "x"}`` a scenario key. Unknown components are reported by validation.
    """
    out = copy.deepcopy(data)
    for key, value in (overrides or {}).items():
        head, _, rest = key.partition(".")
        if head in out.get("components", {}) and rest:
            out["components"][head].setdefault("parameters", {})[rest] = value
        elif rest:
            out.setdefault(head, {})[rest] = value
        else:
            out[key] = value
    return out


def _key(path) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def _schema_problems(data: dict) -> list[str]:
    problems = []
    validator = jsonschema.Draft202012Validator(SCHEMA)
    for err in sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        where = _key(err.absolute_path)
        if err.validator == "additionalProperties":
            extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
            problems.append(f"{where}: unknown key{'s' if len(extra) > 1 else ''} {', '.join(map(repr, extra))}"
                            + (f" (allowed: {', '.join(err.schema['properties'])})" if err.schema.get("properties") else ""))
        elif err.validator == "required":
            problems.append(f"{where}: {err.message}")
        elif err.validator == "oneOf" and where.startswith("checks"):
            problems.append(f"{where}: a check needs 'variable', 'stat' and 'max' and/or 'min', or only 'diverges_before'")
        else:
            problems.append(f"{where}: {err.message}")
    return problems


def _close(name, candidates) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    return f" (did you mean {', '.join(map(repr, close))}?)" if close else ""


def builtin_variables(model_identifier: str) -> dict:
    from .direct import UNITS, unit_variables

    return unit_variables(UNITS[model_identifier])


def load_scenario(source, overrides: dict | None = None) -> Scenario:
    """Read, override and validate a scenario; ``source`` is a path (a TOML file, or an SSP 1.0
    package ``.ssp``) or an already-parsed dict (with relative FMU paths taken from the current
    directory)."""
    from ..fmus import FMU_UNITS
    from .fmu import FMUError, load_description, variable_infos

    if isinstance(source, dict):
        raw, origin, base = source, "<scenario>", Path.cwd()
    else:
        path = Path(source)
        if path.suffix.lower() == ".ssp":  # an SSP 1.0 package (cosim/ssp.py)
            from .ssp import import_ssp

            raw = import_ssp(path)
        else:
            raw = read_toml(path)
        origin, base = str(path), path.resolve().parent
    data = apply_overrides(raw, overrides)
    problems = _schema_problems(data)
    if problems:
        raise ScenarioError(origin, problems)

    ex = data["experiment"]
    t0, t1, h = float(ex.get("start_time", 0.0)), float(ex["stop_time"]), float(ex["step_size"])
    n = (t1 - t0) / h
    if t1 <= t0:
        problems.append(f"experiment.stop_time: {t1} must be after start_time {t0}")
    elif abs(n - round(n)) > 1e-9 * max(1.0, n):
        problems.append(f"experiment.step_size: {h} does not divide the interval [{t0}, {t1}] "
                        f"({n:.6g} steps)")

    comps: dict[str, ComponentSpec] = {}
    variables: dict[str, dict] = {}
    for cname, spec in data["components"].items():
        fmu = spec["fmu"]
        if fmu in FMU_UNITS:
            comps[cname] = ComponentSpec(cname, fmu, True, dict(spec.get("parameters", {})))
            variables[cname] = builtin_variables(fmu)
            continue
        path = (base / fmu) if not Path(fmu).is_absolute() else Path(fmu)
        if not fmu.endswith(".fmu"):
            problems.append(f"components.{cname}.fmu: {fmu!r} is neither a built-in FMU "
                            f"({', '.join(FMU_UNITS)}) nor a path to a .fmu file{_close(fmu, FMU_UNITS)}")
            continue
        try:
            variables[cname] = variable_infos(load_description(path))
        except FMUError as exc:
            problems.append(f"components.{cname}.fmu: {exc}")
            continue
        comps[cname] = ComponentSpec(cname, str(path), False, dict(spec.get("parameters", {})))

    def resolve(ref, where, causality=None):
        inst, dot, var = ref.partition(".")
        if inst not in data["components"]:
            problems.append(f"{where}: unknown component {inst!r}{_close(inst, data['components'])}"
                            f" (components: {', '.join(data['components'])})")
            return None
        if inst not in variables:
            return None  # its FMU already reported
        if not dot or not var:
            problems.append(f"{where}: {ref!r} must be '<component>.<variable>'")
            return None
        return inst, var

    # parameters
    for cname, spec in comps.items():
        vars_ = variables[cname]
        for pname, value in spec.parameters.items():
            where = f"components.{cname}.parameters.{pname}"
            v = vars_.get(pname)
            if v is None:
                problems.append(f"{where}: {comps[cname].fmu if spec.builtin else 'the FMU'} has no variable "
                                f"{pname!r}{_close(pname, vars_)}")
            elif v.causality not in ("parameter", "input"):
                problems.append(f"{where}: {pname!r} is an {v.causality}, not a parameter")
            elif not _type_ok(v.type, value):
                problems.append(f"{where}: {value!r} is not a valid {v.type} value")

    # connections
    connections: list[Connection] = []
    fed: dict[tuple, str] = {}
    for i, conn in enumerate(data.get("connections", [])):
        where = f"connections[{i}]"
        src = resolve(conn["from"], f"{where}.from")
        targets = conn["to"] if isinstance(conn["to"], list) else [conn["to"]]
        dsts = [resolve(t if "." in t else t + ".*", f"{where}.to") for t in targets]
        if src is None or any(d is None for d in dsts):
            continue
        s_inst, s_pat = src
        outs = [n for n, v in variables[s_inst].items() if v.causality == "output" and fnmatch.fnmatchcase(n, s_pat)]
        pattern = any(c in s_pat for c in "*?[")
        if not outs:
            v = variables[s_inst].get(s_pat)
            if v is not None:
                problems.append(f"{where}.from: {conn['from']!r} is an {v.causality}, not an output")
            else:
                problems.append(f"{where}.from: {s_inst} has no output {s_pat!r}"
                                f"{_close(s_pat, [n for n, v in variables[s_inst].items() if v.causality == 'output'])}")
            continue
        for d_inst, d_pat in dsts:
            inputs = {n: v for n, v in variables[d_inst].items()}
            made = 0
            for out in outs:
                if pattern or any(c in d_pat for c in "*?["):
                    if out not in inputs or inputs[out].causality != "input" or not fnmatch.fnmatchcase(out, d_pat):
                        continue
                    d_var = out
                else:
                    d_var = d_pat
                    v = inputs.get(d_var)
                    if v is None:
                        problems.append(f"{where}.to: {d_inst} has no input {d_var!r}"
                                        f"{_close(d_var, [n for n, x in inputs.items() if x.causality == 'input'])}")
                        continue
                    if v.causality != "input":
                        problems.append(f"{where}.to: {d_inst}.{d_var} is an {v.causality}, not an input"
                                        + (" (an output cannot be connected to an output)" if v.causality == "output" else ""))
                        continue
                if (d_inst, d_var) in fed:
                    problems.append(f"{where}.to: input {d_inst}.{d_var} is fed twice "
                                    f"(also by {fed[(d_inst, d_var)]})")
                    continue
                fed[(d_inst, d_var)] = f"{s_inst}.{out}"
                connections.append(Connection(s_inst, out, d_inst, d_var))
                made += 1
            if pattern and made == 0:
                problems.append(f"{where}: no output of {s_inst} matching {s_pat!r} has a same-named input in {d_inst}")

    # output
    out_spec = data.get("output", {})
    interval = float(out_spec.get("interval", h))
    every = interval / h
    if abs(every - round(every)) > 1e-9 * max(1.0, every) or round(every) < 1:
        problems.append(f"output.interval: {interval} is not a multiple of experiment.step_size {h}")
    record = []
    for i, ref in enumerate(out_spec.get("variables", [])):
        r = resolve(ref, f"output.variables[{i}]")
        if r is None:
            continue
        inst, var = r
        matched = [n for n in variables[inst] if fnmatch.fnmatchcase(n, var)
                   and variables[inst][n].causality in ("output", "input", "parameter", "local")]
        if not matched:
            problems.append(f"output.variables[{i}]: {inst} has no variable {var!r}{_close(var, variables[inst])}")
        record += [f"{inst}.{m}" for m in matched if f"{inst}.{m}" not in record]
    if "variables" not in out_spec:
        record = [f"{inst}.{n}" for inst in comps for n, v in variables[inst].items() if v.causality == "output"]

    # events
    events = []
    for i, ev in enumerate(data.get("events", [])):
        where = f"events[{i}]"
        r = resolve(ev["variable"], f"{where}.variable")
        if r is None:
            continue
        inst, var = r
        v = variables[inst].get(var)
        k = (float(ev["time"]) - t0) / h
        if v is None:
            problems.append(f"{where}.variable: {inst} has no variable {var!r}{_close(var, variables[inst])}")
        elif v.causality != "input" and not (v.causality == "parameter" and v.variability == "tunable"):
            kind = f"a {v.variability} parameter" if v.causality == "parameter" else f"an {v.causality}"
            problems.append(f"{where}.variable: {ev['variable']} is {kind}; events set inputs and tunable parameters")
        elif (inst, var) in fed:
            problems.append(f"{where}.variable: {ev['variable']} is connected (from {fed[(inst, var)]}); "
                            f"an event would be overwritten")
        elif not (0 <= k <= (t1 - t0) / h) or abs(k - round(k)) > 1e-9 * max(1.0, k):
            problems.append(f"{where}.time: {ev['time']} is not a communication point in [{t0}, {t1}]")
        else:
            events.append((int(round(k)), inst, var, ev["value"]))

    # checks
    checks = []
    for i, c in enumerate(data.get("checks", [])):
        name = c.get("name", f"check {i}")
        if "diverges_before" in c:
            checks.append(Check(name, diverges_before=float(c["diverges_before"])))
            continue
        ref = c["variable"]
        if not ref.startswith("tracking_error_"):
            r = resolve(ref, f"checks[{i}].variable")
            if r is not None and ref not in record:
                inst, var = r
                if var in variables[inst]:
                    record.append(ref)
                else:
                    problems.append(f"checks[{i}].variable: {inst} has no variable {var!r}{_close(var, variables[inst])}")
        elif ref[-1:] not in ("0", "1", "2") or len(ref) != len("tracking_error_0"):
            problems.append(f"checks[{i}].variable: {ref!r}: tracking errors are tracking_error_0, _1, _2")
        window = tuple(c["window"]) if "window" in c else None
        if window and not (t0 <= window[0] < window[1]):
            problems.append(f"checks[{i}].window: {list(window)} must be [t_a, t_b] with {t0} <= t_a < t_b")
        checks.append(Check(name, ref, c["stat"], window, c.get("max"), c.get("min")))

    if problems:
        raise ScenarioError(origin, problems)
    return Scenario(
        name=data["name"], description=data.get("description", ""), start_time=t0, stop_time=t1,
        step_size=h, algorithm=ex.get("algorithm", "gauss-seidel"), components=comps,
        connections=connections, record=record, record_every=int(round(every)), events=events,
        checks=checks, source=origin, initialization=ex.get("initialization", "sequential"), data=data)


def _type_ok(type_: str, value) -> bool:
    if type_ == "Real":
        return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
    if type_ == "Integer":
        return isinstance(value, int) and not isinstance(value, bool)
    if type_ == "Boolean":
        return isinstance(value, bool)
    return isinstance(value, str)
