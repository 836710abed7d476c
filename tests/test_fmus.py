"""The three FMUs as black boxes: model descriptions, validation, fresh-process runs, state,
robustness, other hosts, and the closed loop against the direct engine."""

import subprocess
import sys
import zipfile

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from flexrobot.cli import main
from flexrobot.cosim.paper import closed_loop
from conftest import WORKER, require
from flexrobot.contract import BUILTINS, declaration
from flexrobot.fmus.adapter import FAILED_VARIABLE

pytestmark = pytest.mark.slow  # FMUs in fresh processes and other hosts
MIDS = list(BUILTINS)


@pytest.mark.parametrize("mid", MIDS)
def test_model_description_validates_and_matches_declaration(fmu_dir, mid):
    path = str(fmu_dir / f"{mid}.fmu")
    assert validate_fmu(path) == []
    md = read_model_description(path, validate=True)
    assert md.coSimulation.modelIdentifier == mid
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    declared = {v.name: v for v in declaration(mid)}
    assert [v.name for v in md.modelVariables] == [*declared, FAILED_VARIABLE]
    failed = md.modelVariables[-1]
    assert (failed.causality, failed.type, failed.valueReference) == ("local", "Boolean", len(declared))
    units = {u.name for u in md.unitDefinitions}
    for v in md.modelVariables[:-1]:
        d = declared[v.name]
        assert (v.causality, v.description) == (d.causality, d.description)
        assert (v.unit or "") == (d.unit if d.type == "Real" else "")
        if d.unit and d.type == "Real":
            assert d.unit in units
        if d.causality != "output":
            assert v.start is not None
    outputs = {u.variable.name: u for u in md.outputs}
    for name, u in outputs.items():
        fed = {dep.name for dep in u.dependencies}
        expected = {n for n, d in declared.items() if d.causality == "input"} if declared[name].depends_on_inputs else set()
        assert fed == expected
    assert float(md.defaultExperiment.stepSize) == 1e-3


def test_fmus_bundle_identical_code_under_the_flexrobot_namespace(fmu_dir):
    contents = {}
    for mid in MIDS:
        with zipfile.ZipFile(fmu_dir / f"{mid}.fmu") as z:
            contents[mid] = {n: z.read(n) for n in z.namelist() if n.startswith("resources/flexrobot/")}
            scripts = [n for n in z.namelist() if n.startswith("resources/") and n.endswith(".py") and n.count("/") == 1]
            assert scripts == [f"resources/flexrobot_fmu_{mid}.py"]
    first = contents[MIDS[0]]
    assert any(n.endswith("plant/model.py") for n in first)
    assert all(c == first for c in contents.values())
    assert not any(n.startswith("resources/plant") for n in first)


def test_closed_loop_through_fmus_equals_direct_engine(run_worker):
    out = run_worker("closed_loop")
    assert "flexrobot_fmu_" in out["bundled_from"]  # the FMUs ran their own copy
    for algorithm, key in (("gauss-seidel", "gs"), ("jacobi", "jacobi")):
        fmu = out[key]
        assert fmu["completed"], fmu["reason"]
        direct = closed_loop(0.3, 1e-3, fast={"Rf": 1000.0}, record=fmu["columns"], algorithm=algorithm)
        a, b = np.array(fmu["data"]), direct.array()
        assert a.shape == b.shape == (301, len(fmu["columns"]))
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-12)
        assert np.ptp(a[:, 0]) > 1e-3  # the loop moved


FMPY_PROBE = pytest.mark.xdist_group("fmpy probe")  # its tests share one fresh process (run_worker)


@FMPY_PROBE
@pytest.mark.parametrize("mid", ["FlexibleSpaceRobot", "SlowRLC"])
def test_state_save_step_restore_step_is_bitwise(run_worker, mid):
    s = run_worker("fmpy")[f"state_{mid}"]
    assert s["moved"]
    assert s["again"] == s["first"]
    assert s["serial"] == s["first"]


@FMPY_PROBE
@pytest.mark.parametrize("case", ["nan_input", "bad_parameter", "percent_in_message", "diverging",
                                  "slow_bad_gain", "fast_inf_input"])
def test_failures_discard_and_instance_stays_usable(run_worker, case):
    r = run_worker("fmpy")[case]
    refused = {"bad_parameter": "k_b = -500.0 must be a finite positive number",
               "percent_in_message": "integrator = '100% fast' is not a valid Enumeration value (one of rk6, dopri5, rk4)",
               "slow_bad_gain": "K_0 = (200.0, -1.0, 20.0) must not be negative"}
    if case in refused:  # refused at initialization: fmi2Error, with the reason in the log
        assert r["status"] == "init error" and r["step"] is None
        # the log callback gets printf formats: a % of the text comes as %%
        assert any(refused[case] in m.replace("%%", "%") for m in r["log"]), r["log"]
    else:
        assert r["status"] == "discard"
    assert r["terminated"]
    if case == "diverging":
        assert r["step"] > 0  # it ran until the state overflowed


