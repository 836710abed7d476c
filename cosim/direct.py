"""The direct engine: our units in one process, stepped by the same Master as the FMUs.

It is the reference the FMU engine is checked against; both follow the contract of
:mod:`flexrobot.plant.unit`, so the two give the same numbers.
"""

from __future__ import annotations

import numpy as np

from ..controllers.units import FastUnit, SlowUnit
from ..plant.plantunit import PlantUnit
from ..plant.unit import Unit, UnitError
from .engine import ComponentError, Master, RunResult, VarInfo, connect_by_name
from .paper import PAPER_COMPONENTS, PAPER_WIRING

#: built-in units by FMU model identifier (DESIGN.md)
UNITS = {"FlexibleSpaceRobot": PlantUnit, "SlowRLC": SlowUnit, "FastLQR": FastUnit}


def unit_variables(unit_class) -> dict:
    """name -> VarInfo of a unit's declaration (parameters are fixed, as in its FMU)."""
    return {v.name: VarInfo(v.name, v.causality, v.type, v.unit, v.depends_on_inputs,
                            "fixed" if v.causality == "parameter" else "continuous")
            for v in unit_class.VARIABLES}


class UnitComponent:
    """A Unit as a master component."""

    def __init__(self, name: str, unit_class: type[Unit]):
        self.name = name
        self.unit_class = unit_class
        self.variables = unit_variables(unit_class)
        self.is_sampler = any(v.depends_on_inputs for v in unit_class.VARIABLES)
        self.unit: Unit | None = None
        self._t0 = 0.0
        self._initializing = False

    def setup(self, start_values: dict, t0: float, t_end: float) -> None:
        try:
            self.unit = self.unit_class(**start_values)
        except UnitError as exc:
            raise ComponentError(self.name, t0, str(exc)) from exc
        self._t0 = t0
        self.unit.time = t0
        self._initializing = True

    def exit_initialization(self) -> None:
        self._initializing = False
        try:
            self.unit.initialize(self._t0)
        except UnitError as exc:
            raise ComponentError(self.name, self._t0, str(exc)) from exc

    def set_inputs(self, names, values) -> None:
        values_ = self.unit.values
        for n, v in zip(names, values):
            values_[n] = v
        self.unit.stale = True

    def get_outputs(self, names) -> list:
        if self._initializing:  # as the FMU does in initialization mode
            self.unit.outputs_in_initialization()
        values = self.unit.values
        return [values[n] for n in names]

    def do_step(self, t: float, h: float) -> None:
        try:
            self.unit.do_step(t, h)
        except UnitError as exc:
            raise ComponentError(self.name, t, str(exc)) from exc
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as exc:
            raise ComponentError(self.name, t, f"{type(exc).__name__}: {exc}") from exc

    def terminate(self) -> None:
        pass


def unit_component(name: str, model_identifier: str) -> UnitComponent:
    return UnitComponent(name, UNITS[model_identifier])


def paper_system(factory=unit_component):
    """Components (made by ``factory(name, model_identifier)``) and connections of the paper's
    closed loop."""
    comps = {name: factory(name, mid) for name, mid in PAPER_COMPONENTS.items()}
    return comps, connect_by_name(comps, PAPER_WIRING)


def closed_loop(t_end: float = 20.0, h: float = 1e-3, *, plant: dict | None = None,
                slow: dict | None = None, fast: dict | None = None, record=None,
                record_every: int = 1, algorithm: str = "gauss-seidel") -> RunResult:
    """Run the paper's closed loop in the direct engine with start values per unit (by variable
    name); records every output of every unit unless ``record`` names some."""
    comps, conns = paper_system()
    if record is None:
        record = [f"{n}.{v}" for n, c in comps.items() for v, info in c.variables.items()
                  if info.causality == "output"]
    master = Master(comps, conns, algorithm=algorithm, record=record, record_every=record_every)
    return master.run(0.0, t_end, h, {"plant": plant or {}, "slow": slow or {}, "fast": fast or {}})
