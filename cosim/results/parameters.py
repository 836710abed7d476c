"""The plant parameters a run used, for summary.json: what draws the robot later (the animation)
needs the lengths and masses of the plant that ran, not the defaults."""

from __future__ import annotations

import dataclasses

from ...plant.params import PlantParams

#: the FMU whose parameters are recorded
PLANT_FMU = "FlexibleSpaceRobot"
_FIELDS = tuple(f.name for f in dataclasses.fields(PlantParams))


def plant_record(scenario) -> dict | None:
    """``{"instance": name, "parameters": {field: value}}`` of the first built-in
    FlexibleSpaceRobot: every PlantParams field, the paper's default where the scenario sets none;
    None when the scenario has no built-in plant."""
    for name, spec in scenario.components.items():
        if spec.builtin and spec.fmu == PLANT_FMU:
            given = {k: v for k, v in spec.parameters.items() if k in _FIELDS}
            params = PlantParams(**given)
            return {"instance": name, "parameters": {k: getattr(params, k) for k in _FIELDS}}
    return None