def test_refused_value_is_reported_by_fmpy_simulate_and_libcosim(run_worker, fmu_dir, tmp_path):
    require("libcosim")
    out = run_worker("refused")
    assert out["fmpy"]["raised"] == "FMICallException" and "fmi2ExitInitializationMode" in out["fmpy"]["message"]
    assert any("k_b = -500.0 must be a finite positive number" in m for m in out["fmpy"]["log"])
    proc = subprocess.run([sys.executable, str(WORKER), "refused_libcosim", str(fmu_dir), str(tmp_path / "x.json")],
                          capture_output=True, text=True, timeout=300)
    assert not (tmp_path / "x.json").exists()  # libcosim did not step it
    assert "Model error: initialization failed" in proc.stderr and "k_b = -500.0 must be a finite positive number" in proc.stderr


def test_loader_makes_the_step_calls_as_pythonfmu_does(run_worker):
    """The native loader copies the values of setReal and getReal itself where the slave keeps
    them, or calls the slave, and calls its do_step: statuses, values (bitwise) and log messages
    are pythonfmu's, around the hot path too (initialization, outputs computed when read, mixed
    and unknown value references, a Discard, fmi2LastSuccessfulTime, reset)."""
    out = run_worker("step_calls")
    if not out["loader"]:
        pytest.skip("the FMUs were built without the native loader (no C compiler)")
    ours, plain = out["ours"], out["pythonfmu"]
    assert [c[0] for c in ours] == [c[0] for c in plain]
    for mine, theirs in zip(ours, plain):
        assert mine == theirs, (mine, theirs)
    by_name = {c[0]: c for c in ours}
    assert by_name["setReal unknown"][3] == ["set of unknown value reference 9999 refused"]
    assert by_name["getReal unknown"][3] == ["get of unknown value reference 9999 refused"]
    assert by_name["doStep nan"][1] == 2  # fmi2Discard
    assert any("tau_m1 = nan is not finite" in m for m in by_name["doStep nan"][3])
    assert by_name["lastSuccessfulTime after discard"][2] == pytest.approx(5e-3)
    steps = [c for c in ours if c[0] == "lastSuccessfulTime"]
    assert [round(c[2] * 1e3) for c in steps] == [1, 2, 3, 4, 5, 1, 2, 3]
    assert len({tuple(c[2]) for c in ours if c[0] == "getReal"}) == 8  # the plant moved
    assert len({tuple(c[2]) for c in ours if c[0] == "getReal state"}) == 8


@FMPY_PROBE
def test_two_instances_of_one_fmu_do_not_interfere(run_worker):
    twins = run_worker("fmpy")["twins"]
    assert twins["together"] == twins["alone"]
    assert twins["together"][0] != twins["together"][1]


def test_fmus_load_and_step_in_libcosim(run_worker):
    require("libcosim")
    out = run_worker("libcosim")
    for mid in MIDS:
        assert out[mid]["ok"]
    assert out["FlexibleSpaceRobot"]["value"] == pytest.approx(1.9, abs=1e-9)  # at rest, no input
    assert abs(out["SlowRLC"]["value"]) > 1.0  # tracking error drives tau_0


def test_fmus_load_and_step_in_ecos(run_worker):
    require("ecos")
    out = run_worker("ecos")
    for mid in MIDS:
        assert out[mid]["time"] == pytest.approx(0.1)
    assert out["FlexibleSpaceRobot"]["value"] == pytest.approx(1.9, abs=1e-9)
    assert abs(out["SlowRLC"]["value"]) > 1.0


def test_cli_build_and_check(tmp_path, capsys):
    """`flexrobot build` in a process of its own; `flexrobot check` in this one (cli.main, the
    command's entry point), where the FMUs reuse the compiled kernels: a fresh process would
    compile them again (the FMUs in fresh processes are the probes' tests above)."""
    cli = [sys.executable, "-m", "flexrobot.cli"]
    proc = subprocess.run(cli + ["build", "--out", str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    for mid in MIDS:
        code = main(["check", str(tmp_path / f"{mid}.fmu")])
        out = capsys.readouterr().out
        assert code == 0, out
        assert "all checks passed" in out and "FAIL" not in out
    bad = tmp_path / "broken.fmu"
    bad.write_text("not a zip")
    proc = subprocess.run(cli + ["check", str(bad)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stdout == ""
    assert proc.stderr == f"error: {bad}: not a valid FMU (File is not a zip file)\n"
