"""The FMI 3.0 FMUs (``flexrobot build --fmi 3``, pythonfmu3): model descriptions against the
declarations, the master on FMI 3.0 Co-Simulation alone and beside FMI 2.0, state round trips,
the plant as Model Exchange under fmpy's CVode, refused values, and a native host
(tests/c_host3.c) and ecos."""

import csv
import ctypes
import json
import re
import shutil
import subprocess
import sys
import tomllib
import zipfile
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pythonfmu3", reason="the FMI 3.0 build needs pythonfmu3 (pip install pythonfmu3==0.3.4)")

from fmpy import extract, read_model_description, simulate_fmu  # noqa: E402
from fmpy import fmi3  # noqa: E402
from fmpy.fmi3 import FMU3Model, FMU3Slave  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from conftest import BLAS_ENV, hint, require  # noqa: E402
from flexrobot import cli, plant  # noqa: E402
from flexrobot.contract import declaration, unit_class, units  # noqa: E402
from flexrobot.fmus.adapter import FAILED_VARIABLE  # noqa: E402

ROOT = Path(__file__).parents[1]
MIDS = list(units())
H = 1e-3
TYPES = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String",
         "Enumeration": "Enumeration"}
DEFORMED = {"q_b_start": 0.01, "delta_11_start": 0.01, "delta_21_start": -0.005, "q_m1_start": 0.75,
            "dq_1_start": 0.1}


@pytest.fixture(scope="session")
def fmu3_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("fmus3")
    assert cli.main(["build", "--fmi", "3", "--out", str(out)]) == 0
    return out


def _path(fmu3_dir, mid):
    return str(fmu3_dir / f"{mid}.fmu")


@pytest.mark.parametrize("mid", MIDS)
def test_fmi3_build_matches_the_declaration_and_validates(fmu3_dir, mid):
    path = _path(fmu3_dir, mid)
    assert validate_fmu(path) == []
    md = read_model_description(path, validate=True)
    assert md.fmiVersion == "3.0"
    assert md.coSimulation.modelIdentifier == mid
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    declared = declaration(mid)
    by_vr = {v.valueReference: v for v in md.modelVariables}
    units = {u.name for u in md.unitDefinitions}
    for vr, d in enumerate(declared):  # the FMI 2.0 value references, names and attributes
        v = by_vr[vr]
        assert (v.name, v.causality, v.description, v.type) == (d.name, d.causality, d.description, TYPES[d.type])
        assert (v.unit or "") == (d.unit if d.type == "Real" else "")
        assert d.type != "Real" or not d.unit or d.unit in units
        if d.causality != "output":
            start = {"Boolean": lambda s: s == "true"}.get(d.type, float)(v.start) if d.type != "Enumeration" else int(v.start)
            assert start == d.info().start
        for bound in ("min", "max"):
            assert (None if getattr(v, bound) is None else float(getattr(v, bound))) == getattr(d, bound)
        if d.items:
            assert [(i.name, int(i.value)) for i in v.declaredType.items] == list(d.info().items)
    extra = {v.name: v for v in md.modelVariables if v.valueReference >= len(declared)}
    assert (extra[FAILED_VARIABLE].type, extra[FAILED_VARIABLE].valueReference) == ("Boolean", len(declared))
    assert extra["time"].causality == "independent"
    deps = {u.variable.name: {d.name for d in u.dependencies} for u in md.outputs}
    inputs = {d.name for d in declared if d.causality == "input"}
    assert {d.name: deps[d.name] for d in declared if d.causality == "output"} == {
        d.name: inputs if d.depends_on_inputs else set() for d in declared if d.causality == "output"}
    assert float(md.defaultExperiment.stepSize) == H
    if mid != "FlexibleSpaceRobot":
        assert md.modelExchange is None and md.numberOfContinuousStates == 0
        return
    # the plant: Model Exchange over the 20 states in the state vector's order, two arrays
    assert md.modelExchange.modelIdentifier == mid and md.numberOfContinuousStates == 20
    states = [d.variable.derivative.name for d in md.derivatives]
    assert states == list(plant.STATE_NAMES)
    assert [d.variable.name for d in md.derivatives] == list(plant.VELOCITIES) + [f"der({v})" for v in plant.VELOCITIES]
    assert [extra[f"der({v})"].unit for v in ("dq_b", "dq_0")] == ["m/s2", "rad/s2"]
    assert {n: [int(d.start) for d in extra[n].dimensions] for n in ("q", "dq")} == {"q": [10], "dq": [10]}


