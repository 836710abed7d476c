"""Package namespaces whose names are imported on first use (PEP 562), and kernels compiled on
first use.

``plant`` and ``controllers`` export compiled code; importing them lazily lets their plain-numpy
modules (parameters, declarations) load without compiling anything.
"""

from __future__ import annotations

import functools
import importlib


@functools.cache
def compiled(kernel, signature: str):
    """The compiled function of a kernel (a numba dispatcher) for one signature, loaded from
    numba's cache or compiled, once per process: only what a run uses is compiled. It is called
    without numba's dispatch (which types every argument at every call: about 0.1 us each), so it
    must be given exactly the signature's types (arrays float64[::1]: 1-D, C-contiguous)."""
    return kernel.compile(signature)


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
