"""Thin pythonfmu3 adapter: one FMI 3.0 slave over any :class:`flexrobot.contract.Unit`, for
Co-Simulation and, for a unit with a continuous-time form (``Unit.CONTINUOUS_STATES``), Model
Exchange in the same FMU.

It is the FMI 2.0 slave (:class:`flexrobot.fmus.adapter.UnitSlave`: values by value reference
on the unit's arrays, refused values logged and remembered, no exception into the host, the
whole unit state saved) under pythonfmu3's names (``get_float64``, ``set_int32`` ...), with an
FMI 3.0 model description generated from the same declaration:

- the declared variables keep their value references and names; Real becomes Float64, Integer
  Int32, an Enumeration an Enumeration of its own EnumerationType, Boolean and String stay;
- after them: ``fmu_failed`` (as in FMI 2.0), the independent variable ``time``, the derivatives
  that are not declared variables (the plant's accelerations ``der(dq_b)`` ...), and arrays of
  outputs that belong together (``Unit.ARRAYS``: the plant's ``q`` and ``dq``, 10 each);
- Model Exchange: the state vector is ``CONTINUOUS_STATES``; each state's derivative carries its
  ``derivative`` attribute; the host sets the states, the time and the inputs, and reads the
  derivatives (``Unit.derivatives``) and the outputs.

pythonfmu3 0.3.4's binary drops the start time of fmi3EnterInitializationMode and returns
fmi3OK from every Model Exchange call; the native loader (cosim/native/loader3.c) passes the
start time on (``setup_experiment``) and answers fmi3Discard where the derivatives could not be
computed (``derivatives_buffer``). FMI 3.0 log messages are plain text (no printf format).
"""

from __future__ import annotations

import ctypes
import math
from dataclasses import dataclass

import numpy as np
from pythonfmu3 import Fmi3SlaveBase, Fmi3Status
from pythonfmu3.logmsg import LogMsg
from pythonfmu3.modelexchange import Fmi3UpdateDiscreteStatesResult
from xml.etree.ElementTree import Element, SubElement

from ..contract import xml_value
from .adapter import FAILED_VARIABLE, UnitSlave, enum_type, unit_definitions

#: FMI 3.0 type of each declared type
FMI3_TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String",
              "Enumeration": "Enumeration"}


@dataclass(frozen=True)
class Extra:
    """A variable an FMI 3.0 FMU has beyond the unit's declaration."""

    vr: int
    name: str
    causality: str
    type: str
    description: str
    unit: str = ""
    derivative_of: str = ""  #: a state's derivative: the state
    outputs: tuple = ()  #: an array: the outputs it holds


def derivative_unit(unit: str) -> str:
    """The unit of a time derivative: rad -> rad/s, m/s -> m/s2."""
    if not unit:
        return "1/s"
    return unit[:-2] + "/s2" if unit.endswith("/s") else unit + "/s"


def extra_variables(unit) -> list[Extra]:
    """The FMI 3.0 variables after a Unit class's declared ones, in value-reference order:
    fmu_failed (as in FMI 2.0), the independent variable time, the derivatives of the continuous
    states that are not declared variables, the arrays."""
    n = len(unit.VARIABLES)
    out = [Extra(n, FAILED_VARIABLE, "local", "Boolean",
                 "true once the FMU refused a value or a step (the reason is logged)"),
           Extra(n + 1, "time", "independent", "Float64", "simulation time", "s")]
    for state, d in unit.CONTINUOUS_STATES:
        if d not in unit.DECLARED:
            out.append(Extra(len(out) + n, d, "local", "Float64", f"time derivative of {state}",
                             derivative_unit(unit.DECLARED[state].unit), derivative_of=state))
    for name, (description, outputs) in unit.ARRAYS.items():
        out.append(Extra(len(out) + n, name, "output", "Float64", description, outputs=tuple(outputs)))
    return out