def _fmi3_scenario(raw, fmu3_dir, instances):
    """The scenario with the named instances on the FMI 3.0 files."""
    return {**raw, "components": {k: {**v, "fmu": _path(fmu3_dir, v["fmu"])} if k in instances else v
                                  for k, v in raw["components"].items()}}


@pytest.fixture(scope="module")
def paper():
    raw = tomllib.loads((ROOT / "scenarios" / "paper-ilrci.toml").read_text())
    raw["experiment"]["stop_time"] = 2.0
    return raw


def _same(metrics, reference) -> bool:
    """The same metrics, bit for bit, but eq. 49's bound, which a run reports for the built-in
    SlowRLC only (not for an FMU file)."""
    bound = ("tau_oj_bound", "tau_oj_within_bound")
    assert set(metrics) | set(bound) == set(reference)
    return json.dumps(metrics) == json.dumps({k: v for k, v in reference.items() if k in metrics})


def test_paper_ilrci_on_the_fmi3_fmus_ends_where_fmi2_does(paper, fmu_dir, fmu3_dir):
    from flexrobot.robot import run_scenario

    fmi2 = run_scenario(paper, fmu_dir=fmu_dir, plots=False, checks=False)
    fmi3 = run_scenario(_fmi3_scenario(paper, fmu3_dir, ("plant", "slow", "fast")), plots=False, checks=False)
    assert fmi2["completed"] and fmi3["completed"]
    np.testing.assert_allclose(fmi3["metrics"]["final_error"], fmi2["metrics"]["final_error"], rtol=0, atol=1e-9)
    assert _same(fmi3["metrics"], fmi2["metrics"])  # measured: the same numbers, bit for bit
    assert max(np.abs(fmi2["metrics"]["final_error"])) > 1e-3  # a closed loop that is still moving


@pytest.mark.parametrize("experiment", [{"stop_time": 0.2}, {"stop_time": 0.05, "iterations": 5, "tolerance": 1e-12}],
                         ids=["gauss-seidel", "iterated"])
def test_fmi2_and_fmi3_fmus_in_one_scenario(paper, fmu_dir, fmu3_dir, experiment):
    """The plant and the fast controller on FMI 3.0, the slow one on FMI 2.0: the same run as all
    on FMI 2.0; iterated, each step is repeated from the saved FMU states (FMU3Component's
    get_state and set_state)."""
    from flexrobot.robot import run_scenario

    short = {**paper, "experiment": {**paper["experiment"], **experiment}}
    fmi2 = run_scenario(short, fmu_dir=fmu_dir, plots=False, checks=False)
    mixed = run_scenario(_fmi3_scenario(short, fmu3_dir, ("plant", "fast")), fmu_dir=fmu_dir, plots=False, checks=False)
    assert mixed["completed"] and _same(mixed["metrics"], fmi2["metrics"])
    if "iterations" in experiment:
        assert mixed["coupling"]["iterations"] == fmi2["coupling"]["iterations"]
        assert mixed["coupling"]["iterations"]["mean"] == 5  # each step made 5 times


def _slave(fmu3_dir, mid, name, kind=FMU3Slave):
    path = _path(fmu3_dir, mid)
    md = read_model_description(path)
    fmu = kind(guid=md.guid, unzipDirectory=str(extract(path)), modelIdentifier=mid, instanceName=name)
    fmu.instantiate()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


