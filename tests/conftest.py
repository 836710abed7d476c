"""Shared fixtures: the FMUs are built once per test session from the installed code."""

import ctypes
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

WORKER = Path(__file__).with_name("fmu_worker.py")
LIBTBB = "libtbb.so.12"
TOYS_DIR = Path(__file__).with_name("toy_fmus")
TOYS = ("Mass", "Spring", "Integrator", "Stepper", "Copy", "Oscillator", "Affine", "Plant", "Typed")


def have_libtbb() -> bool:
    """Whether ecospy's native library can load: it needs libtbb.so.12, which pip does not install."""
    try:
        ctypes.CDLL(LIBTBB)
        return True
    except OSError:
        return False


def require_libtbb() -> None:
    """Skip, saying why, where ecos cannot run."""
    if not have_libtbb():
        pytest.skip(f"ecos (ecospy) needs {LIBTBB}, which pip does not install: on Debian, "
                    f"apt-get install libtbb12 (.ci/run does)")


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
