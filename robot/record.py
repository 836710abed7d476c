"""The plant parameters a run used, for summary.json: what draws the robot later (the animation)
needs the lengths and masses of the plant that ran, not the defaults."""

from __future__ import annotations

import dataclasses

from ..plant.declaration import COORDINATES
from ..plant.params import PlantParams

#: the plant's FMU model identifier
PLANT_FMU = "FlexibleSpaceRobot"

_FIELDS = tuple(f.name for f in dataclasses.fields(PlantParams))


def _is_plant(spec, variables: dict) -> bool:
    """The built-in FlexibleSpaceRobot, or an FMU file with its parameters and coordinates (our
    FlexibleSpaceRobot.fmu, from an SSP package or a path)."""
    if spec.builtin:
        return spec.fmu == PLANT_FMU
    return (all(getattr(variables.get(n), "causality", "") == "parameter" for n in _FIELDS)
            and all(getattr(variables.get(n), "causality", "") == "output" for n in COORDINATES))


def _boolean(value) -> bool:
    """A Boolean as a scenario (True) or a model description's start value ("true") gives it."""
    return value is True or str(value).strip().lower() in ("true", "1")


def plant_record(scenario) -> dict | None:
    """``{"instance": name, "parameters": {field: value}}`` of the first plant component (see
    ``_is_plant``): every PlantParams field as the scenario sets it, else the FMU's start value,
    else the paper's default; None when the scenario has no such component."""
    for name, spec in scenario.components.items():
        variables = scenario.variables.get(name, {})
        if not _is_plant(spec, variables):
            continue
        starts = {n: variables[n].start for n in _FIELDS if n in variables and variables[n].start is not None}
        values = {**starts, **{n: v for n, v in spec.parameters.items() if n in _FIELDS}}
        if "printed_modal_stiffness" in values:
            values["printed_modal_stiffness"] = _boolean(values["printed_modal_stiffness"])
        params = PlantParams(**values)
        return {"instance": name, "parameters": {n: getattr(params, n) for n in _FIELDS}}
    return None
