"""Shared fixtures (the FMUs are built once per test session, per worker, from the installed
code), the probes of what some tests need beyond pip, and the session's set-up: numba's kernels
compiled once before pytest-xdist starts its workers."""

import functools
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

import pytest

from cdp import CHROMIUM

WORKER = Path(__file__).with_name("fmu_worker.py")
TOYS_DIR = Path(__file__).with_name("toy_fmus")
LIBTBB = "libtbb.so.12"
TOYS = ("Mass", "Spring", "Integrator", "Stepper", "Copy", "Oscillator", "Affine", "Plant", "Typed")


WARM_KERNELS = Path(__file__).with_name("warm_kernels.py")
#: OpenBLAS's settings in this process's environment, for hosts started with no other: the
#: kernels OpenBLAS picks (OPENBLAS_CORETYPE, or the CPU's own) decide the last digits of the
#: controllers' Riccati solutions (docs/results.md, "The same numbers in every process")
BLAS_ENV = {k: v for k, v in os.environ.items() if k.startswith("OPENBLAS_")}


# ---- the session -------------------------------------------------------------------------------

def pytest_configure(config):
    """In the main process (the xdist controller, or the only one): the folder where the FMUs
    keep the compiled code of the copy of flexrobot they bundle (FLEXROBOT_CACHE_DIR), for every
    process of the session, so that no test writes into the user's own cache. It is pytest's
    cache folder of this checkout (kept from one session to the next, like numba's cache of the
    checked-out code; `pytest --cache-clear` empties it), else a temporary one."""
    if hasattr(config, "workerinput") or "FLEXROBOT_CACHE_DIR" in os.environ:
        return  # a worker inherits the controller's
    cache = getattr(config, "cache", None)
    folder = cache.mkdir("flexrobot-cache") if cache is not None else Path(tempfile.mkdtemp(prefix="flexrobot-cache-"))
    os.environ["FLEXROBOT_CACHE_DIR"] = str(folder)


def pytest_sessionstart(session):
    """Before the xdist workers start (their own hook runs after this one): every numba kernel
    the tests use compiled into the on-disk cache, or loaded from it, in one process, so that no
    two workers compile the same kernel at once and the first compile is paid once."""
    config = session.config
    if hasattr(config, "workerinput") or not getattr(config.option, "numprocesses", None):
        return
    start = time.perf_counter()
    proc = subprocess.run([sys.executable, str(WARM_KERNELS)], capture_output=True, text=True, timeout=900)
    if proc.returncode != 0:
        raise pytest.UsageError(f"compiling the numba kernels failed ({WARM_KERNELS.name}):\n{proc.stderr[-3000:]}")
    spent = time.perf_counter() - start
    if spent > 10:
        config.get_terminal_writer().line(f"numba kernels compiled for the workers in {spent:.0f} s (cached: once)")


# ---- what some tests need beyond pip: one probe per resource, asked once per process ---------

def _import_error(module: str) -> str | None:
    """Why ``import module`` fails in a fresh Python (its last line of error), or None. A fresh
    process: a native library that fails to load leaves this one untouched."""
    proc = subprocess.run([sys.executable, "-c", f"import {module}"], capture_output=True, text=True, timeout=120)
    return None if proc.returncode == 0 else (proc.stderr.strip().splitlines() or [f"exit {proc.returncode}"])[-1]


def _command_error(*cmd) -> str | None:
    """Why ``cmd`` cannot run here (not found, or its exit status), or None."""
    if shutil.which(cmd[0]) is None:
        return f"{cmd[0]} not found"
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120, stdin=subprocess.DEVNULL)
    return None if proc.returncode == 0 else f"{' '.join(map(str, cmd))}: exit {proc.returncode} {proc.stderr.strip()[-300:]}"


def _gcc_error() -> str | None:
    """Why gcc cannot build a shared library here (what the native loader and the C FMUs need)."""
    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp, "probe.c")
        src.write_text("int probe(void) { return 0; }\n")
        return _command_error("gcc", "-shared", "-fPIC", str(src), "-o", str(Path(tmp, "probe.so")))


def _ffmpeg_error() -> str | None:
    """Why imageio-ffmpeg's ffmpeg binary cannot run here."""
    try:
        import imageio_ffmpeg
    except ImportError as exc:
        return str(exc)
    return _command_error(imageio_ffmpeg.get_ffmpeg_exe(), "-version")


@dataclass(frozen=True)
class Resource:
    what: str  #: what it is, for the reason
    remedy: str  #: how to get it
    probe: Callable[[], str | None]  #: None where it works, else why not


