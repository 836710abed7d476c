"""The shape of a scenario file, as a JSON schema (checked with jsonschema before the meaning)."""

from __future__ import annotations

import math

import jsonschema

from ..master.algorithms import ALGORITHMS
from ..master.execution import INITIALIZATIONS
from ..results.checks import STATS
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
                "algorithm": {"enum": list(ALGORITHMS)},
                "initialization": {"enum": list(INITIALIZATIONS)},
                "order": {"type": "array", "items": {"type": "string"}, "minItems": 1},
                "iterations": {"type": "integer", "minimum": 1},
                "tolerance": {"type": "number", "exclusiveMinimum": 0},
                "real_time": {"type": "number", "minimum": 0},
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
                "envelope": {"type": "array", "items": _REF},
                "animation": {"type": "boolean"},
            },
        },
        "events": {
            "type": "array",
            "items": {
                "type": "object", "additionalProperties": False,
                "required": ["time", "variable", "value"],
                "properties": {"time": _NUMBER, "variable": _REF,
                               "value": {"type": ["number", "boolean", "string"]}},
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


def key_of(path) -> str:
    """A dotted key (``checks[2].max``) from a path of names and indices."""
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else str(p))
    return out or "(top level)"


def schema_errors(data: dict, schema: dict = SCHEMA) -> list[tuple[tuple, str]]:
    """Every way ``data`` differs from ``schema``: (path of the key to blame, problem) pairs,
    one per unknown or missing key and per wrong value. An unknown key names the allowed ones,
    the nearest first ("did you mean"), and stands in for the required key it mistypes."""
    from difflib import get_close_matches

    out = []
    validator = jsonschema.Draft202012Validator(schema)
    errors = sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path)))
    mistyped = set()  #: (path, required key) an unknown key there stands for
    for err in errors:
        path = tuple(err.absolute_path)
        if err.validator == "additionalProperties":
            allowed = list(err.schema.get("properties", {}))
            absent = [k for k in err.schema.get("required", []) if k not in err.instance]
            for key in sorted(set(err.instance) - set(allowed)):
                near = get_close_matches(key, allowed, n=1, cutoff=0.6)
                hint = f" (did you mean {near[0]!r}?)" if near else (f" (allowed: {', '.join(allowed)})" if allowed else "")
                out.append(((*path, key), f"unknown key{hint}"))
                mistyped |= {(path, near[0])} if near and near[0] in absent else set()
        elif err.validator == "required":
            for key in err.validator_value:
                if key not in err.instance and (path, key) not in mistyped:
                    out.append(((*path, key), "missing (required)"))
        elif err.validator == "oneOf" and path[:1] == ("checks",):
            out.append((path, "a check needs 'variable', 'stat' and 'max' and/or 'min', or only 'diverges_before'"))
        elif err.validator == "enum":
            out.append((path, f"{err.instance!r} is not one of {', '.join(map(str, err.validator_value))}"))
        else:
            out.append((path, err.message))
    return out + non_finite_errors(data)


def schema_problems(data: dict, schema: dict = SCHEMA) -> list[str]:
    """Every way ``data`` differs from ``schema``, one line each, naming the key."""
    return [f"{key_of(path)}: {text}" for path, text in schema_errors(data, schema)]


def non_finite_errors(data, path=()) -> list[tuple[tuple, str]]:
    """(path, problem) for every NaN or infinite number (TOML has them; JSON schemas let them
    through)."""
    if isinstance(data, float) and not math.isfinite(data):
        return [(path, f"{data!r} is not a finite number")]
    if isinstance(data, dict):
        return [e for k, v in data.items() for e in non_finite_errors(v, (*path, k))]
    if isinstance(data, list):
        return [e for i, v in enumerate(data) for e in non_finite_errors(v, (*path, i))]
    return []
