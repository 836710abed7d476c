"""The FMI 3.0 FMUs' native loader: ``flexrobot build --fmi 3``'s last step, as
:func:`flexrobot.cosim.native.add_native_loader` is the FMI 2.0 build's.

:func:`add_native_loader3` compiles ``loader3.c`` (which includes ``loader.c``) against fmpy's FMI
3.0 headers and puts it in front of pythonfmu3's binary in each FMU:

- ``binaries/x86_64-linux/<modelIdentifier>.so``: the loader, which the host loads;
- ``binaries/x86_64-linux/<modelIdentifier>.pythonfmu3.so``: pythonfmu3's binary, unchanged;
- ``resources/flexrobot-native/``: ``python.txt``, ``describe.py`` and ``fmu.txt``, as for FMI 2.0.

Where it cannot be built, the FMUs stay plain pythonfmu3 FMUs (Python hosts only, with
pythonfmu3's crashes: see loader3.c) and one warning line says why.
"""

from __future__ import annotations

import hashlib
import tempfile
import warnings
import zipfile
from pathlib import Path
from typing import Iterable
from xml.etree import ElementTree

from ...contract import FlexrobotWarning
from ...fmus.adapter import FAILED_VARIABLE
from . import HERE, RESOURCES, LoaderUnavailable, _record, compile_loader

BINARIES = "binaries/x86_64-linux"
#: the loader exports the FMI 3.0 functions only (loader.c's FMI 2.0 ones stay inside)
_EXPORTS = "{ global: fmi3*; local: *; };\n"


def compile_loader3(dest: Path) -> Path:
    """loader3.c compiled to dest; LoaderUnavailable naming the reason."""
    script = dest.with_name("exports.map")
    script.write_text(_EXPORTS)
    return compile_loader(dest, HERE / "loader3.c", [f"-Wl,--version-script={script}"])


def _install(fmu: Path, loader: Path, record: str) -> None:
    """Rewrite the FMU file with the loader in front of pythonfmu3's binary."""
    with zipfile.ZipFile(fmu) as z:
        md = ElementTree.fromstring(z.read("modelDescription.xml"))
        mid = md.find("CoSimulation").get("modelIdentifier")
        binary = f"{BINARIES}/{mid}.so"
        failed = md.find(f"ModelVariables/Boolean[@name='{FAILED_VARIABLE}']")
        tmp = fmu.with_name(fmu.name + ".tmp")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
            for info in z.infolist():
                data = z.read(info)
                if info.filename == binary:
                    info.filename = f"{BINARIES}/{mid}.pythonfmu3.so"
                out.writestr(info, data)
            out.write(loader, binary)
            out.writestr(f"{RESOURCES}/python.txt", record)
            out.write(HERE / "describe.py", f"{RESOURCES}/describe.py")
            if failed is not None:
                out.writestr(f"{RESOURCES}/fmu.txt", f"failed_vr={failed.get('valueReference')}\n")
    tmp.replace(fmu)


def loader3_hash() -> str:
    """SHA-256 of the FMI 3.0 loader's sources (loader.c is part of them)."""
    return hashlib.sha256(b"".join((HERE / f).read_bytes()
                                   for f in ("loader3.c", "loader.c", "describe.py"))).hexdigest()


def add_native_loader3(fmus: Iterable[Path]) -> bool:
    """Give each pythonfmu3 FMU file the native loader; where it cannot be built, warn once and
    return False."""
    try:
        record = _record()
        with tempfile.TemporaryDirectory(prefix="flexrobot_loader3_") as tmp:
            loader = compile_loader3(Path(tmp) / "loader3.so")
            for fmu in fmus:
                _install(Path(fmu), loader, record)
    except LoaderUnavailable as exc:
        warnings.warn(f"{exc}: the FMI 3.0 FMUs run in Python hosts only (fmpy, ecospy) and keep "
                      f"pythonfmu3 0.3.4's crashes (docs/other-tools.md)", FlexrobotWarning, stacklevel=2)
        return False
    return True
