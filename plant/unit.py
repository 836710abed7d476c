"""Sampled-data units: variables declared once, and the step contract shared by every engine.

A unit (the plant, the slow controller, the fast controller) declares its variables as a tuple
of :class:`Variable`; the FMU model descriptions, the direct in-process engine and the
documentation are generated from that declaration. The contract, which the FMUs follow too:

* parameters are set before :meth:`Unit.initialize`; inputs may be set before it as well;
* ``initialize(t0)`` builds the unit from its parameters and makes its outputs consistent with
  its state and inputs at ``t0``; before it, ``outputs_in_initialization()`` does the same for a
  master that reads outputs while in initialization mode;
* ``do_step(t, h)`` reads the inputs (their values at ``t``), computes the outputs a sampled
  controller holds over ``[t, t + h)`` or, for the plant, advances the state to ``t + h`` with the
  inputs held; after it, the outputs are those of the step just taken.

The plant's outputs do not depend on its inputs within a step; a controller's outputs depend on
its inputs at the start of the step (direct feedthrough), so a Gauss-Seidel master evaluates the
controllers first and the plant last, and the torque over ``[t_k, t_k+1)`` is computed from the
plant state at ``t_k``.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass


class UnitError(Exception):
    """Base of the errors a unit raises."""


class ParameterError(UnitError, ValueError):
    """A parameter or input has an unknown name or an invalid value."""


class StepError(UnitError, ArithmeticError):
    """A step could not be taken (non-finite input, diverging integration)."""


@dataclass(frozen=True)
class Variable:
    """One variable of a unit: name, causality, SI unit, description, start value and bounds."""

    name: str
    causality: str  #: "input", "output" or "parameter"
    unit: str = ""
    description: str = ""
    start: float | bool | int | str = 0.0
    type: str = "Real"  #: "Real", "Boolean", "Integer" or "String"
    min: float | None = None
    max: float | None = None
    depends_on_inputs: bool = False  #: outputs only: direct feedthrough within a step

    def __post_init__(self):
        if self.causality not in ("input", "output", "parameter"):
            raise ValueError(f"{self.name}: unknown causality {self.causality!r}")
        if self.type not in ("Real", "Boolean", "Integer", "String"):
            raise ValueError(f"{self.name}: unknown type {self.type!r}")


class Unit:
    """Base of the sampled-data units; subclasses declare ``VARIABLES`` and implement
    ``setup``, ``compute_initial_outputs`` and ``step``."""

    VARIABLES: tuple[Variable, ...] = ()

    def __init__(self, **start):
        self.declared = {v.name: v for v in self.VARIABLES}
        self.values: dict = {v.name: v.start for v in self.VARIABLES}
        self.time = 0.0
        self.stale = True  #: values were set since the outputs were last computed
        for name, value in start.items():
            self[name] = value

    # ---- values ----------------------------------------------------------------------------
    def __getitem__(self, name):
        return self.values[name]

    def __setitem__(self, name, value):
        var = self.declared.get(name)
        if var is None:
            raise ParameterError(f"{type(self).__name__} has no variable {name!r}")
        if var.type == "Real":
            value = float(value)
        elif var.type == "Boolean":
            value = bool(value)
        elif var.type == "Integer":
            value = int(value)
        self.values[name] = value
        self.stale = True

    def names(self, causality: str) -> list[str]:
        return [v.name for v in self.VARIABLES if v.causality == causality]

    def checked_inputs(self, names) -> list[float]:
        """The inputs' values; StepError naming the first non-finite one."""
        values = [self.values[n] for n in names]
        if not math.isfinite(math.fsum(values)):
            for n, v in zip(names, values):
                if not math.isfinite(v):
                    raise StepError(f"input {n} = {v!r} is not finite")
        return values

    # ---- contract --------------------------------------------------------------------------
    def initialize(self, t0: float = 0.0) -> None:
        self.time = float(t0)
        self.setup()
        self.compute_initial_outputs()

    def outputs_in_initialization(self) -> None:
        """Bring the outputs up to date with the parameters and inputs set so far, as FMI 2.0
        expects of calculated outputs in initialization mode (a master that exchanges values
        before any unit leaves initialization, as libcosim and ecos do, then sees consistent
        values). A failure leaves the outputs as they are: ``initialize`` reports it."""
        if self.stale:
            try:
                self.initialize(self.time)
            except Exception:  # noqa: BLE001 - reported by the initialize that ends the mode
                pass
            self.stale = False

    def do_step(self, t: float, h: float) -> None:
        self.step(float(t), float(h))
        self.time = t + h

    def get_state(self):
        """A deep copy of everything that evolves (values and internal state)."""
        return copy.deepcopy(self._state_dict())

    def set_state(self, state) -> None:
        state = copy.deepcopy(state)
        for key, value in state.items():
            setattr(self, key, value)

    def _state_dict(self) -> dict:
        return {"values": self.values, "time": self.time, **{k: getattr(self, k) for k in self.STATE}}

    STATE: tuple[str, ...] = ()  #: names of the attributes that evolve

    def setup(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def compute_initial_outputs(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def step(self, t: float, h: float) -> None:  # pragma: no cover - interface
        raise NotImplementedError
