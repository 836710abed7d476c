"""The FMUs in native (non-Python) hosts started with an empty environment: no virtual
environment on PATH, no LD_PRELOAD, no PYTHONPATH. The FMUs find libpython and the Python
environment they were built with by themselves (cosim/native). The hosts that compare numbers
with this process get its OpenBLAS settings (conftest.BLAS_ENV), so that both design the
controllers with the same BLAS kernels.

tests/c_host.c is such a host (dlopen, fmi2Instantiate, set up, initialize, step, terminate,
free, dlclose, as Simulink, Dymola or fmusim do), compiled here from fmpy's FMI 2.0 headers;
tests/c_careless_host.c one that calls on after a failed instantiation, as ecos does; ecos'
command-line host runs an SSP of the three FMUs. The bounded stress run is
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
from conftest import BLAS_ENV, hint, require, requirements
from flexrobot import cli
from flexrobot.contract import unit_class, units

pytestmark = pytest.mark.slow  # native hosts in fresh processes
ROOT = Path(__file__).parents[1]
PAPER = ROOT / "scenarios" / "paper-ilrci.toml"
H = 1e-3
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
    """The C host (or cmd) over the plan lines, with an environment of OpenBLAS's settings alone
    unless env says otherwise: (process, result lines split into words)."""
    proc = subprocess.run(cmd or [str(host)], input="".join(f"{ln}\n" for ln in lines), env=env or BLAS_ENV,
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
    assert not re.search(r"^log \S+ [1-4] ", proc.stdout, re.M), proc.stdout  # no warning, discard, error, fatal
    # the host turned logging on: the debug message of each instantiation says where the code is from
    assert len(re.findall(r"^log \S+ 0 flexrobot code imported from \S+/code-[0-9a-f]{16}/flexrobot$",
                          proc.stdout, re.M)) == 15, proc.stdout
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
    proc, results = run(host, [line(fmus, mid, 10, {}, [], uri=bad) for mid in units()]
                        + [line(fmus, "SlowRLC", 1, PAPER_STATE, ["tau_0"])])
    assert [r[:2] for r in results] == [[mid, "null"] for mid in units()] + [["SlowRLC", "ok"]]
    for mid in units():
        assert (f"log {mid} 3 fmuResourceLocation {bad} is not this FMU's resources folder "
                "(no slavemodule.txt naming the slave module)") in proc.stdout


def moved_copy(fmus, mid, dest):
    """A copy of an unzipped FMU as on a machine without the environment it was built with."""
    folder = Path(shutil.copytree(fmus[mid][0], dest / mid))
    record = folder / "resources" / "flexrobot-native" / "python.txt"
    record.write_text(re.sub(r"(?m)^executable=.*$", "executable=/nonexistent/venv/bin/python3", record.read_text()))
    return folder


@pytest.fixture
def moved(fmus, tmp_path):
    return moved_copy(fmus, "SlowRLC", tmp_path)


def test_missing_environment_gives_null_and_a_reason(host, fmus, moved):
    proc, results = run(host, [line(fmus, "SlowRLC", 1, PAPER_STATE, ["tau_0"], folder=moved)])
    assert results == [["SlowRLC", "null"]]
    assert ("log SlowRLC 3 cannot start Python: the Python this FMU was built with "
            f"(/nonexistent/venv/bin/python3) is missing; {hint(moved)}\n") in proc.stdout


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


@pytest.fixture(scope="module")
def bare(tmp_path_factory):
    """The python of a virtual environment without numpy, scipy or numba."""
    folder = tmp_path_factory.mktemp("bare") / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(folder)], check=True)
    return folder / "bin" / "python"


def test_environment_without_the_packages_gives_null_and_what_to_install(host, fmus, bare):
    folder = fmus["SlowRLC"][0]
    proc, results = run(host, [line(fmus, "SlowRLC", 1, PAPER_STATE, ["tau_0"])], env={"FLEXROBOT_PYTHON": str(bare)})
    assert results == [["SlowRLC", "null"]]
    needed = requirements(folder)
    assert {r.partition(">")[0] for r in needed} >= {"numpy", "scipy", "numba", "platformdirs"}
    # the module, the Python, the packages and versions, and the command that installs them
    quoted = " ".join(f"'{r}'" for r in needed)
    assert (f"""ModuleNotFoundError("No module named 'numpy' in {bare}, the Python that runs this FMU: it needs """
            f"""{', '.join(needed)} (resources/requirements.txt in the FMU); install them with: {bare} -m pip install """
            f"""{quoted}")""") in proc.stdout, proc.stdout
    assert (f"log SlowRLC 3 the FMU runs on Python {bare} (FLEXROBOT_PYTHON={bare}): "
            f"if a module is missing there, {hint(folder)}\n") in proc.stdout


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


