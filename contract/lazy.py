"""Package namespaces whose names are imported on first use (PEP 562).

``plant`` and ``controllers`` export compiled code; importing them lazily lets their plain-numpy
modules (parameters, declarations) load without compiling anything.
"""

from __future__ import annotations

import importlib


def lazy_exports(package: str, exports: dict[str, tuple[str, ...]]):
    """(__getattr__, __dir__, __all__) for a package exporting ``{module: names}``; a module
    name is relative to the package (``"model"``, ``"..contract"``)."""
    module_of = {name: module for module, names in exports.items() for name in names}
    names = sorted(module_of)

    def __getattr__(name):
        module = module_of.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        target = module if module.startswith(".") else f".{module}"
        return getattr(importlib.import_module(target, package), name)

    def __dir__():
        return names

    return __getattr__, __dir__, names