class UnitSlave3(UnitSlave, Fmi3SlaveBase):
    """Base of the FMI 3.0 slaves; a generated subclass per FMU sets UNIT, CODE_HASH,
    description (as for FMI 2.0). Value references: the declaration order, then ``fmu_failed``,
    ``time``, the undeclared derivatives, the arrays."""

    log_categories = Fmi3SlaveBase.log_categories  # FMI 3.0's statuses (not the FMI 2.0 slave's)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        unit = self.unit
        self._states = unit.CONTINUOUS_STATES
        self.extras = extra_variables(self.UNIT)
        self.vr_time = next(e.vr for e in self.extras if e.name == "time")
        states = [s for s, _ in self._states]
        #: value reference of an undeclared derivative -> its position in the state vector
        self._derivative_at = {e.vr: states.index(e.derivative_of) for e in self.extras if e.derivative_of}
        #: value reference of an array -> the positions of its outputs in y
        self._arrays = {e.vr: np.array([unit.OUTPUTS.index(o) for o in e.outputs], dtype=np.intp)
                        for e in self.extras if e.outputs}
        self._misread: set = set()  #: arrays read as one value (told once)

    # ---- logging: FMI 3.0 messages are not printf formats -------------------------------------
    def log(self, msg, status=Fmi3Status.ok, category=None, debug=False):
        status = Fmi3Status(int(status))
        if category is None:
            category = f"logStatus{status.name.capitalize()}"
            if category not in self.log_categories:
                category = "logAll"
        # the FMI 2.0 slave escapes % for pythonfmu 0.7.0's printf formats: undone here
        self.log_queue.append(LogMsg(status, category, str(msg).replace("%%", "%"), debug))

    # ---- values: pythonfmu3's names over the FMI 2.0 slave's --------------------------------
    def _extra(self, vr):
        """The value (a float or a list) of a variable after the declared ones and fmu_failed."""
        if vr == self.vr_time:
            return self.unit.time
        if vr in self._arrays:
            index = self._arrays[vr]
            if self.unit.needs_refresh(index):
                self.unit.refresh_outputs()
            return self.unit.y[index].tolist()
        if vr in self._derivative_at:
            return float(self._derivatives()[self._derivative_at[vr]])
        return None

    def _get_any(self, vr):
        if vr in self._arrays:  # an array where one value was asked (a host without arrays)
            if vr not in self._misread:
                self._misread.add(vr)
                name, size = self.extras[vr - len(self._names)].name, len(self._arrays[vr])
                self.log(f"{name} is an array of {size} values: a read of one value gets NaN", Fmi3Status.warning)
            return math.nan
        if vr > len(self._names):
            value = self._extra(vr)
            if value is not None:
                return value
        return super()._get_any(vr)

    def get_float64(self, vrs):
        if not any(vr in self._arrays for vr in vrs):
            return self.get_real(vrs)
        out = []
        for vr in vrs:  # an array gives all its values
            if vr in self._arrays:
                out.extend(self._extra(vr))
            else:
                out.append(float(self._get_any(vr)))
        return out

    def set_float64(self, vrs, values):
        n = len(self._names)
        if any(vr > n for vr in vrs):
            return self._set_any(vrs, values)  # not settable: each refused
        self.set_real(vrs, values)

    get_int32 = get_int64 = UnitSlave.get_integer
    set_int32 = set_int64 = UnitSlave.set_integer

    def get_uint64(self, vrs):
        self._get_any(-1)  # no UInt64 variables: refused
        return [ctypes.c_uint64(0) for _ in vrs]

    def set_uint64(self, vrs, values):
        self._set_any([-1], [0])

    def _set_any(self, vrs, values) -> None:
        n = len(self._names)
        for vr in vrs:
            if n <= vr < n + len(self.extras):
                self._fail(f"set of {self.extras[vr - n].name} (value reference {vr}) refused: "
                           f"the FMU computes it")
                return
        super()._set_any(vrs, values)

    # ---- Model Exchange ----------------------------------------------------------------------
    def set_time(self, time):
        self.unit.time = float(time)

    def get_number_of_continuous_states(self):
        return len(self._states)

    def get_continuous_states(self):
        if not self._states:
            return []
        if self._initializing:
            self.unit.outputs_in_initialization()
        return self.unit.continuous_states().tolist()

    def set_continuous_states(self, values):
        try:
            self.unit.set_continuous_states(np.asarray(values, dtype=float))
        except Exception as exc:  # noqa: BLE001 - nothing may reach the host
            self._failed("set of the continuous states", exc)

    def _derivatives(self) -> np.ndarray:
        """The derivatives of the continuous states now; NaN (and the reason logged) when they
        cannot be computed: a non-finite input or state, or no continuous-time form."""
        if self._initializing:
            self.unit.outputs_in_initialization()
        try:
            dx = np.asarray(self.unit.derivatives(), dtype=float)
            if not math.isfinite(float(np.sum(dx))):
                x = self.unit.continuous_states()
                bad = next((s for (s, _), v in zip(self._states, x.tolist()) if not math.isfinite(v)), None)
                raise ValueError(f"state {bad} = {x[[s for s, _ in self._states].index(bad)]!r} is not finite"
                                 if bad else "the derivatives are not finite")
            return dx
        except Exception as exc:  # noqa: BLE001 - a Discard for this call, not a failed FMU
            detail = str(exc) or type(exc).__name__
            self.log(f"derivatives at t = {self.unit.time:.9g} s not computed: {detail}", Fmi3Status.discard)
            return np.full(len(self._states), np.nan)

    def get_continuous_state_derivatives(self):
        return self._derivatives().tolist()

    def derivatives_buffer(self, out: memoryview) -> int:
        """The derivatives into the host's array, for the native loader's fmi3GetContinuous-
        StateDerivatives: the status it returns (fmi3Discard: not computable, the reason logged;
        fmi3Error: not as many values as states)."""
        values = out.cast("d")
        if len(values) != len(self._states):
            self.log(f"fmi3GetContinuousStateDerivatives: {len(values)} values asked, the FMU has "
                     f"{len(self._states)} continuous states", Fmi3Status.error)
            return int(Fmi3Status.error)
        dx = self._derivatives()
        values[:] = dx
        return int(Fmi3Status.ok if np.isfinite(dx).all() else Fmi3Status.discard)

    def get_nominals_of_continuous_states(self, size):
        return [1.0] * size

    def get_number_of_event_indicators(self):
        return 0

    def get_event_indicators(self):
        return []

    def update_discrete_states(self):
        return Fmi3UpdateDiscreteStatesResult()

    # ---- model description -------------------------------------------------------------------
    def to_xml(self, model_options=None) -> Element:
        """modelDescription.xml (FMI 3.0) from the unit's declaration."""
        variables = self.UNIT.VARIABLES
        root = self._description_root("3.0", "instantiationToken", "flexrobot build --fmi 3 (pythonfmu3)")
        common = dict(modelIdentifier=self.modelName, needsExecutionTool="true",
                      canBeInstantiatedOnlyOncePerProcess="false", canGetAndSetFMUState="true",
                      canSerializeFMUState="true")
        if self._states:
            SubElement(root, "ModelExchange", dict(common, needsCompletedIntegratorStep="false"))
        SubElement(root, "CoSimulation", dict(common, canHandleVariableCommunicationStepSize="true",
                                              hasEventMode="false"))
        units = {v.unit for v in variables if v.unit and v.type == "Real"} | {e.unit for e in self.extras if e.unit}
        unit_definitions(SubElement(root, "UnitDefinitions"), [_Unit(u) for u in units])
        enums = [v for v in variables if v.type == "Enumeration"]
        if enums:
            types = SubElement(root, "TypeDefinitions")
            for var in enums:
                t = SubElement(types, "EnumerationType", dict(name=enum_type(var)))
                for i, item in enumerate(var.items, start=1):
                    SubElement(t, "Item", dict(name=item, value=str(i)))
        self._log_categories_and_experiment(root)
        mv = SubElement(root, "ModelVariables")
        vr_of = {v.name: vr for vr, v in enumerate(variables)} | {e.name: e.vr for e in self.extras}
        derivative_of = {d: vr_of[s] for s, d in self._states}
        for vr, var in enumerate(variables):
            _variable(mv, vr, var, derivative_of.get(var.name))
        for e in self.extras:
            attrs = dict(name=e.name, valueReference=str(e.vr), description=e.description, causality=e.causality,
                         variability="discrete" if e.type == "Boolean" else "continuous")
            if e.causality != "independent":
                attrs["initial"] = "calculated"
            if e.unit:
                attrs["unit"] = e.unit
            if e.derivative_of:
                attrs["derivative"] = str(vr_of[e.derivative_of])
            node = SubElement(mv, e.type, attrs)
            if e.outputs:
                SubElement(node, "Dimension", dict(start=str(len(e.outputs))))
        _model_structure(SubElement(root, "ModelStructure"), variables, [e.vr for e in self.extras if e.outputs],
                         [vr_of[d] for _, d in self._states])
        return root