@pytest.mark.parametrize("mid", MIDS)
def test_fmi3_state_save_step_restore_step_is_bitwise(fmu3_dir, mid):
    probe = {"FlexibleSpaceRobot": ({"delta_11_start": 0.01, "q_m1_start": 0.75}, ["tau_m1"],
                                    ["q_1", "delta_11", "dq_m1", "E_total"]),
             "SlowRLC": ({"qd_amplitude_1": 0.2, "period": 2.0}, ["q_1", "dq_1"], ["tau_0", "tau_ns1", "u_rc_1", "qh_1"]),
             "FastLQR": ({"input_delay": 1}, ["q_m1", "tau_ns1"], ["tau_m1", "tau_nf1"])}
    starts, ins, outs = probe[mid]
    fmu, vr = _slave(fmu3_dir, mid, "state")
    for n, v in starts.items():
        (fmu.setInt32 if isinstance(v, int) else fmu.setFloat64)([vr[n]], [v])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()

    def run(k0, n):
        out = []
        for k in range(k0, k0 + n):
            fmu.setFloat64([vr[i] for i in ins], [0.3 * np.sin(0.05 * k)] * len(ins))
            fmu.doStep(k * H, H)
            out.append(fmu.getFloat64([vr[o] for o in outs]))
        return out

    run(0, 50)
    state = fmu.getFMUState()
    blob = fmu.serializeFMUState(state)
    first = run(50, 50)
    fmu.setFMUState(state)
    again = run(50, 50)
    fmu.setFMUState(fmu.deserializeFMUState(blob))
    serial = run(50, 50)
    fmu.freeFMUState(state)
    fmu.terminate()
    fmu.freeInstance()
    assert first[0] != first[-1]
    assert again == first and serial == first


def test_model_exchange_derivatives_are_the_plants_right_hand_side(fmu3_dir):
    fmu, vr = _slave(fmu3_dir, "FlexibleSpaceRobot", "rhs", FMU3Model)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = plant.INITIAL_STATE + rng.normal(0, 0.01, 20)
        u = rng.normal(0, 2.0, 3)
        fmu.setFloat64([vr[n] for n in plant.INPUT_NAMES], u.tolist())
        fmu.setContinuousStates((ctypes.c_double * 20)(*x), 20)
        dx = (ctypes.c_double * 20)()
        fmu.getContinuousStateDerivatives(dx, 20)
        assert list(dx) == plant.state_derivative(0.0, x, u).tolist()  # the same kernel: bitwise
        assert fmu.getFloat64([vr["der(dq_0)"], vr["q_0"]]) == [dx[11], x[1]]
        assert fmu.getFloat64([vr["q"]], 10) == x[:10].tolist()  # the array of the coordinates
    # a host without arrays reading q as one value gets NaN (and a warning), and the FMU goes on
    assert np.isnan(fmu.getFloat64([vr["q"]])[0])
    assert fmu.getBoolean([vr["fmu_failed"]]) == [False]
    fmu.terminate()
    fmu.freeInstance()


