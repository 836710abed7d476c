"""The FMUs in native (non-Python) hosts started with an empty environment: no virtual
environment on PATH, no LD_PRELOAD, no PYTHONPATH. The FMUs find libpython and the Python
environment they were built with by themselves (cosim/native).

tests/c_host.c is such a host (dlopen, fmi2Instantiate, set up, initialize, step, terminate,
free, dlclose, as Simulink, Dymola or fmusim do), compiled here from fmpy's FMI 2.0 headers;
ecos' command-line host runs an SSP of the three FMUs. The bounded stress run is
bench/stress_lifecycles.py's, with fewer processes.
"""

import csv
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from flexrobot.cosim import native
from conftest import require
from flexrobot import cli
from flexrobot.contract import BUILTINS as FMU_UNITS, unit_class

pytestmark = pytest.mark.slow  # native hosts in fresh processes
ROOT = Path(__file__).parents[1]
PAPER = ROOT / "scenarios" / "paper-ilrci.toml"
H = 1e-3
HINT = "set FLEXROBOT_PYTHON to the python3 of an environment with numpy, scipy and numba"
PAPER_STATE = {"q_0": 1.9, "q_1": 0.7, "q_2": 0.5}  # section 4; every other input 0


def _bench():
    spec = importlib.util.spec_from_file_location("stress_lifecycles", ROOT / "bench" / "stress_lifecycles.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


stress = _bench()


@pytest.fixture(scope="module")
def host(tmp_path_factory):
    require("gcc")
    return stress.compile_c_host(tmp_path_factory.mktemp("host") / "c_host")


@pytest.fixture(scope="module")
def fmus(fmu_dir, tmp_path_factory):
    """model identifier -> (unzipped folder, GUID), shared by the tests' host processes."""
    return stress.extract_fmus(fmu_dir, tmp_path_factory.mktemp("unzipped"))


def _vr(folder, names):
    refs = {v.name: v.valueReference for v in read_model_description(str(folder)).modelVariables}
    return [refs[n] for n in names]


def line(fmus, mid, steps, inputs, outputs, uri="-", folder=None):
    """A plan line of tests/c_host.c."""
    folder = folder or fmus[mid][0]
    sets = ",".join(f"{vr}={v!r}" for vr, v in zip(_vr(folder, inputs), inputs.values())) or "-"
    return f"{mid} {folder} {fmus[mid][1]} {uri} {steps} {sets} {','.join(map(str, _vr(folder, outputs))) or '-'}"


def run(host, lines, env=None, cmd=None):
    """The C host (or cmd) over the plan lines, with an empty environment unless env says
    otherwise: (process, result lines split into words)."""
    proc = subprocess.run(cmd or [str(host)], input="".join(f"{ln}\n" for ln in lines), env=env or {},
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, f"host exited with {proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    assert proc.stdout.endswith("done\n"), proc.stdout
    return proc, [ln.split()[1:] for ln in proc.stdout.splitlines() if ln.startswith("result ")]


def in_process(mid, steps, inputs, outputs):
    """What the FMU computes, from the same unit in this process (the FMU's adapter calls in order)."""
    unit = unit_class(mid)(**inputs)
    unit.time = 0.0
    unit.initialize(0.0)
    for k in range(steps):
        unit.do_step(k * H, H)
    return [float(unit[n]) for n in outputs]


def test_five_lifecycles_of_each_fmu_in_one_process(host, fmus):
    cases = {"FlexibleSpaceRobot": (100, {"tau_0": 1.0}, ["q_0", "dq_0"]),
             "SlowRLC": (1, PAPER_STATE, ["tau_0", "tau_ns1", "tau_ns2"]),
             "FastLQR": (1, {"tau_ns1": 2.0, "tau_ns2": 1.0}, ["tau_m1", "tau_m2", "tau_nf1", "tau_nf2"])}
    proc, results = run(host, [line(fmus, mid, *case) for _ in range(5) for mid, case in cases.items()])
    assert [r[:2] for r in results] == [[mid, "ok"] for mid in cases] * 5
    assert not re.search(r"^log \S+ [2-4] ", proc.stdout, re.M), proc.stdout  # no discard, error, fatal
    values = {mid: [[float(v) for v in r[2:]] for r in results if r[0] == mid] for mid in cases}
    for mid, case in cases.items():
        assert all(v == values[mid][0] for v in values[mid])  # five lifecycles, one answer
        np.testing.assert_allclose(values[mid][0], in_process(mid, *case), rtol=0, atol=1e-12)
    q_0, dq_0 = values["FlexibleSpaceRobot"][0]
    assert q_0 - 1.9 > 1e-4 and dq_0 > 1e-3  # 1 N.m on the base for 0.1 s turns it forward
    assert values["SlowRLC"][0][0] == pytest.approx(-140.1, abs=0.05)  # tau_0 at the paper's initial state
    # eq. 13 with no joint deflection (sigma = 0): tau_m = (1 + K_c)(tau_ns + tau_nf), K_c = 104, 88
    tau_m1, tau_m2, tau_nf1, tau_nf2 = values["FastLQR"][0]
    assert (tau_m1, tau_m2) == pytest.approx((105 * (2.0 + tau_nf1), 89 * (1.0 + tau_nf2)), rel=1e-14)


def test_wrong_resource_location_gives_null_and_a_reason(host, fmus):
    bad = "file:///nonexistent/resources"
    proc, results = run(host, [line(fmus, mid, 10, {}, [], uri=bad) for mid in FMU_UNITS]
                        + [line(fmus, "SlowRLC", 1, PAPER_STATE, ["tau_0"])])
    assert [r[:2] for r in results] == [[mid, "null"] for mid in FMU_UNITS] + [["SlowRLC", "ok"]]
    for mid in FMU_UNITS:
        assert (f"log {mid} 3 fmuResourceLocation {bad} is not this FMU's resources folder "
                "(no slavemodule.txt naming the slave module)") in proc.stdout


@pytest.fixture
def moved(fmus, tmp_path):
    """A copy of SlowRLC as on a machine without the environment it was built with."""
    folder = Path(shutil.copytree(fmus["SlowRLC"][0], tmp_path / "SlowRLC"))
    record = folder / "resources" / "flexrobot-native" / "python.txt"
    record.write_text(re.sub(r"(?m)^executable=.*$", "executable=/nonexistent/venv/bin/python3", record.read_text()))
    return folder


def test_missing_environment_gives_null_and_a_reason(host, fmus, moved):
    proc, results = run(host, [line(fmus, "SlowRLC", 1, PAPER_STATE, ["tau_0"], folder=moved)])
    assert results == [["SlowRLC", "null"]]
    assert ("log SlowRLC 3 cannot start Python: the Python this FMU was built with "
            f"(/nonexistent/venv/bin/python3) is missing; {HINT}\n") in proc.stdout


def test_flexrobot_python_pointing_nowhere_gives_null_and_a_reason(host, fmus):
    proc, results = run(host, [line(fmus, "SlowRLC", 1, PAPER_STATE, ["tau_0"])],
                        env={"FLEXROBOT_PYTHON": "/nonexistent/bin/python3"})
    assert results == [["SlowRLC", "null"]]
    assert ("log SlowRLC 3 FLEXROBOT_PYTHON=/nonexistent/bin/python3: cannot run it "
            "(No such file or directory)\n") in proc.stdout


def test_flexrobot_python_runs_a_moved_fmu(host, fmus, moved):
    proc, results = run(host, [line(fmus, "SlowRLC", 1, PAPER_STATE, ["tau_0"], folder=moved)],
                        env={"FLEXROBOT_PYTHON": sys.executable})
    assert [r[:2] for r in results] == [["SlowRLC", "ok"]]
    assert float(results[0][2]) == pytest.approx(-140.1, abs=0.05)


def test_environment_without_the_packages_gives_null_and_a_reason(host, fmus, tmp_path):
    bare = tmp_path / "bare"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(bare)], check=True)
    python = bare / "bin" / "python"
    proc, results = run(host, [line(fmus, "SlowRLC", 1, PAPER_STATE, ["tau_0"])], env={"FLEXROBOT_PYTHON": str(python)})
    assert results == [["SlowRLC", "null"]]
    assert re.search(r"""ModuleNotFoundError\("No module named '(numpy|scipy|numba)'"\)""", proc.stdout), proc.stdout
    assert (f"log SlowRLC 3 the FMU runs on Python {python} (FLEXROBOT_PYTHON={python}): "
            f"if a module is missing there, {HINT}\n") in proc.stdout


