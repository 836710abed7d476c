"""The built-in units, by FMU model identifier (DESIGN.md), in one registry.

Each entry names, as ``"module:attribute"`` strings resolved on first use, the unit's variable
declaration and its parameter check (both plain numpy: reading and validating a scenario imports
no compiled physics and no FMI code) and the unit class that implements it.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache

from .unit import VarInfo, variable_infos


@dataclass(frozen=True)
class Builtin:
    model_identifier: str
    description: str
    variables: str  #: "module:NAME" of the tuple of Variable
    check: str  #: "module:function": values -> the unit's parameter object, ParameterError if invalid
    unit: str  #: "module:Class" of the Unit subclass


BUILTINS: dict[str, Builtin] = {b.model_identifier: b for b in (
    Builtin("FlexibleSpaceRobot", "Fully flexible free-floating space robot (Fu & Chen 2020), 10 DOF",
            "flexrobot.plant.declaration:PLANT_VARIABLES", "flexrobot.plant.declaration:plant_unit_params",
            "flexrobot.plant.plantunit:PlantUnit"),
    Builtin("SlowRLC", "Slow-subsystem input-limited repetitive learning controller ILRC / ILRCI",
            "flexrobot.controllers.declaration:SLOW_VARIABLES", "flexrobot.controllers.declaration:slow_params",
            "flexrobot.controllers.units:SlowUnit"),
    Builtin("FastLQR", "Fast-subsystem LQR and joint flexibility compensation",
            "flexrobot.controllers.declaration:FAST_VARIABLES", "flexrobot.controllers.declaration:fast_params",
            "flexrobot.controllers.units:FastUnit"),
)}


def _resolve(ref: str):
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


def declaration(model_identifier: str) -> tuple:
    """The Variable declaration of a built-in unit."""
    return _resolve(BUILTINS[model_identifier].variables)


@lru_cache(maxsize=None)
def catalogue(model_identifier: str) -> dict[str, VarInfo]:
    """name -> VarInfo of a built-in unit (do not mutate: shared)."""
    return variable_infos(declaration(model_identifier))


def check_parameters(model_identifier: str, values: dict):
    """The unit's parameter object from a full set of parameter values by name (the declared
    starts, overridden); ParameterError naming the parameter when one is invalid."""
    return _resolve(BUILTINS[model_identifier].check)(values)


def unit_class(model_identifier: str):
    """The Unit subclass of a built-in unit (imports its implementation)."""
    return _resolve(BUILTINS[model_identifier].unit)
