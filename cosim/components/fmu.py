"""Any FMI 2.0 Co-Simulation FMU as a master component, on fmpy's FMU2Slave (an FMI 3.0 one:
:mod:`.fmu3`, which ``FMUComponent(name, path)`` returns for an FMI 3.0 file).

The connected Real values cross in one raw ``fmi2SetReal`` / ``fmi2GetReal`` per component and
step, on preallocated arrays: the inputs from an array the master fills, the outputs straight into
the master's bus. Other types go through fmpy's typed calls. The FMU's log messages are kept, so
that a Discard or an error reaches the user with the FMU's own reason. After an fmi2Fatal (or an
error) no further call is made into that instance (docs/fmu-robustness.md).
"""

from __future__ import annotations

import atexit
import ctypes
import shutil
import tempfile
import zipfile
from ctypes import CDLL, byref
from pathlib import Path

import numpy as np
from fmpy import extract, platform as fmpy_platform, platform_tuple, read_model_description, sharedLibraryExtension
from fmpy import fmi2
from fmpy.fmi1 import FMICallException
from fmpy.logging import addLoggerProxy

from ...contract import ComponentError, FMUError, VarInfo

STATUS_NAMES = {0: "ok", 1: "warning", 2: "discard", 3: "error", 4: "fatal", 5: "pending"}

# fmpy's logger proxy keeps one Python logger per process (the last one registered), so every
# instance shares this one, which files each message under the instance name it carries.
_SINKS: dict[str, list[str]] = {}


def _dispatch(env, instance, status, category, message):
    name = instance.decode(errors="replace") if isinstance(instance, bytes) else str(instance)
    text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
    sink = _SINKS.get(name)
    if sink is not None:
        sink.append(f"[{STATUS_NAMES.get(status, status)}] {text}")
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
ANCHORS: dict[Path, object] = {}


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
            ANCHORS[unzipdir] = CDLL(str(binary))
    return unzipdir


def extracted_folders() -> list[Path]:
    """The folders this process extracted FMUs to (removed at exit)."""
    return list(_EXTRACTED.values())


def load_description(path: Path):
    """The model description of an FMI 2.0 or 3.0 Co-Simulation FMU; FMUError naming the problem."""
    path = Path(path)
    if path.is_dir():
        raise FMUError(f"{path}: a folder, not an FMU: give the path of an .fmu file")
    if not path.is_file():
        raise FMUError(f"{path}: no such FMU file")
    try:
        md = read_model_description(str(path), validate=False)
    except Exception as exc:  # fmpy raises many types for a broken file
        raise FMUError(f"{path}: not a valid FMU ({exc})") from exc
    fmi3 = md.fmiVersion.startswith("3.")
    if md.fmiVersion != "2.0" and not fmi3:
        raise FMUError(f"{path}: FMI {md.fmiVersion} is not supported: flexrobot's master runs "
                       f"FMI 2.0 and 3.0 Co-Simulation FMUs")
    if md.coSimulation is None:
        raise FMUError(f"{path}: a Model Exchange FMU (no Co-Simulation interface): flexrobot's "
                       f"master runs FMI 2.0 and 3.0 Co-Simulation FMUs")
    _check_binary(path, md.coSimulation.modelIdentifier, platform_tuple if fmi3 else fmpy_platform)
    return md


def _check_binary(path: Path, model_identifier: str, folder: str = fmpy_platform) -> None:
    """FMUError unless the FMU has a binary for this platform in binaries/<folder> (a
    source-only FMU, or one built for another platform, cannot run here)."""
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    if f"binaries/{folder}/{model_identifier}{sharedLibraryExtension}" in names:
        return
    built = sorted({n.split("/")[1] for n in names if n.startswith("binaries/") and n.count("/") >= 2 and n.split("/")[1]})
    raise FMUError(f"{path}: no binary for {folder} (binaries/{folder}/{model_identifier}"
                   f"{sharedLibraryExtension}); it has {', '.join(built) if built else 'none'}"
                   + ("" if built else " (a source-only FMU)"))


#: the master's type of an FMI 3.0 type (FMI 2.0's are the master's own)
_MASTER_TYPES = {"Float64": "Real", "Float32": "Real", **{t: "Integer" for t in (
    "Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32", "Int64", "UInt64")}}


