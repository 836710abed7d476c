"""The shape of a sweep file, as a JSON schema (checked with jsonschema before the meaning).

[parameters] and [[checks]] filters are left loose here: :mod:`.load` checks them by hand, so
that their messages can say what a list or a distribution should be.
"""

from __future__ import annotations

from .spec import DESIGNS

CHECK_STATS = ("fraction", "count", "max", "min", "mean", "median", "quantile")
_SCALAR = {"type": ["number", "boolean", "string"]}
_NUMBER = {"type": "number"}

SWEEP_SCHEMA = {
    "type": "object",
    "additionalProperties": False,
    "required": ["name", "scenario", "parameters"],
    "properties": {
        "name": {"type": "string", "pattern": r"^[A-Za-z0-9_.-]+$"},
        "description": {"type": "string"},
        "scenario": {"type": "string", "minLength": 1},
        "set": {"type": "object", "additionalProperties": _SCALAR},
        "parameters": {"type": "object", "minProperties": 1},
        "derived": {"type": "object", "additionalProperties": {"type": "string"}},
        "design": {
            "type": "object", "additionalProperties": False,
            "properties": {"kind": {"enum": list(DESIGNS)},
                           "samples": {"type": "integer", "minimum": 1},
                           "seed": {"type": "integer", "minimum": 0}},
        },
        "classify": {
            "type": "object", "additionalProperties": False,
            "properties": {"metric": {"type": "string", "minLength": 1},
                           "converged_below": {"type": "number", "exclusiveMinimum": 0},
                           "diverged_above": {"type": "number", "exclusiveMinimum": 0}},
        },
        "checks": {
            "type": "array",
            "items": {
                "type": "object", "additionalProperties": False, "required": ["stat"],
                "properties": {
                    "name": {"type": "string"},
                    "stat": {"enum": list(CHECK_STATS)},
                    "where": {"type": "string"},
                    "column": {"type": "string"},
                    "q": {"type": "number", "minimum": 0, "maximum": 1},
                    "filter": {"type": "object"},
                    "max": _NUMBER,
                    "min": _NUMBER,
                },
            },
        },
    },
}
