"""Any FMI 2.0 Co-Simulation FMU as a master component, on fmpy's FMU2Slave.

Value references are batched per call (one setReal / getReal per component and step). The FMU's
log messages are kept, so that a Discard or an error reaches the user with the FMU's own reason.
After an fmi2Fatal (or an error) no further call is made into that instance (FMI-NOTES.md).
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import atexit
from ctypes import CDLL, byref

from fmpy import extract, platform as fmpy_platform, read_model_description, sharedLibraryExtension
from fmpy import fmi2
from fmpy.fmi1 import FMICallException
from fmpy.logging import addLoggerProxy

from .engine import ComponentError, VarInfo

_STATUS = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

# fmpy's logger proxy keeps one Python logger per process (the last one registered), so every
# instance shares this one, which files each message under the instance name it carries.
_SINKS: dict[str, list[str]] = {}


def _dispatch(env, instance, status, category, message):
    name = instance.decode(errors="replace") if isinstance(instance, bytes) else str(instance)
    text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
    sink = _SINKS.get(name)
    if sink is not None:
        sink.append(f"[{_STATUS.get(status, status)}] {text}")
        del sink[:-50]


_CALLBACKS = fmi2.fmi2CallbackFunctions()
_CALLBACKS.logger = fmi2.fmi2CallbackLoggerTYPE(_dispatch)
_CALLBACKS.allocateMemory = fmi2.defaultCallbacks.allocateMemory
_CALLBACKS.freeMemory = fmi2.defaultCallbacks.freeMemory
addLoggerProxy(byref(_CALLBACKS))

# pythonfmu binaries crash when loaded a second time in a process after being unloaded (PythonFMU
# issue 228 and its relatives): each FMU file is extracted once per process and its binary stays
# loaded (an anchor handle) until the process ends; every instance of it shares that copy.
_EXTRACTED: dict[tuple, Path] = {}
_ANCHORS: dict[Path, object] = {}


def extracted(path: Path, model_identifier: str) -> Path:
    """The folder this process extracted ``path`` to, with its binary pinned in memory."""
    path = Path(path).resolve()
    stat = path.stat()
    key = (str(path), stat.st_mtime_ns, stat.st_size)
    unzipdir = _EXTRACTED.get(key)
    if unzipdir is None:
        unzipdir = Path(extract(str(path), tempfile.mkdtemp(prefix="flexrobot_fmu_")))
        atexit.register(shutil.rmtree, unzipdir, True)
        _EXTRACTED[key] = unzipdir
        binary = unzipdir / "binaries" / fmpy_platform / (model_identifier + sharedLibraryExtension)
        if binary.is_file():
            _ANCHORS[unzipdir] = CDLL(str(binary))
    return unzipdir


class FMUError(ValueError):
    """The file is not a usable FMI 2.0 Co-Simulation FMU."""


def load_description(path: Path):
    """The model description of an FMI 2.0 Co-Simulation FMU; FMUError naming the problem."""
    path = Path(path)
    if not path.is_file():
        raise FMUError(f"{path}: no such FMU file")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises many types for a broken file
        raise FMUError(f"{path}: not a valid FMU ({exc})") from exc
    if md.fmiVersion != "2.0":
        raise FMUError(f"{path}: FMI {md.fmiVersion} is not supported (FMI 2.0 only)")
    if md.coSimulation is None:
        raise FMUError(f"{path}: not a Co-Simulation FMU")
    return md


def variable_infos(md) -> dict:
    """name -> VarInfo; an output depends on inputs unless its dependencies say otherwise."""
    deps = {}
    for unknown in md.outputs:
        if unknown.dependencies is None:  # not given: depends on everything
            deps[unknown.variable.name] = True
        else:
            deps[unknown.variable.name] = any(d.causality == "input" for d in unknown.dependencies)
    return {v.name: VarInfo(v.name, v.causality, v.type, v.unit or (v.declaredType.unit if v.declaredType else "") or "",
                            deps.get(v.name, v.causality == "output"), v.variability or "")
            for v in md.modelVariables}


class FMUComponent:
    """One instance of an FMU file (extracted once per process, see extracted())."""

    def __init__(self, name: str, path: Path | str):
        self.name = name
        self.path = Path(path)
        self.md = load_description(self.path)
        self.variables = variable_infos(self.md)
        self.is_sampler = any(v.depends_on_inputs for v in self.variables.values() if v.causality == "output")
        self._vars = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = extracted(self.path, self.md.coSimulation.modelIdentifier)
        self.fmu: fmi2.FMU2Slave | None = None
        self.messages: list[str] = []
        self._dead = False
        self._refs: dict = {}
        self._t = 0.0

    # ---- logging -------------------------------------------------------------------------------
    def _reason(self, exc) -> str:
        status = _STATUS.get(getattr(exc, "status", None), "error")
        detail = next((m for m in reversed(self.messages) if not m.startswith("[ok]")), "")
        return f"{exc.__class__.__name__} ({status}){': ' + detail if detail else ''}"

    def _call(self, what, fn, *args):
        if self._dead:
            raise ComponentError(self.name, self._t, f"{what}: instance unusable after an earlier error")
        try:
            return fn(*args)
        except FMICallException as exc:
            if getattr(exc, "status", 3) >= 3:
                self._dead = True
            raise ComponentError(self.name, self._t, f"{what} failed: {self._reason(exc)}") from exc

    # ---- values --------------------------------------------------------------------------------
    def _plan(self, names):
        key = tuple(names)
        plan = self._refs.get(key)
        if plan is None:
            by_type = {}
            for i, n in enumerate(names):
                v = self._vars[n]
                by_type.setdefault(v.type, ([], []))
                by_type[v.type][0].append(v.valueReference)
                by_type[v.type][1].append(i)
            plan = self._refs[key] = list(by_type.items())
        return plan

    def _real_arrays(self, names):
        """Preallocated (value references, values) ctypes arrays when all names are Reals."""
        key = ("real",) + tuple(names)
        arrays = self._refs.get(key)
        if arrays is None:
            plan = self._plan(names)
            if len(plan) != 1 or plan[0][0] != "Real":
                arrays = False
            else:
                n = len(names)
                arrays = ((fmi2.fmi2ValueReference * n)(*plan[0][1][0]), (fmi2.fmi2Real * n)(), n)
            self._refs[key] = arrays
        return arrays

    def _status(self, what, status):
        if status > 1:  # worse than fmi2Warning
            self._dead = self._dead or status >= 3
            exc = FMICallException(function=what, status=status)
            raise ComponentError(self.name, self._t, f"{what} failed: {self._reason(exc)}")

    def _set(self, names, values):
        fmu = self.fmu
        arrays = self._real_arrays(names)
        if arrays:  # the hot path: one raw fmi2SetReal on preallocated arrays
            if self._dead:
                raise ComponentError(self.name, self._t, "setReal: instance unusable after an earlier error")
            vrs, vals, n = arrays
            vals[:] = values
            self._status("setReal", self._raw_set(fmu.component, vrs, n, vals))
            return
        for type_, (vrs, idx) in self._plan(names):
            vals = [values[i] for i in idx]
            if type_ == "Real":
                self._call("setReal", fmu.setReal, vrs, vals)
            elif type_ in ("Integer", "Enumeration"):
                self._call("setInteger", fmu.setInteger, vrs, [int(v) for v in vals])
            elif type_ == "Boolean":
                self._call("setBoolean", fmu.setBoolean, vrs, [bool(v) for v in vals])
            elif type_ == "String":
                self._call("setString", fmu.setString, vrs, [str(v) for v in vals])

    # ---- component protocol ----------------------------------------------------------------------
    def setup(self, start_values: dict, t0: float, t_end: float) -> None:
        self._t = t0
        md = self.md
        self.fmu = fmi2.FMU2Slave(guid=md.guid, unzipDirectory=str(self.unzipdir),
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        try:
            _SINKS[self.name] = self.messages
            self.fmu.instantiate(callbacks=_CALLBACKS, loggingOn=True)
        except Exception as exc:
            self.fmu = None
            raise ComponentError(self.name, t0, f"instantiate failed: {exc}") from exc
        # the raw C functions (fmpy has set their argument types), called on the hot path
        dll = self.fmu.dll
        self._raw_set, self._raw_get, self._raw_step = dll.fmi2SetReal, dll.fmi2GetReal, dll.fmi2DoStep
        self._call("setupExperiment", self.fmu.setupExperiment, None, t0, None)
        if start_values:
            names = list(start_values)
            self._set(names, [start_values[n] for n in names])
        self._call("enterInitializationMode", self.fmu.enterInitializationMode)

    def exit_initialization(self) -> None:
        self._call("exitInitializationMode", self.fmu.exitInitializationMode)

    def set_inputs(self, names, values) -> None:
        self._set(names, values)

    def get_outputs(self, names) -> list:
        arrays = self._real_arrays(names)
        if arrays:
            if self._dead:
                raise ComponentError(self.name, self._t, "getReal: instance unusable after an earlier error")
            vrs, vals, n = arrays
            self._status("getReal", self._raw_get(self.fmu.component, vrs, n, vals))
            return vals[:]
        plan = self._plan(names)
        out = [0.0] * len(names)
        getters = {"Real": self.fmu.getReal, "Integer": self.fmu.getInteger,
                   "Enumeration": self.fmu.getInteger, "Boolean": self.fmu.getBoolean}
        for type_, (vrs, idx) in plan:
            for i, v in zip(idx, self._call("get" + type_, getters[type_], vrs)):
                out[i] = float(v)
        return out

    def do_step(self, t: float, h: float) -> None:
        self._t = t
        if self._dead:
            raise ComponentError(self.name, t, "doStep: instance unusable after an earlier error")
        self._status("doStep", self._raw_step(self.fmu.component, t, h, fmi2.fmi2True))

    def terminate(self) -> None:
        fmu, self.fmu = self.fmu, None
        if fmu is not None and not self._dead:
            try:
                fmu.terminate()
            except FMICallException:
                pass
            fmu.freeInstance()  # the binary stays loaded through its anchor (see extracted())
        _SINKS.pop(self.name, None)
