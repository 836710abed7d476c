"""Thin pythonfmu adapter: one FMI 2.0 Co-Simulation slave over any :class:`flexrobot.contract.Unit`.

The model description is generated from the unit's variable declaration (names, causality,
variability, SI units with UnitDefinitions, descriptions, start values, min/max, output
dependencies, initial unknowns, default experiment, an Enumeration type per Enumeration
variable). Value references are the declaration order.

Robustness (docs/fmu-robustness.md): no Python exception leaves a callback. A failure (bad parameter at
initialization, non-finite input, diverging integration, foreign flexrobot code in the process)
is logged with ``%`` escaped, and every later ``do_step`` returns False (fmi2Discard), after which
terminate and free are safe. The complete unit state (values and internal state) is saved by
deep copy and serialized with pickle.
"""

from __future__ import annotations

import datetime
import functools
import hashlib
import pickle
import sys
import threading
import traceback
import weakref
from pathlib import Path
from xml.etree.ElementTree import Element, SubElement

import numpy as np
from pythonfmu import Boolean, Fmi2Slave, Integer, Real, String
from pythonfmu.enums import Fmi2Causality, Fmi2Status, Fmi2Variability

from ..contract import Unit, xml_value
from .codecache import PACKAGES as BUNDLED_PACKAGES  # noqa: F401 - (byte-identical in the FMUs of one build)
from .units import UNIT_DEFINITIONS
#: a local Boolean after the unit's variables: true once the FMU refused a value or a step (the
#: reason is logged). The native loader reads it to end a refused initialization with fmi2Error.
FAILED_VARIABLE = "fmu_failed"
#: pythonfmu's variable class of each declared type (an Enumeration is an Integer there)
_TYPES = {"Real": Real, "Integer": Integer, "Boolean": Boolean, "String": String, "Enumeration": Integer}
#: thread id -> the slave last created on that thread (a weak reference), for the native loader
_CREATED: dict = {}


def created_slave():
    """The slave last created on this thread, once (then None): the native loader takes it right
    after pythonfmu instantiated it, for its fast fmi2SetReal and fmi2GetReal (cosim/native)."""
    ref = _CREATED.pop(threading.get_ident(), None)
    return ref() if ref is not None else None