def variable_infos(md) -> dict:
    """name -> VarInfo; an output depends on inputs unless its dependencies say otherwise."""
    deps = {}
    for unknown in md.outputs:
        if unknown.dependencies is None:  # not given: depends on everything
            deps[unknown.variable.name] = True
        else:
            deps[unknown.variable.name] = any(d.causality == "input" for d in unknown.dependencies)
    out = {}
    for v in md.modelVariables:
        if v.dimensions or v.dimensionValueReferences:  # FMI 3.0 arrays: the master moves scalars
            continue
        declared = v.declaredType
        items = tuple((i.name, int(i.value)) for i in declared.items) if declared is not None and declared.items else ()
        lo = v.min if v.min is not None else (declared.min if declared is not None else None)
        hi = v.max if v.max is not None else (declared.max if declared is not None else None)
        type_ = _MASTER_TYPES.get(v.type, v.type)
        out[v.name] = VarInfo(
            v.name, v.causality, type_, v.unit or (declared.unit if declared else "") or "",
            deps.get(v.name, v.causality == "output"), v.variability or "", _start(v, type_),
            _number(lo), _number(hi), items, v.description or "")
    return out


def _number(text):
    return None if text is None else float(text)


def _start(v, type_):
    if v.start is None:
        return None
    if type_ == "Boolean":
        return str(v.start).strip().lower() in ("true", "1")
    try:
        return {"Real": float, "Integer": int, "Enumeration": int}.get(type_, lambda x: x)(v.start)
    except (TypeError, ValueError):
        return v.start


_HELD: dict[Path, ctypes.PyDLL] = {}


def _raw_args(vrs) -> tuple:
    """(value references, their number, a buffer for the values): ready-made arguments of a raw
    fmi2GetReal or fmi2SetReal after the instance."""
    n = len(vrs)
    return (fmi2.fmi2ValueReference * n)(*vrs), ctypes.c_size_t(n), (fmi2.fmi2Real * n)()


def _hot_functions(unzipdir: Path, md, dll):
    """fmi2SetReal, fmi2GetReal and fmi2DoStep called with the GIL held (ctypes.PyDLL). Through
    fmpy's CDLL every call releases the GIL and a pythonfmu FMU takes it back at once: tens of
    microseconds a call, more on a busy machine; for an FMU that does not run Python, holding it
    only keeps other Python threads waiting during the call. The set and get functions declare no
    argument types: they are called with ready-made ctypes arguments, which ctypes then passes as
    they are (converting four arguments costs more than the call itself)."""
    binary = unzipdir / "binaries" / fmpy_platform / (md.coSimulation.modelIdentifier + sharedLibraryExtension)
    lib = _HELD.get(binary)
    if lib is None:
        lib = _HELD[binary] = ctypes.PyDLL(str(binary))
    set_real, get_real, do_step = lib["fmi2SetReal"], lib["fmi2GetReal"], lib["fmi2DoStep"]
    set_real.restype = get_real.restype = dll.fmi2SetReal.restype
    do_step.argtypes, do_step.restype = dll.fmi2DoStep.argtypes, dll.fmi2DoStep.restype
    try:  # our native loader's one call for the three of a step (cosim/native/loader.c)
        exchange = lib["flexrobot_fmi2Exchange"]
        exchange.restype = dll.fmi2DoStep.restype
    except AttributeError:
        exchange = None
    return set_real, get_real, do_step, exchange


