"""FMUs that run in native (non-Python) hosts as they are: ``flexrobot build``'s last step.

pythonfmu's binary runs only where Python runs already. :func:`add_native_loader` compiles
``loader.c`` with the C compiler it finds and puts it in front of that binary in each FMU:

- ``binaries/linux64/<modelIdentifier>.so``: the loader, which the host loads;
- ``binaries/linux64/<modelIdentifier>.pythonfmu.so``: pythonfmu's binary, unchanged;
- ``resources/flexrobot-native/python.txt``: the Python the FMU was built with (``describe.py``'s
  output: interpreter, its shared libpython, version), which the loader starts in a native host;
- ``resources/flexrobot-native/describe.py``: run by the loader on ``FLEXROBOT_PYTHON``, the
  variable that points the FMU at another Python;
- ``resources/flexrobot-native/fmu.txt``: for our FMUs, the value reference of ``fmu_failed``, which
  the loader reads after ``fmi2ExitInitializationMode`` to end a refused initialization with
  fmi2Error (pythonfmu has no way to return it).

In a Python host the loader only forwards the calls. In every host it also removes three
crashes of pythonfmu 0.7.0 (see loader.c): heap corruption at process exit, a segfault on a wrong
resource location, and one when an instance is freed with log messages still queued.
Where the loader cannot be made (no C compiler, no shared libpython, not Linux x86-64), the FMUs
stay plain pythonfmu FMUs, which run in Python hosts only, and one warning line says why.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import warnings
import zipfile
from pathlib import Path
from typing import Iterable
from xml.etree import ElementTree

from ...contract import BuildError, FlexrobotWarning
from ...fmus.adapter import FAILED_VARIABLE
from .describe import describe

HERE = Path(__file__).resolve().parent
RESOURCES = "resources/flexrobot-native"


class LoaderUnavailable(BuildError):
    """The loader cannot be built here; the message says why."""


def fmi_headers() -> Path:
    """fmpy's copy of the FMI 2.0 headers."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_loader(dest: Path) -> Path:
    """loader.c compiled to dest (a shared library); LoaderUnavailable naming the reason."""
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise LoaderUnavailable(f"native hosts are supported on Linux x86-64 only, not {sys.platform} {platform.machine()}")
    cc = next((c for c in (os.environ.get("CC"), "gcc", "cc") if c and shutil.which(c)), None)
    if cc is None:
        raise LoaderUnavailable("no C compiler (gcc or cc, or $CC) found")
    cmd = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall", "-Wno-format-truncation",
           "-Wl,-z,nodelete", "-I", str(fmi_headers()), str(HERE / "loader.c"), "-o", str(dest), "-ldl", "-pthread"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        first = next((line for line in proc.stderr.splitlines() if "error" in line), proc.stderr.strip())
        raise LoaderUnavailable(f"{cc} could not compile the loader: {first}")
    return dest


def _record() -> str:
    """resources/flexrobot-native/python.txt: this Python, for the loader in a native host."""
    python = describe()
    if not python["libpython"]:
        raise LoaderUnavailable(f"{sys.executable} has no shared libpython for a native host to load")
    return "".join(f"{key}={value}\n" for key, value in python.items())


def _install(fmu: Path, loader: Path, record: str) -> None:
    """Rewrite the FMU file with the loader in front of pythonfmu's binary."""
    with zipfile.ZipFile(fmu) as z:
        md = ElementTree.fromstring(z.read("modelDescription.xml"))
        mid = md.find("CoSimulation").get("modelIdentifier")
        binary = f"binaries/linux64/{mid}.so"
        failed = md.find(f"ModelVariables/ScalarVariable[@name='{FAILED_VARIABLE}']")
        tmp = fmu.with_name(fmu.name + ".tmp")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
            for info in z.infolist():
                data = z.read(info)
                if info.filename == binary:
                    info.filename = f"binaries/linux64/{mid}.pythonfmu.so"
                out.writestr(info, data)
            out.write(loader, binary)
            out.writestr(f"{RESOURCES}/python.txt", record)
            out.write(HERE / "describe.py", f"{RESOURCES}/describe.py")
            if failed is not None:  # the loader turns a refused initialization into fmi2Error
                out.writestr(f"{RESOURCES}/fmu.txt", f"failed_vr={failed.get('valueReference')}\n")
    tmp.replace(fmu)


def loader_hash() -> str:
    """SHA-256 of the loader's sources: FMUs built with other sources (or none) are rebuilt."""
    return hashlib.sha256(b"".join((HERE / f).read_bytes() for f in ("loader.c", "describe.py"))).hexdigest()


def add_native_loader(fmus: Iterable[Path]) -> bool:
    """Give each pythonfmu FMU file the native loader. Where it cannot be built, warn once
    (a FlexrobotWarning: one ``warning:`` line on the command line), leave the FMUs as they are,
    and return False."""
    try:
        record = _record()
        with tempfile.TemporaryDirectory(prefix="flexrobot_loader_") as tmp:
            loader = compile_loader(Path(tmp) / "loader.so")
            for fmu in fmus:
                _install(Path(fmu), loader, record)
    except LoaderUnavailable as exc:
        warnings.warn(f"{exc}: the FMUs run in Python hosts only (fmpy, libcosimpy, ecospy) and "
                      f"keep pythonfmu 0.7.0's crashes (docs/other-tools.md)", FlexrobotWarning, stacklevel=2)
        return False
    return True
