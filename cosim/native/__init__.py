"""FMUs that run in native (non-Python) hosts as they are: ``flexrobot build``'s last step.

pythonfmu's (and pythonfmu3's) binary runs only where Python runs already. :func:`add_native_loader`
compiles ``loader.c`` (for FMI 3.0 ``loader3.c``, which includes it, against fmpy's FMI 3.0
headers) with the C compiler it finds and puts it in front of that binary in each FMU
(``<binaries>``: ``binaries/linux64`` for FMI 2.0, ``binaries/x86_64-linux`` for FMI 3.0):

- ``<binaries>/<modelIdentifier>.so``: the loader, which the host loads;
- ``<binaries>/<modelIdentifier>.pythonfmu.so`` (``.pythonfmu3.so``): the tool's binary, unchanged;
- ``resources/flexrobot-native/python.txt``: the Python the FMU was built with (``describe.py``'s
  output: interpreter, its shared libpython, version), which the loader starts in a native host;
- ``resources/flexrobot-native/describe.py``: run by the loader on ``FLEXROBOT_PYTHON``, the
  variable that points the FMU at another Python;
- ``resources/flexrobot-native/fmu.txt``: for our FMUs, the value reference of ``fmu_failed``, which
  the loader reads after ``fmi2ExitInitializationMode`` to end a refused initialization with
  fmi2Error (pythonfmu has no way to return it).

In a Python host the loader only forwards the calls. In every host it also removes the tool's
crashes (see loader.c and loader3.c): heap corruption at process exit, a segfault on a wrong
resource location, one when an instance is freed with log messages still queued, and calls on a
NULL instance. Where the loader cannot be made (no C compiler, no shared libpython, not Linux
x86-64), the FMUs stay plain pythonfmu FMUs, which run in Python hosts only, and one warning line
says why.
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
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable
from xml.etree import ElementTree

from ...contract import BuildError, FlexrobotWarning
from ...fmus.adapter import FAILED_VARIABLE
from .describe import describe

HERE = Path(__file__).resolve().parent
RESOURCES = "resources/flexrobot-native"


@dataclass(frozen=True)
class Loader:
    """What differs between the loaders of the FMI 2.0 and the FMI 3.0 FMUs."""

    source: str  #: the C file compiled (the others of ``sources`` it includes)
    sources: tuple[str, ...]  #: what the loader is made of, for its hash
    binaries: str  #: the FMU's binaries folder for this platform
    tool: str  #: the binary it stands in front of, kept as <modelIdentifier><tool>.so
    failed: str  #: where the model description declares the fmu_failed variable
    exports: str | None  #: a linker version script: the functions the loader exports
    without: str  #: what the FMUs are without it


#: by FMI major version
LOADERS = {
    "2": Loader("loader.c", ("loader.c", "describe.py"), "binaries/linux64", ".pythonfmu",
                f"ModelVariables/ScalarVariable[@name='{FAILED_VARIABLE}']", None,
                "the FMUs run in Python hosts only (fmpy, libcosimpy, ecospy) and keep pythonfmu 0.7.0's crashes"),
    # loader.c's FMI 2.0 functions stay inside the FMI 3.0 loader
    "3": Loader("loader3.c", ("loader3.c", "loader.c", "describe.py"), "binaries/x86_64-linux", ".pythonfmu3",
                f"ModelVariables/Boolean[@name='{FAILED_VARIABLE}']", "{ global: fmi3*; local: *; };\n",
                "the FMI 3.0 FMUs run in Python hosts only (fmpy, ecospy) and keep pythonfmu3 0.3.4's crashes"),
}


class LoaderUnavailable(BuildError):
    """The loader cannot be built here; the message says why."""


def fmi_headers() -> Path:
    """fmpy's copy of the FMI 2.0 and 3.0 headers."""
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def compile_loader(dest: Path, fmi: str = "2") -> Path:
    """The loader of FMI version ``fmi`` compiled to dest (a shared library); LoaderUnavailable
    naming the reason."""
    loader = LOADERS[fmi]
    options = []
    if loader.exports:
        script = dest.with_name(f"{dest.stem}.map")
        script.write_text(loader.exports)
        options.append(f"-Wl,--version-script={script}")
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        raise LoaderUnavailable(f"native hosts are supported on Linux x86-64 only, not {sys.platform} {platform.machine()}")
    cc = next((c for c in (os.environ.get("CC"), "gcc", "cc") if c and shutil.which(c)), None)
    if cc is None:
        raise LoaderUnavailable("no C compiler (gcc or cc, or $CC) found")
    cmd = [cc, "-shared", "-fPIC", "-O2", "-fvisibility=hidden", "-Wall", "-Wno-format-truncation",
           "-Wl,-z,nodelete", *options, "-I", str(fmi_headers()), str(HERE / loader.source), "-o", str(dest),
           "-ldl", "-pthread"]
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


def _install(fmu: Path, binary_file: Path, record: str, loader: Loader) -> None:
    """Rewrite the FMU file with the loader in front of the tool's binary."""
    with zipfile.ZipFile(fmu) as z:
        md = ElementTree.fromstring(z.read("modelDescription.xml"))
        mid = md.find("CoSimulation").get("modelIdentifier")
        binary = f"{loader.binaries}/{mid}.so"
        failed = md.find(loader.failed)
        tmp = fmu.with_name(fmu.name + ".tmp")
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
            for info in z.infolist():
                data = z.read(info)
                if info.filename == binary:
                    info.filename = f"{loader.binaries}/{mid}{loader.tool}.so"
                out.writestr(info, data)
            out.write(binary_file, binary)
            out.writestr(f"{RESOURCES}/python.txt", record)
            out.write(HERE / "describe.py", f"{RESOURCES}/describe.py")
            if failed is not None:  # the loader turns a refused initialization into an error status
                out.writestr(f"{RESOURCES}/fmu.txt", f"failed_vr={failed.get('valueReference')}\n")
    tmp.replace(fmu)


def loader_hash(fmi: str = "2") -> str:
    """SHA-256 of the loader's sources: FMUs built with other sources (or none) are rebuilt."""
    return hashlib.sha256(b"".join((HERE / f).read_bytes() for f in LOADERS[fmi].sources)).hexdigest()


def add_native_loader(fmus: Iterable[Path], fmi: str = "2") -> bool:
    """Give each FMU file of FMI version ``fmi`` the native loader. Where it cannot be built,
    warn once (a FlexrobotWarning: one ``warning:`` line on the command line), leave the FMUs as
    they are, and return False."""
    loader = LOADERS[fmi]
    try:
        record = _record()
        with tempfile.TemporaryDirectory(prefix="flexrobot_loader_") as tmp:
            binary = compile_loader(Path(tmp) / "loader.so", fmi)
            for fmu in fmus:
                _install(Path(fmu), binary, record, loader)
    except LoaderUnavailable as exc:
        warnings.warn(f"{exc}: {loader.without} (docs/other-tools.md)", FlexrobotWarning, stacklevel=2)
        return False
    return True
