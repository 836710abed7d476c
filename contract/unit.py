"""The sampled-data unit contract: variables declared once, and the step every engine calls.

A unit (the plant, the slow controller, the fast controller) declares its variables as a tuple
of :class:`Variable`; the FMU model descriptions, the in-process engine, scenario validation and
the documentation are all generated from that declaration. The contract, which the FMUs follow
too:

* parameters are set before :meth:`Unit.initialize`; inputs may be set before it as well;
* ``initialize(t0)`` builds the unit from its parameters and makes its outputs consistent with
  its state and inputs at ``t0``; before it, ``outputs_in_initialization()`` does the same for a
  master that reads outputs while in initialization mode (FMI 2.0 calculated outputs);
* ``do_step(t, h)`` reads the inputs (their values at ``t``), computes the outputs a sampled
  controller holds over ``[t, t + h)`` or, for the plant, advances the state to ``t + h`` with the
  inputs held; after it, the outputs are those of the step just taken.

Inputs and outputs are Real and live in two float64 arrays, ``u`` and ``y``, in declaration
order (``INPUTS``, ``OUTPUTS``), so that compiled step code reads and writes them in place;
parameters live in the ``values`` dict by name. ``unit[name]`` reads and writes any variable.

A unit's outputs either depend on its inputs within a step (direct feedthrough: a controller,
whose outputs over ``[t_k, t_k+1)`` are computed from its inputs at ``t_k``) or not (the plant),
as each output's ``depends_on_inputs`` declares; a Gauss-Seidel master therefore steps the
controllers first and the plant last.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import numpy as np

from .errors import ParameterError, StepError, UnitError

#: what a failed step raises: a unit's own error, or numpy's and numba's for bad arithmetic
STEP_ERRORS = (UnitError, ArithmeticError, ValueError, np.linalg.LinAlgError)

TYPES = ("Real", "Integer", "Boolean", "String", "Enumeration")
CAUSALITIES = ("input", "output", "parameter")


@dataclass(frozen=True)
class VarInfo:
    """A variable as the master sees it, for our units and for any FMU alike."""

    name: str
    causality: str  #: "input", "output", "parameter", or another FMI causality ("local", ...)
    type: str = "Real"  #: "Real", "Integer", "Boolean", "String" or "Enumeration"
    unit: str = ""
    depends_on_inputs: bool = False  #: outputs: direct feedthrough within a step
    variability: str = ""  #: FMI variability ("fixed", "tunable", "continuous", "discrete", ...)
    start: object = None
    min: float | None = None
    max: float | None = None
    items: tuple = ()  #: Enumeration: ((item name, value), ...)
    description: str = ""


@dataclass(frozen=True)
class Variable:
    """One variable of a unit: name, causality, SI unit, description, start value and bounds.

    An ``Enumeration`` takes one of ``items`` (names); in an FMU its value is the item's
    position, counted from 1. ``min`` and ``max`` are inclusive bounds, as in FMI 2.0.
    """

    name: str
    causality: str  #: "input", "output" or "parameter"
    unit: str = ""
    description: str = ""
    start: float | bool | int | str = 0.0
    type: str = "Real"
    min: float | None = None
    max: float | None = None
    depends_on_inputs: bool = False  #: outputs only: direct feedthrough within a step
    items: tuple[str, ...] = ()  #: Enumeration only: the item names

    def __post_init__(self):
        if self.causality not in CAUSALITIES:
            raise ValueError(f"{self.name}: unknown causality {self.causality!r}")
        if self.type not in TYPES:
            raise ValueError(f"{self.name}: unknown type {self.type!r}")
        if self.causality != "parameter" and self.type != "Real":
            raise ValueError(f"{self.name}: a unit's inputs and outputs are Real")
        if (self.type == "Enumeration") != bool(self.items) or (
                self.items and self.start not in self.items):
            raise ValueError(f"{self.name}: an Enumeration needs items that include its start")

    @property
    def variability(self) -> str:
        """FMI variability: parameters are fixed (set before initialization), the rest change."""
        if self.causality == "parameter":
            return "fixed"
        return "continuous" if self.type == "Real" else "discrete"

    def info(self) -> VarInfo:
        """The master's view of this variable (Enumeration values are the items' positions)."""
        items = tuple((name, i + 1) for i, name in enumerate(self.items))
        start = dict(items)[self.start] if self.items else self.start
        return VarInfo(self.name, self.causality, self.type, self.unit, self.depends_on_inputs,
                       self.variability, start, self.min, self.max, items, self.description)

    def coerce(self, value):
        """``value`` as this variable stores it; ParameterError when it cannot be one."""
        try:
            if self.type == "Real":
                return float(value)
            if self.type == "Boolean":
                return bool(value)
            if self.type == "Integer":
                return int(value)
            if self.type == "Enumeration":
                if isinstance(value, str) and value in self.items:
                    return value
                if not isinstance(value, (bool, str)) and int(value) == value and 1 <= value <= len(self.items):
                    return self.items[int(value) - 1]
                raise ValueError
            return str(value)
        except (TypeError, ValueError):
            accepted = f" (one of {', '.join(self.items)})" if self.items else ""
            raise ParameterError(f"{self.name} = {value!r} is not a valid {self.type} value{accepted}") from None


class Unit:
    """Base of the sampled-data units; subclasses declare ``VARIABLES`` (and ``STATE``, the names
    of the attributes that evolve) and implement ``setup``, ``compute_initial_outputs`` and
    ``step``."""

    VARIABLES: tuple[Variable, ...] = ()
    STATE: tuple[str, ...] = ()  #: names of the attributes that evolve (saved with get_state)
    INPUTS: tuple[str, ...] = ()  #: the inputs in declaration order: the layout of ``u``
    OUTPUTS: tuple[str, ...] = ()  #: the outputs in declaration order: the layout of ``y``
    DECLARED: dict = {}  #: name -> Variable
    SLOTS: dict = {}  #: input or output name -> ("u", index) or ("y", index): where its value is
    #: outputs y[LAZY_FROM:] are computed only when read (by refresh_outputs), not at every step
    LAZY_FROM: int | None = None
    #: a unit with a continuous-time form (Model Exchange): (state, its time derivative) name
    #: pairs in the order of the state vector; a state is an output, its derivative a declared
    #: variable or a name of its own (exposed as a local). Such a unit implements
    #: continuous_states, set_continuous_states and derivatives.
    CONTINUOUS_STATES: tuple[tuple[str, str], ...] = ()
    #: outputs that belong together, offered as one array too where the FMI version has arrays
    #: (FMI 3.0): name -> (description, the outputs it holds, in order)
    ARRAYS: dict[str, tuple[str, tuple[str, ...]]] = {}

    def __init_subclass__(cls, **kwargs):
        super().__init_subclass__(**kwargs)
        cls.DECLARED = {v.name: v for v in cls.VARIABLES}
        cls.INPUTS = tuple(v.name for v in cls.VARIABLES if v.causality == "input")
        cls.OUTPUTS = tuple(v.name for v in cls.VARIABLES if v.causality == "output")
        cls.SLOTS = {**{n: ("u", i) for i, n in enumerate(cls.INPUTS)},
                     **{n: ("y", i) for i, n in enumerate(cls.OUTPUTS)}}

    def __init__(self, **start):
        declared = self.DECLARED
        self.values: dict = {n: v.start for n, v in declared.items() if v.causality == "parameter"}
        self.u = np.array([declared[n].start for n in self.INPUTS], dtype=float)
        self.y = np.array([declared[n].start for n in self.OUTPUTS], dtype=float)
        self.time = 0.0
        self.stale = True  #: values were set since the outputs were last computed
        for name, value in start.items():
            self[name] = value

    # ---- values by name --------------------------------------------------------------------
    def __getitem__(self, name):
        slot = self.SLOTS.get(name)
        if slot is None:
            return self.values[name]
        if slot[0] == "y" and self.LAZY_FROM is not None and slot[1] >= self.LAZY_FROM:
            self.refresh_outputs()
        return float(getattr(self, slot[0])[slot[1]])

    def keep_outputs_in(self, out: np.ndarray) -> None:
        """Keep the outputs in ``out`` (float64, one per output) from now on: an engine's array
        (the master's bus), which the unit's steps then write straight into. Call it before
        ``initialize``, which builds what the steps write through."""
        out[:] = self.y
        self.y = out

    def refresh_outputs(self) -> None:
        """Bring the lazy outputs y[LAZY_FROM:] up to date (a unit with LAZY_FROM overrides it)."""

    def eager_outputs(self) -> bool:
        """Asked by an engine that reads lazy outputs after every step: from now on keep them
        current in y whenever the state changes (a step, a state set), if the unit can do that
        cheaper than refresh_outputs before each read. True if it now does (y may then be read
        without refresh_outputs, out of initialization)."""
        return False

    def needs_refresh(self, index) -> bool:
        """Whether reading the outputs y[index] needs refresh_outputs() first."""
        return self.LAZY_FROM is not None and len(index) > 0 and max(index) >= self.LAZY_FROM

    def __setitem__(self, name, value):
        var = self.DECLARED.get(name)
        if var is None:
            raise ParameterError(f"{type(self).__name__} has no variable {name!r}")
        value = var.coerce(value)
        slot = self.SLOTS.get(name)
        if slot is None:
            self.values[name] = value
        else:
            getattr(self, slot[0])[slot[1]] = value
        self.stale = True

    def fmi_value(self, name):
        """A variable's value as an FMU reports it (an Enumeration as its item's position)."""
        value = self[name]
        items = self.DECLARED[name].items
        return items.index(value) + 1 if items else value

    def check_inputs(self) -> None:
        """StepError naming the first non-finite input."""
        if not math.isfinite(float(np.sum(self.u))):
            for name, value in zip(self.INPUTS, self.u.tolist()):
                if not math.isfinite(value):
                    raise StepError(f"input {name} = {value!r} is not finite")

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

    def stepper(self, failed):
        """(t, h) -> None: do_step for an engine's steps after initialization (until the unit is
        initialized again; t and h floats), a failure (STEP_ERRORS) handed to failed(t, exc),
        which raises. A unit whose step is one compiled call overrides it with a closure over
        its arrays, which an engine's step then calls with no layer between."""
        step = self.do_step

        def run(t: float, h: float) -> None:
            try:
                step(t, h)
            except STEP_ERRORS as exc:
                failed(t, exc)

        return run

    def get_state(self):
        """A deep copy of everything that evolves (values, inputs, outputs, internal state)."""
        return copy.deepcopy({"values": self.values, "u": self.u, "y": self.y, "time": self.time,
                              **{k: getattr(self, k) for k in self.STATE}})

    def set_state(self, state) -> None:
        for key, value in copy.deepcopy(state).items():
            if key in ("u", "y"):  # in place: an engine may hold these arrays
                getattr(self, key)[:] = value
            else:
                setattr(self, key, value)

    def continuous_states(self) -> np.ndarray:  # pragma: no cover - interface (CONTINUOUS_STATES)
        raise NotImplementedError

    def set_continuous_states(self, x) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def derivatives(self) -> np.ndarray:  # pragma: no cover - interface
        """d/dt of the continuous states at the current state, inputs and time."""
        raise NotImplementedError

    def setup(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def compute_initial_outputs(self) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def step(self, t: float, h: float) -> None:  # pragma: no cover - interface
        raise NotImplementedError


def xml_value(value, type_: str) -> str:
    """A value of an FMI type as FMI and SSP XML files write it: a Real as the shortest text that
    reads back as the same double (NaN, INF, -INF), a Boolean as true / false."""
    if type_ == "Real":
        v = float(value)
        if math.isnan(v):
            return "NaN"
        if math.isinf(v):
            return "INF" if v > 0 else "-INF"
        return repr(v)
    if type_ == "Boolean":
        return "true" if value else "false"
    if type_ in ("Integer", "Enumeration"):
        return str(int(value))
    return str(value)


def variable_infos(variables) -> dict[str, VarInfo]:
    """name -> VarInfo of a declaration: the catalogue the master validates scenarios against."""
    return {v.name: v.info() for v in variables}