STATUS_FUNCTIONS = [
    "SetDebugLogging", "SetupExperiment", "EnterInitializationMode", "ExitInitializationMode", "SetReal",
    "SetInteger", "SetBoolean", "SetString", "GetReal", "GetInteger", "GetBoolean", "GetString", "GetFMUstate",
    "SetFMUstate", "SerializedFMUstateSize", "SerializeFMUstate", "DeSerializeFMUstate", "FreeFMUstate",
    "GetDirectionalDerivative", "SetRealInputDerivatives", "GetRealOutputDerivatives", "DoStep", "CancelStep",
    "GetStatus", "GetRealStatus", "GetIntegerStatus", "GetBooleanStatus", "GetStringStatus", "Terminate", "Reset"]
# every fmi2 function of the FMI 2.0 Co-Simulation API: those answering a status, and the others
assert len(STATUS_FUNCTIONS) + len(["GetTypesPlatform", "GetVersion", "Instantiate", "FreeInstance"]) == 34


@pytest.fixture(scope="module")
def careless(tmp_path_factory):
    from flexrobot.cosim.native import fmi_headers

    require("gcc")
    dest = tmp_path_factory.mktemp("careless") / "c_careless_host"
    subprocess.run(["gcc", "-O1", "-Wall", "-I", str(fmi_headers()), str(ROOT / "tests" / "c_careless_host.c"),
                    "-o", str(dest), "-ldl"], check=True, capture_output=True, text=True)
    return dest


def careless_run(careless, fmus, mid, folder, env=None):
    """tests/c_careless_host.c on an unzipped FMU: its exit status, the log messages, and the
    status of each call by label ("null", "unknown", ...) and function."""
    binary = folder / "binaries" / "linux64" / f"{mid}.so"
    proc = subprocess.run([str(careless), str(binary), fmus[mid][1], f"file://{folder}/resources"],
                          env=env or {}, capture_output=True, text=True, timeout=600)
    calls = {}
    for label, function, status in re.findall(r"^(\S+) fmi2(\w+) (\S+)$", proc.stdout, re.M):
        calls.setdefault(label, []).append((function, status))
    return proc, re.findall(r"^log (\d) (.*)$", proc.stdout, re.M), calls


def every_function_says(status="3"):
    """What tests/c_careless_host.c's every_function prints when each call answers status."""
    return [(f, status) for f in STATUS_FUNCTIONS] + [("FreeInstance", "-")]


@pytest.mark.parametrize("mid", list(units()))
def test_a_host_that_ignores_a_failed_start_gets_fmi2Error_from_every_function(careless, fmus, tmp_path, mid):
    folder = moved_copy(fmus, mid, tmp_path)
    proc, logs, calls = careless_run(careless, fmus, mid, folder)
    assert proc.returncode == 0 and proc.stdout.endswith("done\n"), proc.stdout + proc.stderr
    assert proc.stdout.startswith("platform default version 2.0\n") and "\ninstantiate null\n" in proc.stdout
    # the reason reaches the host, which instantiated with loggingOn = false
    assert logs == [("3", "cannot start Python: the Python this FMU was built with (/nonexistent/venv/bin/python3) "
                          f"is missing; {hint(folder)}")]
    # on its NULL, and on a pointer it never made: fmi2Error from each, fmi2FreeInstance does nothing
    for label in ("null", "unknown"):
        assert calls[label] == every_function_says("3")


def test_a_host_that_ignores_a_failed_import_gets_fmi2Error_from_every_function(careless, fmus, bare):
    proc, logs, calls = careless_run(careless, fmus, "FastLQR", fmus["FastLQR"][0], env={"FLEXROBOT_PYTHON": str(bare)})
    assert proc.returncode == 0 and proc.stdout.endswith("done\n"), proc.stdout + proc.stderr
    assert "instantiate null" in proc.stdout
    assert [status for status, _ in logs] == ["4", "3"]  # pythonfmu's fatal error (the import), and the loader's
    assert "No module named 'numpy'" in proc.stdout
    for label in ("null", "unknown"):
        assert calls[label] == every_function_says("3")