def test_the_start_time_and_the_flags_pythonfmu3_leaves_unset(fmu3_dir):
    """The start time of fmi3EnterInitializationMode reaches the unit (pythonfmu3 drops it); the
    out-flags of fmi3DoStep and fmi3UpdateDiscreteStates come back set (pythonfmu3 leaves some)."""
    fmu, vr = _slave(fmu3_dir, "SlowRLC", "start")
    fmu.setFloat64([vr["qd_amplitude_1"]], [0.2])
    fmu.enterInitializationMode(startTime=2.5)
    fmu.exitInitializationMode()
    qd_1, t = fmu.getFloat64([vr["qd_1"], vr["time"]])
    assert t == 2.5 and qd_1 == pytest.approx(0.8 + 0.2 * np.sin(2 * np.pi * 2.5 / 10.0), abs=1e-15)
    flags = [fmi3.fmi3Boolean(True) for _ in range(5)]
    last = fmi3.fmi3Float64(-1.0)
    status = fmu.dll.fmi3DoStep(fmu.component, 2.5, H, fmi3.fmi3True, *[ctypes.byref(f) for f in flags[:3]],
                                ctypes.byref(last))
    assert (status, [f.value for f in flags[:3]], last.value) == (0, [False] * 3, 2.5 + H)
    fmu.terminate()
    fmu.freeInstance()
    fmu, vr = _slave(fmu3_dir, "FlexibleSpaceRobot", "events", FMU3Model)
    fmu.enterInitializationMode()
    next_time = fmi3.fmi3Float64(-1.0)
    status = fmu.dll.fmi3UpdateDiscreteStates(fmu.component, *[ctypes.byref(f) for f in flags], ctypes.byref(next_time))
    assert (status, [f.value for f in flags]) == (0, [False] * 5)
    fmu.exitInitializationMode()
    fmu.terminate()
    fmu.freeInstance()


@pytest.mark.parametrize("torques", [None, (0.5, 2.0, -1.0)], ids=["free", "torques"])
def test_model_exchange_under_cvode_follows_the_cosimulation_plant(fmu3_dir, torques):
    """From a deformed start, 1 s: CVode on the Model Exchange interface against the FMU's own
    Co-Simulation (rk6, 1 ms); without torques the energy stays constant (docs/plant.md)."""
    names = ["q_0", "q_1", "q_2", "delta_11", "q_m1", "E_total"]
    inputs = None
    if torques:
        inputs = np.array([(0.0, *torques), (1.0, *torques)],
                          dtype=[("time", float)] + [(n, float) for n in plant.INPUT_NAMES])
    common = dict(stop_time=1.0, start_values=DEFORMED, output=names, input=inputs)
    path = _path(fmu3_dir, "FlexibleSpaceRobot")
    me = simulate_fmu(path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-12,
                      output_interval=0.01, **common)
    cs = simulate_fmu(path, fmi_type="CoSimulation", step_size=H, output_interval=0.01, **common)
    assert me["time"][-1] == cs["time"][-1] == 1.0
    error = max(abs(me[n][-1] - cs[n][-1]) for n in names[:3])
    assert error < 1e-5  # measured (bench/bench_fmi3.py): 1.3e-10 rad without torques
    assert abs(me["delta_11"][-1] - cs["delta_11"][-1]) < 1e-6
    assert np.ptp(me["delta_11"]) > 1e-3  # it vibrates
    if torques is None:
        drift = np.abs(me["E_total"] - me["E_total"][0]).max() / me["E_total"][0]
        assert drift < 1e-7  # measured 7.0e-9 (CVode's BDF damps a little)
    else:
        assert abs(me["q_0"][-1] - cs["q_0"][0]) > 1e-3  # the torques moved it