class FMUComponent:
    """One instance of an FMU file (extracted once per process, see extracted()); for an FMI 3.0
    file, an :class:`.fmu3.FMU3Component`."""

    def __new__(cls, name: str, path: Path | str):
        if cls is FMUComponent and load_description(Path(path)).fmiVersion.startswith("3."):
            from .fmu3 import FMU3Component

            cls = FMU3Component
        return super().__new__(cls)

    def __init__(self, name: str, path: Path | str):
        self.name = name
        self.path = Path(path)
        self.md = load_description(self.path)
        self.variables = variable_infos(self.md)
        self.is_sampler = any(v.depends_on_inputs for v in self.variables.values() if v.causality == "output")
        self.can_get_state = bool(self.md.coSimulation.canGetAndSetFMUstate)
        self._vars = {v.name: v for v in self.md.modelVariables}
        self.unzipdir = extracted(self.path, self.md.coSimulation.modelIdentifier)
        self.fmu: fmi2.FMU2Slave | None = None
        self.messages: list[str] = []
        self._plans: dict = {}  #: names -> _groups(names)
        self._dead = False  #: after an error: no more calls but terminate and free
        self._fatal = False  #: after fmi2Fatal: no call at all
        self._start: dict = {}
        self._t = 0.0

    # ---- errors --------------------------------------------------------------------------------
    def _reason(self, exc) -> str:
        status = STATUS_NAMES.get(getattr(exc, "status", None), "error")
        detail = next((m for m in reversed(self.messages) if not m.startswith("[ok]")), "")
        return f"{exc.__class__.__name__} ({status}){': ' + detail if detail else ''}"

    def _alive(self, what) -> None:
        if self._dead:
            raise ComponentError(self.name, self._t, f"{what}: instance unusable after an earlier error")

    def _call(self, what, fn, *args):
        self._alive(what)
        try:
            return fn(*args)
        except FMICallException as exc:
            status = getattr(exc, "status", 3)
            self._dead = self._dead or status >= 3
            self._fatal = self._fatal or status >= 4
            raise ComponentError(self.name, self._t, f"{what} failed: {self._reason(exc)}") from exc

    def _status(self, what, status) -> None:
        if status > 1:  # worse than fmi2Warning
            self._dead = self._dead or status >= 3
            self._fatal = self._fatal or status >= 4
            exc = FMICallException(function=what, status=status)
            raise ComponentError(self.name, self._t, f"{what} failed: {self._reason(exc)}")

    # ---- typed values by name (setup, events, recording) ---------------------------------------
    def _groups(self, names):
        """[(type, value references, positions)] of the named variables (cached per names)."""
        key = tuple(names)
        found = self._plans.get(key)
        if found is None:
            found = self._plans[key] = self._group(names)
        return found

    def _group(self, names):
        groups = {}
        for i, n in enumerate(names):
            v = self._vars[n]
            vrs, idx = groups.setdefault("Integer" if v.type == "Enumeration" else v.type, ([], []))
            vrs.append(v.valueReference)
            idx.append(i)
        return [(t, vrs, idx, _raw_args(vrs) if t == "Real" else None) for t, (vrs, idx) in groups.items()]

    def _fmi(self, name, value):
        """An Enumeration value given by its item's name as the item's value."""
        items = self.variables[name].items
        return dict(items).get(value, value) if items and isinstance(value, str) else value

    def set(self, names, values) -> None:
        fmu = self.fmu
        setters = {"Real": (fmu.setReal, float), "Integer": (fmu.setInteger, int),
                   "Boolean": (fmu.setBoolean, bool), "String": (fmu.setString, str)}
        for type_, vrs, idx, _ in self._groups(names):
            setter, conv = setters[type_]
            self._call("set" + type_, setter, vrs, [conv(self._fmi(names[i], values[i])) for i in idx])

    def get(self, names) -> list:
        fmu = self.fmu
        getters = {"Real": fmu.getReal, "Integer": fmu.getInteger, "Boolean": fmu.getBoolean,
                   "String": fmu.getString}
        out = [0.0] * len(names)
        for type_, vrs, idx, raw in self._groups(names):
            if raw is not None:  # Reals (the recorder's case): the raw call, as at a step
                if self._dead:
                    self._alive("getReal")
                self._status("getReal", self._raw_get(self._ctypes_comp, *raw))
                for i, v in zip(idx, raw[2]):
                    out[i] = v
                continue
            for i, v in zip(idx, self._call("get" + type_, getters[type_], vrs)):
                out[i] = v.decode() if isinstance(v, bytes) else (v if type_ == "String" else float(v))
        return out

    def _instantiate_failed(self, t0: float, exc: Exception):
        """The ComponentError for an instantiation that raised exc, with the FMU's last message."""
        self.fmu = None
        detail = next((m for m in reversed(self.messages) if not m.startswith("[ok]")), "")
        tool = (" (the FMU needs its exporting tool, needsExecutionTool = true: is that "
                "installed here?)") if self.md.coSimulation.needsExecutionTool else ""
        raise ComponentError(self.name, t0, f"instantiate failed: {exc}"
                             + (f": {detail}" if detail else "") + tool) from exc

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
            self._instantiate_failed(t0, exc)
        self._raw_set, self._raw_get, self._raw_step, self._raw_exchange = _hot_functions(self.unzipdir, md, self.fmu.dll)
        self._comp = self.fmu.component
        self._ctypes_comp = ctypes.c_void_p(self._comp)
        self._no_set_prior = fmi2.fmi2True  #: until a saved state may be set again (get_state)
        self._call("setupExperiment", self.fmu.setupExperiment, None, t0, None)
        self._start = dict(start_values)
        if start_values:
            self.set(list(start_values), list(start_values.values()))
        self._call("enterInitializationMode", self.fmu.enterInitializationMode)

    def bind(self, inputs, outputs, out):
        """Real inputs and outputs on the raw calls; other types through fmpy's typed calls."""
        self._out = out
        self._in_names, self._out_names = list(inputs), list(outputs)
        reals = all(self.variables[n].type == "Real" for n in (*inputs, *outputs))
        self._fast = reals
        n_in = len(inputs)
        inbuf = np.array([float(self._start.get(n, self.variables[n].start or 0.0)) for n in inputs])
        if not reals:
            self._inbuf = inbuf
            return inbuf
        comp = self._ctypes_comp
        in_vrs, in_n, in_vals = _raw_args([self._vars[n].valueReference for n in inputs])
        in_vals[:] = inbuf.tolist()
        self._set_args = (comp, in_vrs, in_n, in_vals)
        out_vrs, out_n, _ = _raw_args([self._vars[n].valueReference for n in outputs])
        self._get_args = (comp, out_vrs, out_n, out.ctypes.data_as(ctypes.POINTER(fmi2.fmi2Real)))
        return np.ctypeslib.as_array(in_vals) if n_in else inbuf

    def stepper(self):
        """push_inputs, do_step and pull_outputs in one call into the FMU, where its binary is our
        native loader and every connected value is Real; else None."""
        if not self._fast or self._raw_exchange is None:
            return None
        exchange, (comp, in_vrs, in_n, in_vals), (_, out_vrs, out_n, out) = \
            self._raw_exchange, self._set_args, self._get_args
        step, failed = (fmi2.fmi2Real * 2)(), ctypes.c_int()
        where, calls = ctypes.byref(failed), ("setReal", "doStep", "getReal")

        def run(t: float, h: float) -> None:
            self._t = t
            if self._dead:
                self._alive("doStep")
            step[0], step[1] = t, h
            status = exchange(comp, in_vrs, in_n, in_vals, step, self._no_set_prior, out_vrs, out_n, out, where)
            if status > 1:
                self._status(calls[failed.value], status)

        return run

    def push_inputs(self) -> None:
        if not self._fast:
            return self.set(self._in_names, self._inbuf.tolist())
        if self._dead:
            self._alive("setReal")
        status = self._raw_set(*self._set_args)
        if status > 1:
            self._status("setReal", status)

    def pull_outputs(self) -> None:
        if not self._out_names:
            return
        if not self._fast:
            self._out[:] = self.get(self._out_names)
            return
        if self._dead:
            self._alive("getReal")
        status = self._raw_get(*self._get_args)
        if status > 1:
            self._status("getReal", status)

    def exit_initialization(self) -> None:
        self._call("exitInitializationMode", self.fmu.exitInitializationMode)

    def do_step(self, t: float, h: float) -> None:
        self._t = t
        if self._dead:
            self._alive("doStep")
        status = self._raw_step(self._comp, t, h, self._no_set_prior)
        if status > 1:
            self._status("doStep", status)

    #: the FMI functions that get, set and free a state (FMI 3.0 spells them "...FMUState"), and
    #: the FMI version's false (noSetFMUStatePriorToCurrentPoint once a state was taken)
    STATE_CALLS, FALSE = ("getFMUstate", "setFMUstate", "freeFMUstate"), fmi2.fmi2False

    def get_state(self):
        self._no_set_prior = self.FALSE  # the steps that follow may be rolled back
        return self._call(self.STATE_CALLS[0], getattr(self.fmu, self.STATE_CALLS[0]))

    def set_state(self, state) -> None:
        self._call(self.STATE_CALLS[1], getattr(self.fmu, self.STATE_CALLS[1]), state)

    def free_state(self, state) -> None:
        if self.fmu is not None and not self._dead:
            self._call(self.STATE_CALLS[2], getattr(self.fmu, self.STATE_CALLS[2]), state)

    def terminate(self) -> None:
        fmu, self.fmu = self.fmu, None
        if fmu is not None and not self._fatal:
            if not self._dead:
                try:
                    fmu.terminate()
                except FMICallException:
                    pass
            fmu.freeInstance()  # the binary stays loaded through its anchor (see extracted())
        _SINKS.pop(self.name, None)
