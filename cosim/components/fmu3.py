"""Any FMI 3.0 Co-Simulation FMU as a master component, on fmpy's FMU3Slave.

The FMI 2.0 component (:class:`.fmu.FMUComponent`) with FMI 3.0's calls: the connected Float64
values cross in one raw ``fmi3SetFloat64`` / ``fmi3GetFloat64`` per component and step on
preallocated arrays, ``fmi3DoStep`` is called raw too; other types go through fmpy's typed calls
(an Enumeration is an Int64 there). The instance runs without Event Mode: after initialization
it is in Step Mode. Its log messages (FMI 3.0 passes plain text) are kept for the reasons of a
failure, as for FMI 2.0, and after an error no further call but terminate and free is made.
Arrays are not exchanged (the master moves scalars; variable_infos leaves them out).
"""

from __future__ import annotations

import ctypes
from ctypes import CDLL, byref
from pathlib import Path

from fmpy import fmi3, platform_tuple, sharedLibraryExtension

from ...contract import ComponentError
from .fmu import ANCHORS, STATUS_NAMES, FMUComponent

#: fmpy's typed call of each FMI 3.0 type (an Enumeration's values are Int64)
_TYPED = {"Float64": "Float64", "Float32": "Float32", "Enumeration": "Int64", "Boolean": "Boolean",
          "String": "String", **{t: t for t in ("Int8", "UInt8", "Int16", "UInt16", "Int32", "UInt32",
                                                "Int64", "UInt64")}}
_CONVERT = {"Boolean": bool, "String": str, "Float64": float, "Float32": float}
_HELD: dict[Path, ctypes.PyDLL] = {}


def _raw_args(vrs) -> tuple:
    """(value references, their number, a buffer for the values, the number of values): the
    ready-made arguments of a raw fmi3GetFloat64 or fmi3SetFloat64 after the instance."""
    n = len(vrs)
    return (fmi3.fmi3ValueReference * n)(*vrs), ctypes.c_size_t(n), (fmi3.fmi3Float64 * n)(), ctypes.c_size_t(n)


class FMU3Component(FMUComponent):
    """One instance of an FMI 3.0 Co-Simulation FMU file."""

    STATE_CALLS, FALSE = ("getFMUState", "setFMUState", "freeFMUState"), fmi3.fmi3False

    def __init__(self, name: str, path: Path | str):
        super().__init__(name, path)
        self.binary = self.unzipdir / "binaries" / platform_tuple / (
            self.md.coSimulation.modelIdentifier + sharedLibraryExtension)
        if self.unzipdir not in ANCHORS and self.binary.is_file():  # see fmu.extracted()
            ANCHORS[self.unzipdir] = CDLL(str(self.binary))

    def _log(self, env, status, category, message) -> None:
        text = message.decode(errors="replace") if isinstance(message, bytes) else str(message)
        self.messages.append(f"[{STATUS_NAMES.get(status, status)}] {text}")
        del self.messages[:-50]

    # ---- typed values by name ------------------------------------------------------------------
    def _group(self, names):
        groups = {}
        for i, n in enumerate(names):
            vrs, idx = groups.setdefault(_TYPED[self._vars[n].type], ([], []))
            vrs.append(self._vars[n].valueReference)
            idx.append(i)
        return [(t, vrs, idx, _raw_args(vrs) if t == "Float64" else None) for t, (vrs, idx) in groups.items()]

    def set(self, names, values) -> None:
        for type_, vrs, idx, _ in self._groups(names):
            conv = _CONVERT.get(type_, int)
            self._call("set" + type_, getattr(self.fmu, "set" + type_), vrs,
                       [conv(self._fmi(names[i], values[i])) for i in idx])

    def get(self, names) -> list:
        out = [0.0] * len(names)
        for type_, vrs, idx, raw in self._groups(names):
            if raw is not None:  # Float64 (the recorder's case): the raw call, as at a step
                if self._dead:
                    self._alive("getFloat64")
                self._status("getFloat64", self._raw_get(self._ctypes_comp, *raw))
                for i, v in zip(idx, raw[2]):
                    out[i] = v
                continue
            for i, v in zip(idx, self._call("get" + type_, getattr(self.fmu, "get" + type_), vrs)):
                out[i] = v.decode() if isinstance(v, bytes) else (v if type_ == "String" else float(v))
        return out

    # ---- component protocol ----------------------------------------------------------------------
    def setup(self, start_values: dict, t0: float, t_end: float) -> None:
        self._t = t0
        md = self.md
        self.fmu = fmi3.FMU3Slave(guid=md.guid, unzipDirectory=str(self.unzipdir),
                                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName=self.name)
        try:
            self.fmu.instantiate(loggingOn=True, logMessage=self._log)
        except Exception as exc:
            self._instantiate_failed(t0, exc)
        lib = _HELD.get(self.binary)
        if lib is None:  # the calls of every step with the GIL held (see fmu._hot_functions)
            lib = _HELD[self.binary] = ctypes.PyDLL(str(self.binary))
        # no argument types: called with ready-made ctypes arguments (converting eight arguments
        # would cost as much as the step of a controller)
        self._raw_set, self._raw_get, self._raw_step = lib["fmi3SetFloat64"], lib["fmi3GetFloat64"], lib["fmi3DoStep"]
        self._raw_set.restype = self._raw_get.restype = self._raw_step.restype = fmi3.fmi3Status
        self._raw_exchange = None  # the loader's one-call step is FMI 2.0's (see FMUComponent.stepper)
        self._comp = self.fmu.component
        self._ctypes_comp = ctypes.c_void_p(self._comp)
        self._event, self._terminate, self._early = fmi3.fmi3Boolean(), fmi3.fmi3Boolean(), fmi3.fmi3Boolean()
        self._last = fmi3.fmi3Float64()
        self._step_flags = (byref(self._event), byref(self._terminate), byref(self._early), byref(self._last))
        self._no_set_prior = fmi3.fmi3True  #: until a saved state may be set again (get_state)
        self._start = dict(start_values)
        if start_values:
            self.set(list(start_values), list(start_values.values()))
        self._call("enterInitializationMode", self.fmu.enterInitializationMode, None, t0)

    def bind(self, inputs, outputs, out):
        buffer = super().bind(inputs, outputs, out)
        if self._fast:  # FMI 3.0's calls also take the number of values (arrays): here as many
            self._set_args = (*self._set_args, self._set_args[2])
            self._get_args = (*self._get_args, self._get_args[2])
        return buffer

    def do_step(self, t: float, h: float) -> None:
        self._t = t
        if self._dead:
            self._alive("doStep")
        status = self._raw_step(self._ctypes_comp, ctypes.c_double(t), ctypes.c_double(h), self._no_set_prior,
                                *self._step_flags)
        if status > 1:
            self._status("doStep", status)
        if self._terminate.value:
            self._dead = True
            raise ComponentError(self.name, t, "doStep: the FMU ended the simulation (terminateSimulation)")

    def terminate(self) -> None:
        fmu, self.fmu = self.fmu, None
        if fmu is not None and not self._fatal:
            if not self._dead:
                try:
                    fmu.terminate()
                except Exception:  # noqa: BLE001 - an FMICallException: it is shutting down anyway
                    pass
            fmu.freeInstance()  # the binary stays loaded through its anchor