def test_refused_values_nonfinite_inputs_and_pythonfmu3_limits(fmu3_dir, tmp_path):
    dest = tmp_path / "out.json"
    proc = subprocess.run([sys.executable, str(Path(__file__).with_name("fmi3_worker.py")), str(fmu3_dir), str(dest)],
                          capture_output=True, text=True, timeout=600)
    # also: the process exited normally (pythonfmu3 alone corrupts the heap at exit: bench/bench_fmi3.py)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    out = json.loads(dest.read_text())
    # the slave's pythonfmu (it derives from the FMI 2.0 slave) is the FMU's own copy
    assert any(out["pythonfmu"].startswith(r) for r in out["resources"]), out["pythonfmu"]
    # a refused parameter ends initialization with fmi3Error; its reason reaches a host that
    # instantiated with logging off
    assert out["refused"]["exit"] == "error"
    assert [3, "initialization failed: flexrobot.contract.errors.ParameterError: k_b = -500.0 must be a "
               "finite positive number"] in out["refused"]["log"]
    # a NaN input: fmi3Discard with its reason, and every later step refused; terminate is fine
    nan = out["nan"]
    assert (nan["step"], nan["again"], nan["terminate"]) == ("discard", "discard", "ok")
    assert any(m == [3, "step at t = 0 s failed: flexrobot.contract.errors.StepError: input q_1 = nan is not finite"]
               for m in nan["log"]), nan["log"]
    # Model Exchange: derivatives at a non-finite input are a Discard (not sticky), a wrong count an error
    me = out["me"]
    assert (me["inf"], me["finite"], me["short"]) == ("discard", "ok", "error")
    assert [2, "derivatives at t = 0 s not computed: input tau_m2 = inf is not finite"] in me["log"]
    assert me["ddq_m2"] == pytest.approx(2.0 / 0.1)  # tau_m2 / J_m2 at the undeformed start
    assert [3, "fmi3GetContinuousStates: 19 values asked, the FMU has 20 continuous states"] in me["log"]
    # pythonfmu3's abort (unsupported function) and crash (call after a Fatal) are answered
    limits = out["limits"]
    assert (limits["unsupported"], limits["fatal"], limits["after"], limits["terminate"]) == (3, "fatal", "error", "error")
    assert [3, "fmi3GetFloat32 is not supported by this FMU"] in limits["log"]
    assert [3, "fmi3DoStep refused: the FMU had a fatal error (see the messages before)"] in limits["log"]


def test_without_a_c_compiler_the_fmi3_build_makes_plain_fmus_and_says_so_once(tmp_path, monkeypatch, capsys):
    import pythonfmu3

    from flexrobot.cosim import native

    monkeypatch.setattr(native.shutil, "which", lambda name: None)
    monkeypatch.delenv("CC", raising=False)
    assert cli.main(["build", "--fmi", "3", "--out", str(tmp_path)]) == 0
    assert [ln for ln in capsys.readouterr().err.splitlines() if ln.startswith("warning")] == [
        "warning: no C compiler (gcc or cc, or $CC) found: the FMI 3.0 FMUs run in Python hosts only "
        "(fmpy, ecospy) and keep pythonfmu3 0.3.4's crashes (docs/other-tools.md)"]
    shipped = (Path(pythonfmu3.__file__).parent / "resources" / "binaries" / "x86_64-linux"
               / "libpythonfmu-export.so").read_bytes()
    for mid in MIDS:
        with zipfile.ZipFile(tmp_path / f"{mid}.fmu") as z:
            assert z.read(f"binaries/x86_64-linux/{mid}.so") == shipped
            assert not [n for n in z.namelist() if "pythonfmu3.so" in n or "flexrobot-native" in n]


# ---- native hosts ------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def host3(tmp_path_factory):
    from flexrobot.cosim.native import fmi_headers

    require("gcc")
    dest = tmp_path_factory.mktemp("host3") / "c_host3"
    subprocess.run(["gcc", "-O1", "-Wall", "-I", str(fmi_headers()), str(Path(__file__).with_name("c_host3.c")),
                    "-o", str(dest), "-ldl"], check=True, capture_output=True, text=True)
    return dest


@pytest.fixture(scope="module")
def unzipped3(fmu3_dir, tmp_path_factory):
    """model identifier -> (unzipped folder, token, name -> value reference): one folder for the
    module's host processes, so that the plant's kernels are compiled once there."""
    dest = tmp_path_factory.mktemp("unzipped3")
    out = {}
    for mid in MIDS:
        folder = Path(extract(_path(fmu3_dir, mid), str(dest / mid)))
        md = read_model_description(str(folder))
        out[mid] = (folder, md.guid, {v.name: v.valueReference for v in md.modelVariables})
    return out


def _line(unzipped, kind, mid, steps, sets, gets, location="-", folder=None):
    path, token, vr = unzipped[mid]
    s = ",".join(f"{vr[n]}={v!r}" for n, v in sets.items()) or "-"
    return f"{kind} {mid} {folder or path} {token} {location} {steps} {s} {','.join(str(vr[n]) for n in gets) or '-'}"