@pytest.fixture
def foreign(fmus, tmp_path):
    """A copy of SlowRLC whose entry script names another build's code hash: its instances log,
    as they are made, that they refuse to run beside this code (fmus/adapter.py)."""
    folder = Path(shutil.copytree(fmus["SlowRLC"][0], tmp_path / "SlowRLC"))
    script = folder / "resources" / "flexrobot_fmu_SlowRLC.py"
    script.write_text(re.sub(r'CODE_HASH = "[0-9a-f]+"', f'CODE_HASH = "{"0" * 64}"', script.read_text()))
    return folder


@pytest.mark.parametrize("via", ["c_host", "fmpy"])
def test_instance_freed_right_after_instantiation_logs_what_it_queued(host, fmus, foreign, via):
    # pythonfmu alone sends the queued message through the instance's deleted logger: a segfault
    cmd = [sys.executable, stress.__file__, "--fmpy-host"] if via == "fmpy" else None
    proc, results = run(host, [line(fmus, "SlowRLC", -1, {}, [], folder=foreign)] * 2,
                        env=dict(os.environ) if via == "fmpy" else None, cmd=cmd)
    assert results == [["SlowRLC", "freed"]] * 2
    assert len(re.findall(r"^log SlowRLC 3 the flexrobot code imported in this process \(.*\) differs from the "
                          r"code bundled in this FMU \(hash 000000000000, found [0-9a-f]{12}\)", proc.stdout, re.M)) == 2