RESOURCES = {
    "ecos": Resource("ecos (ecospy and its ecos command)",
                     f"their native library needs {LIBTBB}, which pip does not install: on Debian, apt-get install "
                     "libtbb12 (.ci/run does)", lambda: _import_error("ecospy")),
    "libcosim": Resource("libcosim (libcosimpy)", "pip install -e '.[test]'",
                         lambda: _import_error("libcosimpy.CosimExecution")),
    "chromium": Resource("headless Chromium", f"{CHROMIUM} is Debian's chromium: apt-get install chromium "
                         "(.ci/run does)", lambda: _command_error(str(CHROMIUM), "--version")),
    "gcc": Resource("a C compiler (gcc)", "on Debian, apt-get install gcc (.ci/run does); without it the "
                    "FMUs have no native loader", _gcc_error),
    "ffmpeg": Resource("ffmpeg (imageio-ffmpeg)", "pip install -e '.[test]'", _ffmpeg_error),
}


@functools.cache
def unavailable(name: str) -> str | None:
    """None where the resource works here, else the reason a test that needs it skips."""
    res = RESOURCES[name]
    error = res.probe()
    return None if error is None else f"{res.what} cannot run here ({error}); {res.remedy}"


def have(name: str) -> bool:
    return unavailable(name) is None


def require(name: str) -> None:
    """Skip the calling test, saying why and what to install, where the resource cannot run."""
    reason = unavailable(name)
    if reason is not None:
        pytest.skip(reason)


def cs_model_description(identifier: str, guid: str, variables: str, outputs: str, flags: str = "") -> str:
    """An FMI 2.0 Co-Simulation modelDescription.xml of the C FMUs built here: its ScalarVariable
    lines, its Unknown lines of the outputs, and more CoSimulation attributes (flags)."""
    return f"""<?xml version="1.0" encoding="UTF-8"?>
<fmiModelDescription fmiVersion="2.0" modelName="{identifier}" guid="{{{guid}}}"
    generationTool="flexrobot tests (C)" numberOfEventIndicators="0">
  <CoSimulation modelIdentifier="{identifier}" canHandleVariableCommunicationStepSize="true"{flags}/>
  <ModelVariables>
{variables}
  </ModelVariables>
  <ModelStructure>
    <Outputs>
{outputs}
    </Outputs>
  </ModelStructure>
</fmiModelDescription>
"""


def c_fmu(out: Path, identifier: str, source: str, macro: str, model_description: str) -> Path:
    """out/<identifier>.fmu: tests/native_fmus/<source> compiled with -D<macro> (gcc), with the
    model description given."""
    import fmpy

    so = out / f"{identifier}.so"
    subprocess.run(["gcc", "-shared", "-fPIC", "-O2", f"-D{macro}", f"-I{Path(fmpy.__file__).parent / 'c-code'}",
                    str(Path(__file__).parent / "native_fmus" / source), "-o", str(so)], check=True)
    path = out / f"{identifier}.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", model_description)
        z.write(so, f"binaries/linux64/{identifier}.so")
    return path


@pytest.fixture(scope="session")
def fmu_dir(tmp_path_factory):
    from flexrobot.cosim.build import build_fmus

    out = tmp_path_factory.mktemp("fmus")
    build_fmus(out)
    return out


@pytest.fixture(scope="session")
def run_worker(fmu_dir, tmp_path_factory):
    """run_worker(probe) -> the JSON a fresh process wrote after running the FMUs (cached)."""
    cache = {}

    def run(probe):
        if probe not in cache:
            dest = tmp_path_factory.mktemp("probe") / f"{probe}.json"
            proc = subprocess.run([sys.executable, str(WORKER), probe, str(fmu_dir), str(dest)],
                                  capture_output=True, text=True, timeout=600)
            assert proc.returncode == 0, f"worker {probe} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}"
            cache[probe] = json.loads(dest.read_text())
        return cache[probe]

    return run


@pytest.fixture(scope="session")
def toys(tmp_path_factory):
    """name -> built FMU path. Built in a fresh process: pythonfmu's builder imports the entry
    scripts and leaves their folder on sys.path, which must not happen in the process that
    instantiates them."""
    dest = tmp_path_factory.mktemp("toy_fmus")
    proc = subprocess.run([sys.executable, str(TOYS_DIR / "build_toys.py"), str(dest)],
                          capture_output=True, text=True, timeout=300,
                          env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
    assert proc.returncode == 0, f"building the toy FMUs failed:\n{proc.stdout}\n{proc.stderr}"
    paths = {name: dest / f"{name}.fmu" for name in TOYS}
    assert all(p.is_file() for p in paths.values())
    return paths


def requirements(folder) -> list[str]:
    """The requirement lines of an unzipped FMU's resources/requirements.txt."""
    lines = (ln.split("#")[0].strip() for ln in (Path(folder) / "resources" / "requirements.txt").read_text().splitlines())
    return [ln for ln in lines if ln]


def hint(folder) -> str:
    """What the native loader says to do when it finds no usable Python."""
    return (f"set FLEXROBOT_PYTHON to the python3 of an environment with {', '.join(requirements(folder))} "
            f"(this FMU's resources/requirements.txt: python3 -m pip install -r requirements.txt)")