def _host(host3, lines, env=None):
    proc = subprocess.run([str(host3)], input="".join(f"{ln}\n" for ln in lines), env=env or BLAS_ENV,
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0 and proc.stdout.endswith("done\n"), f"{proc.returncode}:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout, [ln.split()[1:] for ln in proc.stdout.splitlines() if ln.startswith("result ")]


def _in_process(mid, steps, inputs, outputs):
    unit = unit_class(mid)(**inputs)
    unit.initialize(0.0)
    for k in range(steps):
        unit.do_step(k * H, H)
    return [float(unit[n]) for n in outputs]


def test_native_c_host_runs_the_fmi3_fmus(host3, unzipped3):
    """An empty environment (no PATH, no LD_PRELOAD; OpenBLAS's settings alone): five Co-Simulation lifecycles of each
    FMU, the plant as Model Exchange, a wrong resource folder, NULL instances, a NaN input."""
    cases = {"FlexibleSpaceRobot": (100, {"tau_0": 1.0}, ["q_0", "dq_0"]),
             "SlowRLC": (1, {"q_0": 1.9, "q_1": 0.7, "q_2": 0.5}, ["tau_0", "tau_ns1", "tau_ns2"]),
             "FastLQR": (1, {"tau_ns1": 2.0, "tau_ns2": 1.0}, ["tau_m1", "tau_m2", "tau_nf1", "tau_nf2"])}
    lines = [_line(unzipped3, "cs", mid, *case) for _ in range(5) for mid, case in cases.items()]
    lines += [_line(unzipped3, "me", "FlexibleSpaceRobot", 10, {"tau_m1": 1.0}, ["q_m1", "dq_m1"]),
              _line(unzipped3, "cs", "SlowRLC", 1, {}, [], location="/nonexistent/resources/"),
              f"null FlexibleSpaceRobot {unzipped3['FlexibleSpaceRobot'][0]}",
              _line(unzipped3, "cs", "FlexibleSpaceRobot", 10, {"tau_m2": float("nan")}, ["q_0"])]
    stdout, results = _host(host3, lines)
    assert [r[:2] for r in results[:15]] == [[mid, "ok"] for mid in cases] * 5
    values = {mid: [[float(v) for v in r[2:]] for r in results[:15] if r[0] == mid] for mid in cases}
    for mid, case in cases.items():
        assert all(v == values[mid][0] for v in values[mid])  # five lifecycles, one answer
        np.testing.assert_allclose(values[mid][0], _in_process(mid, *case), rtol=0, atol=1e-12)
    # Model Exchange: the states and the derivatives of the plant's right-hand side, then Euler
    states = [float(v) for v in re.search(r"^states (.*)$", stdout, re.M).group(1).split()]
    derivatives = [float(v) for v in re.search(r"^derivatives (.*)$", stdout, re.M).group(1).split()]
    assert states == plant.INITIAL_STATE.tolist()
    assert derivatives == plant.state_derivative(0.0, plant.INITIAL_STATE, [0.0, 1.0, 0.0]).tolist()
    assert results[15][:2] == ["FlexibleSpaceRobot", "ok"] and float(results[15][3]) == pytest.approx(10 * 1e-6 * 10.0)
    assert results[16] == ["SlowRLC", "null"]
    assert ("log 3 fmuResourceLocation /nonexistent/resources/ is not this FMU's resources folder "
            "(no slavemodule.txt naming the slave module)") in stdout
    assert results[17] == ["FlexibleSpaceRobot", "null-calls"] + ["3"] * 9
    assert results[18][:2] == ["FlexibleSpaceRobot", "discard@0"]
    assert "log 3 step at t = 0 s failed: flexrobot.contract.errors.StepError: input tau_m2 = nan is not finite" in stdout


def test_native_host_without_the_environment_gets_null_and_a_reason(host3, unzipped3, tmp_path):
    folder = Path(shutil.copytree(unzipped3["SlowRLC"][0], tmp_path / "SlowRLC"))
    record = folder / "resources" / "flexrobot-native" / "python.txt"
    record.write_text(re.sub(r"(?m)^executable=.*$", "executable=/nonexistent/venv/bin/python3", record.read_text()))
    stdout, results = _host(host3, [_line(unzipped3, "cs", "SlowRLC", 1, {}, ["tau_0"], folder=folder)])
    assert results == [["SlowRLC", "null"]]
    assert ("log 3 cannot start Python: the Python this FMU was built with (/nonexistent/venv/bin/python3) is "
            f"missing; {hint(folder)}") in stdout


def test_native_host_with_a_module_missing_gets_null_and_a_reason(host3, unzipped3, tmp_path):
    """pythonfmu3 alone segfaults when the slave module does not import (a module missing from
    the Python it runs on)."""
    folder = Path(shutil.copytree(unzipped3["SlowRLC"][0], tmp_path / "SlowRLC"))
    script = folder / "resources" / "flexrobot_fmu3_SlowRLC.py"
    script.write_text("import flexrobot_test_missing_module\n" + script.read_text())
    stdout, results = _host(host3, [_line(unzipped3, "cs", "SlowRLC", 1, {}, ["tau_0"], folder=folder)] * 2)
    assert results == [["SlowRLC", "null"]] * 2
    assert re.search(r"^log 3 cannot import the FMU's module flexrobot_fmu3_SlowRLC: ModuleNotFoundError: No module "
                     rf"named 'flexrobot_test_missing_module'; the FMU runs on Python .+: {re.escape(hint(folder))}$",
                     stdout, re.M), stdout


NAMES = ["plant.q_0", "plant.delta_11", "slow.tau_0", "fast.tau_m1"]


@pytest.fixture(scope="module")
def ssp3(fmu3_dir, tmp_path_factory):
    """paper-ilrci over 0.1 s on the FMI 3.0 FMUs as an SSP (prepared for a Jacobi master), and
    our master's run of it under Jacobi: (SSP path, our values at t = 0, 1, ... 100 ms)."""
    require("ecos")
    from flexrobot.robot import run_scenario

    folder = tmp_path_factory.mktemp("ssp3")
    text = (ROOT / "scenarios" / "paper-ilrci.toml").read_text()
    for mid in MIDS:
        text = text.replace(f'fmu = "{mid}"', f'fmu = "{_path(fmu3_dir, mid)}"')
    (folder / "paper3.toml").write_text(text)
    ssp = folder / "paper3.ssp"
    assert cli.main(["export", str(folder / "paper3.toml"), "--ssp", str(ssp), "--set", "experiment.stop_time=0.1"]) == 0
    run_scenario(ssp, {"experiment.algorithm": "jacobi", "output.interval": H, "output.variables": NAMES},
                 out_dir=folder / "ours", plots=False)
    with open(folder / "ours" / "results.csv") as f:
        ours = np.array([[float(r[n]) for n in NAMES] for r in csv.DictReader(f)])
    assert ours.shape == (101, len(NAMES)) and np.ptp(ours[:, 1]) > 1e-5
    return ssp, ours


def test_ecospy_runs_the_fmi3_ssp_as_our_jacobi_master(ssp3):
    ssp, ours = ssp3
    script = f"""
import flexrobot.plant, flexrobot.controllers
from ecospy import EcosSimulation
sim = EcosSimulation(step_size=1e-3, ssp_path={str(ssp)!r})
sim.init(parameter_set="default")
for _ in range(100):
    sim.step(1)
    print("values", *[repr(sim.get_real(n.replace(".", "::"))) for n in {NAMES!r}])
sim.terminate()
"""
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    theirs = np.array([[float(v) for v in ln.split()[1:]] for ln in proc.stdout.splitlines() if ln.startswith("values")])
    np.testing.assert_array_equal(theirs, ours[1:])  # after each step: the same numbers