def test_null_arguments_are_refused_and_a_freed_instance_is_unknown(careless, fmus):
    """On an instance that started: each NULL array or result pointer is fmi2Error with a logged
    reason (and the instance still runs); after fmi2FreeInstance every call is fmi2Error."""
    proc, logs, calls = careless_run(careless, fmus, "SlowRLC", fmus["SlowRLC"][0])
    assert proc.returncode == 0 and proc.stdout.endswith("done\n"), proc.stdout + proc.stderr
    refused = ["SetDebugLogging", "SetReal", "SetInteger", "SetBoolean", "SetString", "GetReal", "GetInteger",
               "GetBoolean", "GetString", "GetFMUstate", "SetFMUstate", "SerializedFMUstateSize",
               "SerializeFMUstate", "DeSerializeFMUstate", "FreeFMUstate", "GetStatus", "GetRealStatus",
               "GetIntegerStatus", "GetBooleanStatus", "GetStringStatus"]
    # the last: fmi2FreeFMUstate of a NULL state, which FMI 2.0 makes no error
    assert calls["null-argument"] == [(f, "3") for f in refused] + [("FreeFMUstate", "0")]
    assert logs == [("3", f"fmi2{f}: an argument that may not be NULL is NULL") for f in refused]
    assert calls["lifecycle"] == [(f, "0") for f in ("SetupExperiment", "EnterInitializationMode",
                                                     "ExitInitializationMode", "DoStep", "Terminate")]
    for label in ("freed", "unknown"):
        assert calls[label] == every_function_says("3")


def _ecos():
    require("gcc")
    require("ecos")
    import ecospy

    return Path(ecospy.__file__).parent / "binaries" / "ecos"


def test_ecos_native_host_runs_the_ssp(fmu_dir, tmp_path):
    from flexrobot.robot.run import run_scenario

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


def test_ecos_given_fmus_that_cannot_start_exits_normally_and_logs_why(fmu_dir, tmp_path):
    """ecos checks no status: on the NULL instances of FMUs that cannot start it runs to its stop
    time, writes zeros and exits 0 (it took the host down with SIGSEGV before the loader answered
    a NULL instance with fmi2Error); the reason is in its debug log."""
    ecos = tmp_path / "ecos"
    shutil.copy(_ecos(), ecos)
    os.chmod(ecos, 0o755)
    ssp = tmp_path / "paper.ssp"
    subprocess.run([sys.executable, "-m", "flexrobot.cli", "export", str(PAPER), "--ssp", str(ssp),
                    "--set", "experiment.stop_time=0.01", "--fmu-dir", str(fmu_dir)], check=True, capture_output=True)
    env = {"FLEXROBOT_PYTHON": "/nonexistent/bin/python3", **{k: os.environ[k] for k in ("LD_LIBRARY_PATH",) if k in os.environ}}
    proc = subprocess.run([str(ecos), "simulate", "--path", str(ssp), "--stepSize", "0.001", "--stopTime", "0.01",
                           "-l", "debug"], env=env, cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    for mid in units():
        assert re.search(rf"/{mid}\.fmu\] fmi2Error FLEXROBOT_PYTHON=/nonexistent/bin/python3: cannot run it "
                         r"\(No such file or directory\)", proc.stdout + proc.stderr), proc.stdout + proc.stderr


def test_without_a_c_compiler_the_build_makes_plain_fmus_and_says_so_once(tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(native.shutil, "which", lambda name: None)
    monkeypatch.delenv("CC", raising=False)
    assert cli.main(["build", "--out", str(tmp_path)]) == 0
    assert [line for line in capsys.readouterr().err.splitlines() if line.startswith("warning")] == [
        "warning: no C compiler (gcc or cc, or $CC) found: the FMUs run in Python hosts only (fmpy, "
        "libcosimpy, ecospy) and keep pythonfmu 0.7.0's crashes (docs/other-tools.md)"]
    import pythonfmu

    shipped = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64" / "libpythonfmu-export.so").read_bytes()
    for mid in units():
        with zipfile.ZipFile(tmp_path / f"{mid}.fmu") as z:
            assert z.read(f"binaries/linux64/{mid}.so") == shipped
            assert not [n for n in z.namelist() if "pythonfmu.so" in n or "flexrobot-native" in n]
