"""Shared fixtures: the FMUs are built once per test session from the installed code."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

WORKER = Path(__file__).with_name("fmu_worker.py")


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