def test_stress_lifecycles_across_fresh_processes_exit_normally(host, fmus):
    counts = stress.stress(fmus, host, processes=2, lifecycles=9)
    assert counts == {
        "fmpy": {"lifecycles": 18, "processes": 2, "abnormal": 0, "wrong": 0},
        "c_host": {"lifecycles": 18, "processes": 2, "abnormal": 0, "wrong": 0},
        "c_host, FLEXROBOT_PYTHON=/nonexistent": {"lifecycles": 6, "processes": 2, "abnormal": 0, "wrong": 0}}


def _ecos():
    require("gcc")
    require("ecos")
    import ecospy

    return Path(ecospy.__file__).parent / "binaries" / "ecos"


def test_ecos_native_host_runs_the_ssp(fmu_dir, tmp_path):
    from flexrobot.cosim.run import run_scenario

    ecos = tmp_path / "ecos"
    shutil.copy(_ecos(), ecos)  # pip installs it without the executable bit
    os.chmod(ecos, 0o755)
    ssp = tmp_path / "paper.ssp"
    subprocess.run([sys.executable, "-m", "flexrobot.cli", "export", str(PAPER), "--ssp", str(ssp),
                    "--set", "experiment.stop_time=0.1", "--fmu-dir", str(fmu_dir)], check=True, capture_output=True)
    proc = subprocess.run([str(ecos), "simulate", "--path", str(ssp), "--stepSize", "0.001", "--stopTime", "0.1",
                           "--parameterSet", "default"], env={}, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    with open(tmp_path / "paper.csv") as f:
        rows = list(csv.DictReader(f, skipinitialspace=True))
    names = ["plant.q_0", "plant.delta_11", "slow.tau_0", "fast.tau_m1"]
    theirs = np.array([[float(r["time"])] + [float(r[n.replace(".", "::") + "[REAL]"]) for n in names] for r in rows])
    # ecos is Jacobi with simultaneous initialization: our master computes the same (docs/other-tools.md)
    run_scenario(ssp, {"experiment.algorithm": "jacobi", "output.interval": H, "output.variables": names},
                 out_dir=tmp_path / "ours", fmu_dir=fmu_dir, plots=False)
    with open(tmp_path / "ours" / "results.csv") as f:
        ours = np.array([[float(r[n]) for n in ["time"] + names] for r in csv.DictReader(f)])
    assert ours.shape == (101, 1 + len(names))
    assert theirs.shape == (100, 1 + len(names))  # ecos writes t_0 .. t_99: the values before each step
    np.testing.assert_allclose(theirs, ours[:100], rtol=0, atol=5e-7)  # ecos writes "%f"
    assert theirs[0, 3] == pytest.approx(-140.1, abs=0.05)


def test_without_a_c_compiler_the_build_makes_plain_fmus_and_says_so_once(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(native.shutil, "which", lambda name: None)
    monkeypatch.delenv("CC", raising=False)
    assert cli.main(["build", "--out", str(tmp_path)]) == 0
    assert [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning")] == [
        "warning: no C compiler (gcc or cc, or $CC) found: the FMUs run in Python hosts only (fmpy, "
        "libcosimpy, ecospy) and keep pythonfmu 0.7.0's crashes (docs/other-tools.md)"]
    import pythonfmu

    shipped = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so").read_bytes()
    for mid in FMU_UNITS:
        with zipfile.ZipFile(tmp_path / f"{mid}.fmu") as z:
            assert z.read(f"binaries/linux64/{mid}.so") == shipped
            assert not [n for n in z.namelist() if "pythonfmu.so" in n or "flexrobot-native" in n]