def code_hash(package_dirs) -> str:
    """SHA-256 over the .py files of the given package folders (relative path and content)."""
    digest = hashlib.sha256()
    for name, folder in sorted(package_dirs.items()):
        for path in sorted(Path(folder).rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            digest.update(f"{name}/{path.relative_to(folder).as_posix()}\n".encode())
            digest.update(path.read_bytes())
    return digest.hexdigest()


@functools.lru_cache(maxsize=1)
def imported_code() -> tuple[str, dict]:
    """Hash and folders of the flexrobot packages as imported in this process (computed once:
    the imported code cannot change, while its files may be deleted by the host)."""
    dirs = {}
    for name in BUNDLED_PACKAGES:
        module = sys.modules.get(f"flexrobot.{name}")
        if module is None:
            __import__(f"flexrobot.{name}")
            module = sys.modules[f"flexrobot.{name}"]
        dirs[name] = Path(module.__file__).parent
    return code_hash(dirs), dirs


class UnitSlave(Fmi2Slave):
    """Base of the three slaves; a generated subclass per FMU sets UNIT, CODE_HASH, description.

    Value references are the declaration order. No callback raises: a value the unit refuses is
    logged and remembered, and initialization and every later step are then refused.
    """

    UNIT: type[Unit] = Unit
    CODE_HASH: str = ""
    #: why the entry script could not import the code from its per-user copy, if it could not
    #: (flexrobot.fmus.codecache)
    CODE_WARNING: str | None = None
    description = ""
    author = "flexrobot"
    license = "MIT"
    version = "0.1.0"
    DEFAULT_EXPERIMENT = (0.0, 20.0, 1e-3)  # start, stop, step (s)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        _CREATED[threading.get_ident()] = weakref.ref(self)
        self.unit = unit = self.UNIT()
        self._names = [v.name for v in self.UNIT.VARIABLES]  # by value reference
        # value reference -> ("u" | "y", index) for inputs and outputs: the arrays of the hot path
        self._slots = [unit.SLOTS.get(name) for name in self._names]
        self._real_plans: dict = {}
        self.failure: str | None = None
        self.start_time = 0.0
        self._initializing = False
        self._run = None  #: the unit's stepper (Unit.stepper)
        for var in self.UNIT.VARIABLES:
            self.register_variable(_TYPES[var.type](
                var.name, start=var.info().start, causality=getattr(Fmi2Causality, var.causality),
                variability=getattr(Fmi2Variability, var.variability), description=var.description,
                getter=lambda n=var.name: self.unit.fmi_value(n),
                setter=lambda value, n=var.name: self._set_value(n, value)))
        self.register_variable(Boolean(FAILED_VARIABLE, causality=Fmi2Causality.local,
                                       variability=Fmi2Variability.discrete,
                                       getter=lambda: self.failure is not None))
        if self.CODE_HASH:
            found, dirs = imported_code()
            if found != self.CODE_HASH:
                self._fail(
                    f"the flexrobot code imported in this process ({dirs['plant'].parent}) differs "
                    f"from the code bundled in this FMU (hash {self.CODE_HASH[:12]}, found "
                    f"{found[:12]}): FMUs of different builds, or another flexrobot installed, "
                    f"cannot share one process; rebuild the FMUs from the installed flexrobot")
            elif self.CODE_WARNING:
                self.log(self.CODE_WARNING.replace("%", "%%"), Fmi2Status.warning)
            else:  # a debug message: hosts show it only with logging on
                self.log(f"flexrobot code imported from {dirs['plant'].parent}".replace("%", "%%"), Fmi2Status.ok)

    # ---- errors ------------------------------------------------------------------------------
    def _fail(self, reason: str) -> None:
        if self.failure is None:
            self.failure = reason
        self.log(reason.replace("%", "%%"), Fmi2Status.error)

    def _guard(self, action, what) -> bool:
        """Run action(); on any exception log it and return False. ``what`` names the action
        (a string, or a callable that makes it: formatted only when there is something to say)."""
        if self.failure is not None:
            return self._refuse(what)
        try:
            action()
            return True
        except Exception as exc:  # noqa: BLE001 - nothing may reach the host (fmi2Fatal)
            return self._failed(what, exc)

    def _refuse(self, what) -> bool:
        self.log(f"{_text(what)} refused: {self.failure}".replace("%", "%%"), Fmi2Status.discard)
        return False

    def _failed(self, what, exc) -> bool:
        detail = "".join(traceback.format_exception_only(type(exc), exc)).strip()
        self._fail(f"{_text(what)} failed: {detail}")
        return False

    # ---- values ---------------------------------------------------------------------------------
    def _set_value(self, name, value) -> None:
        try:
            self.unit[name] = value
        except Exception as exc:  # noqa: BLE001 - a refused value is reported, never raised
            self._fail(str(exc))

    def _real_plan(self, vrs: tuple):
        """(array, index array) when every vr is an input (or every one an output), else None."""
        slots = [self._slots[vr] if 0 <= vr < len(self._slots) else None for vr in vrs]
        kinds = {s[0] if s else None for s in slots}
        if len(kinds) != 1 or None in kinds:
            return None
        kind = kinds.pop()
        index = np.array([s[1] for s in slots], dtype=np.intp)
        return getattr(self.unit, kind), index, kind == "y" and self.unit.needs_refresh(index)

    def _plan(self, vrs):
        key = tuple(vrs)
        try:
            return self._real_plans[key]
        except KeyError:
            plan = self._real_plans[key] = self._real_plan(key)
            return plan

    # The hot path of every co-simulation step: inputs and outputs straight from the unit's arrays.
    def _reals(self, vrs) -> np.ndarray:
        if self._initializing:
            self.unit.outputs_in_initialization()
        plan = self._plan(vrs)
        if plan is not None:
            array, index, refresh = plan
            if refresh:
                self.unit.refresh_outputs()
            return array[index]
        return np.array([float(self._get_any(vr)) for vr in vrs])

    def get_real(self, vrs):
        return self._reals(vrs).tolist()

    def set_real(self, vrs, values):
        plan = self._plan(vrs)
        if plan is not None:
            array, index, _ = plan
            array[index] = values
            self.unit.stale = True
        else:
            self._set_any(vrs, values)

    # The same from the native loader: a tuple of value references and the host's array of C
    # doubles as a memoryview of bytes. Out of initialization mode the loader copies the values
    # itself where direct_reals says they are.
    def direct_reals(self, vrs: tuple, reading) -> tuple | None:
        """(array, its data address, positions) holding the values at vrs, when they are all
        inputs or all outputs (read: computed at every step, lazy ones where the unit keeps
        them current when asked: Unit.eager_outputs); else None. The unit's arrays are its own
        for its life (its state is restored into them), so the address stays valid."""
        plan = self._plan(vrs)
        if plan is None or (reading and plan[2] and not self.unit.eager_outputs()):
            return None
        array, index, _ = plan
        return array, array.ctypes.data, tuple(index.tolist())

    def get_real_buffer(self, vrs: tuple, out: memoryview) -> None:
        out.cast("d")[:] = self._reals(vrs)

    def set_real_buffer(self, vrs: tuple, values: memoryview) -> None:
        self.set_real(vrs, values.cast("d"))

    def _get_any(self, vr):
        if vr == len(self._names):
            return self.failure is not None
        if not 0 <= vr < len(self._names):
            self._fail(f"get of unknown value reference {vr} refused")
            return 0
        try:
            return self.unit.fmi_value(self._names[vr])
        except Exception as exc:  # noqa: BLE001 - never raise into the host
            self._fail(f"get of value reference {vr} failed: {exc}")
            return 0

    def _set_any(self, vrs, values) -> None:
        for vr, value in zip(vrs, values):
            if 0 <= vr < len(self._names):
                self._set_value(self._names[vr], value)
            else:
                self._fail(f"set of unknown value reference {vr} refused")

    def get_integer(self, vrs):
        return [int(self._get_any(vr)) for vr in vrs]

    def get_boolean(self, vrs):
        return [bool(self._get_any(vr)) for vr in vrs]

    def get_string(self, vrs):
        return [str(self._get_any(vr)) for vr in vrs]

    set_integer = set_boolean = set_string = _set_any

    # ---- FMI callbacks -------------------------------------------------------------------------
    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.start_time = float(start_time or 0.0)

    def enter_initialization_mode(self):
        self._initializing = True
        self.unit.time = self.start_time

    def exit_initialization_mode(self):
        self._initializing = False
        self._run = None  # (the unit builds its laws anew: its stepper is made again)
        self._guard(lambda: self.unit.initialize(self.start_time), "initialization")

    def do_step(self, current_time, step_size) -> bool:
        # _guard written out: the call of every step makes no closures
        if self.failure is not None:
            return self._refuse(lambda: f"step at t = {current_time:.9g} s")
        try:
            run = self._run
            if run is None:  # (made at the first step: initialized, and its outputs' use known)
                run = self._run = self.unit.stepper(_reraise)
            run(current_time, step_size)
            return True
        except Exception as exc:  # noqa: BLE001 - nothing may reach the host (fmi2Fatal)
            return self._failed(lambda: f"step at t = {current_time:.9g} s", exc)

    def _get_fmu_state(self):
        return {"unit": self.unit.get_state(), "failure": self.failure, "start": self.start_time}

    def _set_fmu_state(self, state):
        self.unit.set_state(state["unit"])
        self.failure, self.start_time = state["failure"], state["start"]

    @staticmethod
    def _fmu_state_to_bytes(state) -> bytes:
        return pickle.dumps(state, protocol=4)

    @staticmethod
    def _fmu_state_from_bytes(state: bytes):
        return pickle.loads(state)

    # ---- model description -------------------------------------------------------------------
    def _description_root(self, fmi_version: str, token: str, tool: str) -> Element:
        """The fmiModelDescription element: its attributes (the GUID as ``token``)."""
        cls = type(self)  # pythonfmu's __init__ shadows these class attributes with None
        return Element("fmiModelDescription", {
            "fmiVersion": fmi_version, "modelName": self.modelName, token: f"{{{self.guid!s}}}",
            "description": cls.description or self.modelName, "author": cls.author,
            "version": cls.version, "license": cls.license, "generationTool": tool,
            "generationDateAndTime": datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds"),
            "variableNamingConvention": "flat"})

    def _log_categories_and_experiment(self, root) -> None:
        """The LogCategories and DefaultExperiment elements (the same in FMI 2.0 and 3.0)."""
        cats = SubElement(root, "LogCategories")
        for name, descr in self.log_categories.items():
            SubElement(cats, "Category", dict(name=name, description=descr))
        start, stop, step = self.DEFAULT_EXPERIMENT
        SubElement(root, "DefaultExperiment", dict(startTime=repr(start), stopTime=repr(stop), stepSize=repr(step)))

    def to_xml(self, model_options=None) -> Element:
        """modelDescription.xml from the unit's declaration (FMI 2.0, elements in its order)."""
        model_options = model_options or {}
        variables = self.UNIT.VARIABLES
        root = self._description_root("2.0", "guid", "flexrobot build (pythonfmu)")
        cs = dict(modelIdentifier=self.modelName, needsExecutionTool="true",
                  canHandleVariableCommunicationStepSize="true", canInterpolateInputs="false",
                  canBeInstantiatedOnlyOncePerProcess="false", canNotUseMemoryManagementFunctions="true",
                  canGetAndSetFMUstate="true", canSerializeFMUstate="true")
        cs.update({k: str(v).lower() for k, v in model_options.items() if k in cs})
        SubElement(root, "CoSimulation", cs)
        unit_definitions(SubElement(root, "UnitDefinitions"), variables)
        enums = [v for v in variables if v.type == "Enumeration"]
        if enums:
            _type_definitions(SubElement(root, "TypeDefinitions"), enums)
        self._log_categories_and_experiment(root)
        mv = SubElement(root, "ModelVariables")
        for vr, var in enumerate(variables):
            _scalar_variable(mv, vr, var)
        SubElement(SubElement(mv, "ScalarVariable", dict(
            name=FAILED_VARIABLE, valueReference=str(len(variables)), causality="local",
            variability="discrete", initial="calculated",
            description="true once the FMU refused a value or a step (the reason is logged)")), "Boolean")
        _model_structure(SubElement(root, "ModelStructure"), variables)
        return root


def unit_definitions(node, variables) -> None:
    for unit in sorted({v.unit for v in variables if v.unit and v.type == "Real"}):
        u = SubElement(node, "Unit", dict(name=unit))
        SubElement(u, "BaseUnit", {k: str(e) for k, e in UNIT_DEFINITIONS[unit].items()})


def _type_definitions(node, enums) -> None:
    for var in enums:
        simple = SubElement(SubElement(node, "SimpleType", dict(name=enum_type(var))), "Enumeration")
        for i, item in enumerate(var.items, start=1):
            SubElement(simple, "Item", dict(name=item, value=str(i)))


def _scalar_variable(node, vr: int, var) -> None:
    """One ScalarVariable: its attributes, and its type element with start, unit and bounds."""
    attrs = dict(name=var.name, valueReference=str(vr), description=var.description,
                 causality=var.causality, variability=var.variability)
    if var.causality == "output":
        attrs["initial"] = "calculated"
    sv = SubElement(node, "ScalarVariable", attrs)
    type_attrs = {"declaredType": enum_type(var)} if var.items else {}
    if var.causality != "output":
        type_attrs["start"] = xml_value(var.info().start, var.type)
    if var.type == "Real" and var.unit:
        type_attrs["unit"] = var.unit
    if var.type in ("Real", "Integer", "Enumeration"):
        for bound in ("min", "max"):
            if getattr(var, bound) is not None:
                type_attrs[bound] = xml_value(getattr(var, bound), var.type)
    SubElement(sv, var.type, type_attrs)


def _model_structure(node, variables) -> None:
    """Outputs with their dependencies (every input, or none) and the initial unknowns."""
    inputs = [vr for vr, v in enumerate(variables) if v.causality == "input"]
    outputs = [(vr, v) for vr, v in enumerate(variables) if v.causality == "output"]
    if outputs:
        outs = SubElement(node, "Outputs")
        for vr, var in outputs:
            deps = " ".join(str(i + 1) for i in inputs) if var.depends_on_inputs else ""
            SubElement(outs, "Unknown", dict(index=str(vr + 1), dependencies=deps))
        init = SubElement(node, "InitialUnknowns")
        for vr, var in outputs:
            SubElement(init, "Unknown", dict(index=str(vr + 1)))


def _reraise(t, exc):
    """A unit stepper's failure: raised as it is, for do_step to log."""
    raise exc


def _text(what) -> str:
    return what() if callable(what) else what


def enum_type(var) -> str:
    """The name of an Enumeration variable's type in TypeDefinitions."""
    return f"{var.name}_type"
