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


def schema_problems(data: dict, schema: dict = SCHEMA) -> list[str]:
    """Every way ``data`` differs from ``schema``, one line each, naming the key."""
    problems = []
    validator = jsonschema.Draft202012Validator(schema)
    for err in sorted(validator.iter_errors(data), key=lambda e: list(map(str, e.absolute_path))):
        where = key_of(err.absolute_path)
        if err.validator == "additionalProperties":
            extra = sorted(set(err.instance) - set(err.schema.get("properties", {})))
            allowed = err.schema.get("properties")
            problems.append(f"{where}: unknown key{'s' if len(extra) > 1 else ''} {', '.join(map(repr, extra))}"
                            + (f" (allowed: {', '.join(allowed)})" if allowed else ""))
        elif err.validator == "oneOf" and where.startswith("checks"):
            problems.append(f"{where}: a check needs 'variable', 'stat' and 'max' and/or 'min', or only 'diverges_before'")
        elif err.validator == "enum":
            problems.append(f"{where}: {err.instance!r} is not one of {', '.join(map(str, err.validator_value))}")
        else:
            problems.append(f"{where}: {err.message}")
    return problems + non_finite_problems(data)


def non_finite_problems(data, path=()) -> list[str]:
    """A line for every NaN or infinite number (TOML has them; JSON schemas let them through)."""
    if isinstance(data, float) and not math.isfinite(data):
        return [f"{key_of(path)}: {data!r} is not a finite number"]
    if isinstance(data, dict):
        return [p for k, v in data.items() for p in non_finite_problems(v, (*path, k))]
    if isinstance(data, list):
        return [p for i, v in enumerate(data) for p in non_finite_problems(v, (*path, i))]
    return []