class _Unit:
    """What unit_definitions reads of a variable: its unit, as a Real."""

    type = "Real"

    def __init__(self, unit):
        self.unit = unit


def _variable(node, vr: int, var, derivative_of) -> None:
    """One FMI 3.0 variable element: its attributes, start, unit, bounds and derivative."""
    attrs = dict(name=var.name, valueReference=str(vr), description=var.description,
                 causality=var.causality, variability=var.variability)
    if var.items:
        attrs["declaredType"] = enum_type(var)
    if var.causality == "output":
        attrs["initial"] = "calculated"
    if var.type == "Real" and var.unit:
        attrs["unit"] = var.unit
    if var.type in ("Real", "Integer", "Enumeration"):
        for bound in ("min", "max"):
            if getattr(var, bound) is not None:
                attrs[bound] = xml_value(getattr(var, bound), var.type)
    if derivative_of is not None:
        attrs["derivative"] = str(derivative_of)
    start = None if var.causality == "output" else xml_value(var.info().start, var.type)
    if var.type == "String":
        SubElement(SubElement(node, "String", attrs), "Start", dict(value=start or ""))
        return
    if start is not None:
        attrs["start"] = start
    SubElement(node, FMI3_TYPES[var.type], attrs)


def _model_structure(node, variables, array_vrs, derivative_vrs) -> None:
    """Outputs with their dependencies (every input, or none), the state derivatives and the
    initial unknowns (FMI 3.0: value references)."""
    inputs = " ".join(str(vr) for vr, v in enumerate(variables) if v.causality == "input")
    outputs = [(vr, v.depends_on_inputs) for vr, v in enumerate(variables) if v.causality == "output"]
    outputs += [(vr, False) for vr in array_vrs]
    for vr, fed in outputs:
        SubElement(node, "Output", dict(valueReference=str(vr), dependencies=inputs if fed else ""))
    for vr in derivative_vrs:
        SubElement(node, "ContinuousStateDerivative", dict(valueReference=str(vr)))
    initial = [vr for vr, _ in outputs]
    initial += [vr for vr in derivative_vrs if vr not in initial]
    for vr in initial:
        SubElement(node, "InitialUnknown", dict(valueReference=str(vr)))


__all__ = ["UnitSlave3", "Extra", "FMI3_TYPES", "derivative_unit", "extra_variables"]
