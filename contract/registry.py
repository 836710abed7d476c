"""The units that can run in-process and be built as FMUs, found through entry points.

A package registers a unit with one line in its ``pyproject.toml`` (the Python convention for
plug-ins, read with :func:`importlib.metadata.entry_points`)::

    [project.entry-points."flexrobot.units"]
    MyController = "mypackage.declaration:REGISTRATION"

The entry point's name is the FMU model identifier; it names a :class:`Registration`, which gives
as ``"module:attribute"`` strings, resolved on first use, the unit's variable declaration and its
parameter check (plain numpy modules: reading and validating a scenario imports no compiled
physics and no FMI code) and the unit class that implements it. This module names no unit.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass
from functools import lru_cache
from importlib.metadata import entry_points

from .errors import RegistryError
from .unit import VarInfo, variable_infos

#: the entry-point group units register in
GROUP = "flexrobot.units"


@dataclass(frozen=True)
class Registration:
    model_identifier: str
    description: str
    variables: str  #: "module:NAME" of the tuple of Variable
    check: str  #: "module:function": values -> the unit's parameter object, ParameterError if invalid
    unit: str  #: "module:Class" of the Unit subclass

    @property
    def package(self) -> str:
        """The top-level package the unit's code lives in (bundled into its FMU)."""
        return self.unit.partition(":")[0].split(".")[0]


@lru_cache(maxsize=1)
def units() -> dict[str, Registration]:
    """model identifier -> Registration of every registered unit, sorted by model identifier;
    RegistryError when an entry point is not a Registration of its name,
    or two packages register different units under one name."""
    found: dict[str, tuple[str, Registration]] = {}
    for ep in entry_points(group=GROUP):
        if ep.name in found:
            if found[ep.name][0] != ep.value:
                raise RegistryError(f"two units register as {ep.name!r}: {found[ep.name][0]} and {ep.value}")
            continue  # the same distribution seen twice on sys.path
        reg = ep.load()
        if not isinstance(reg, Registration) or reg.model_identifier != ep.name:
            raise RegistryError(f"entry point {ep.name} = {ep.value} ({GROUP}) is not a Registration "
                                f"of model identifier {ep.name!r}")
        found[ep.name] = (ep.value, reg)
    return {name: found[name][1] for name in sorted(found)}


def _resolve(ref: str):
    module, _, attr = ref.partition(":")
    return getattr(importlib.import_module(module), attr)


def declaration(model_identifier: str) -> tuple:
    """The Variable declaration of a registered unit."""
    return _resolve(units()[model_identifier].variables)


@lru_cache(maxsize=None)
def catalogue(model_identifier: str) -> dict[str, VarInfo]:
    """name -> VarInfo of a registered unit (do not mutate: shared)."""
    return variable_infos(declaration(model_identifier))


def check_parameters(model_identifier: str, values: dict):
    """The unit's parameter object from a full set of parameter values by name (the declared
    starts, overridden); ParameterError naming the parameter when one is invalid."""
    return _resolve(units()[model_identifier].check)(values)


def unit_class(model_identifier: str):
    """The Unit subclass of a registered unit (imports its implementation)."""
    return _resolve(units()[model_identifier].unit)
