"""Scenario files: every shipped scenario passes its own checks; both engines agree; bad input
gets a clear message naming the file, the key and the reason."""

import json
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from flexrobot.robot import run_scenario
from flexrobot.cosim.scenario import ScenarioError, read_toml
from flexrobot.robot import load_scenario

SCENARIOS = sorted((Path(__file__).parents[1] / "scenarios").glob("*.toml"))
PAPER = next(p for p in SCENARIOS if p.stem == "paper-ilrci")
CLI = [sys.executable, "-m", "flexrobot.cli"]


@pytest.mark.slow
@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_shipped_scenario_passes_its_checks_through_the_fmus(path, fmu_dir, tmp_path):
    """The whole run, as long as the scenario says (its checks look at its last seconds); the
    figures, which cost more than the run, for the paper's scenario only (tests/test_plots.py
    draws every figure)."""
    plots = path == PAPER
    summary = run_scenario(path, out_dir=tmp_path, fmu_dir=fmu_dir, plots=plots)
    failed = [c for c in summary["checks"] if not c["passed"]]
    assert summary["checks"], "every shipped scenario encodes what it shows"
    assert summary["passed"], failed or summary["stop_reason"]
    written = json.loads((tmp_path / "summary.json").read_text())
    assert written["scenario"] == path.stem == summary["scenario"]
    assert (tmp_path / "results.csv").stat().st_size > 1000
    assert any(f.endswith(".png") for f in written["files"]) == plots


def test_engines_agree_and_results_have_the_design_format(fmu_dir, tmp_path):
    short = {"experiment.stop_time": 0.5}
    a = run_scenario(PAPER, short, out_dir=tmp_path / "fmpy", fmu_dir=fmu_dir, plots=False)
    b = run_scenario(PAPER, short, out_dir=tmp_path / "direct", engine="direct", plots=False)
    ra = np.loadtxt(tmp_path / "fmpy" / "results.csv", delimiter=",", skiprows=1)
    rb = np.loadtxt(tmp_path / "direct" / "results.csv", delimiter=",", skiprows=1)
    assert ra.shape == rb.shape == (51, ra.shape[1])
    np.testing.assert_allclose(ra, rb, rtol=0, atol=1e-12)
    header = (tmp_path / "fmpy" / "results.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "time" and "plant.q_0" in header and "slow.tau_0" in header and "fast.tau_m1" in header
    for key in ("scenario", "completed", "stop_reason", "t_end", "wall_time_s", "metrics"):
        assert key in a
    m = a["metrics"]
    assert len(m["final_error"]) == 3 and len(m["rms_error"]) == 3
    assert len(m["peak_tau_oj"]) == 3 and len(m["peak_tau_m"]) == 2
    assert set(m["peak_deformation"]) == {"q_b", "sigma_1", "sigma_2", "delta_11", "delta_12", "delta_21", "delta_22"}
    assert a["metrics"]["final_error"] == pytest.approx(b["metrics"]["final_error"], abs=1e-12)
    assert a["coupling"]["order"] == ["slow", "fast", "plant"]


def test_overrides_equal_the_ablation_file():
    short = {"experiment.stop_time": 1.0}
    by_override = run_scenario(PAPER, {**short, "slow.enable_rc": False}, engine="direct")
    ablation = run_scenario(PAPER.with_name("ablation-no-rc.toml"), short, engine="direct")
    assert by_override["metrics"] == ablation["metrics"]
    assert run_scenario(PAPER, short, engine="direct")["metrics"] != ablation["metrics"]



@pytest.mark.slow
def test_diverging_run_keeps_its_results(tmp_path):
    summary = run_scenario(PAPER.with_name("paper-ilrci-10ms.toml"), out_dir=tmp_path, engine="direct")
    assert not summary["completed"] and summary["passed"]
    assert summary["failed_component"] in ("plant", "slow", "fast")
    assert "t = " in summary["stop_reason"]
    rows = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)
    assert 3 < len(rows) < 100 and np.all(np.isfinite(rows))


def _write(tmp_path, text, name="bad.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


BASE = PAPER.read_text()


@pytest.mark.parametrize("edit,expected", [
    (lambda s: s.replace('name = "paper-ilrci"', 'name = "x"\ncolour = "red"'), r"colour: unknown key"),
    (lambda s: s.replace('to = "plant.*"', 'to = "plnt.*"'), r"connections\[2\].to: unknown component 'plnt' \(did you mean 'plant'\?\)"),
    (lambda s: s + '\n[[connections]]\nfrom = "plant.q_00"\nto = "slow.q_0"\n', r"plant has no output 'q_00' \(did you mean 'q_0'"),
    (lambda s: s + '\n[[connections]]\nfrom = "slow.tau_0"\nto = "fast.tau_m1"\n', r"fast.tau_m1 is an output, not an input \(an output cannot be connected to an output\)"),
    (lambda s: s + '\n[[connections]]\nfrom = "plant.q_0"\nto = "fast.enable_fast"\n', r"fast.enable_fast is a parameter, not an input$"),
    (lambda s: s + '\n[[connections]]\nfrom = "plant.q_1"\nto = "slow.q_0"\n', r"input slow.q_0 is fed twice \(also by plant.q_0\)"),
    (lambda s: s.replace("step_size = 0.001", "step_size = 0.0007"), r"experiment.step_size: 0.0007 does not divide the interval"),
    (lambda s: s.replace("interval = 0.01", "interval = 0.0105"), r"output.interval: 0.0105 is not a multiple"),
    (lambda s: s.replace('fmu = "FastLQR"', 'fmu = "missing/FastLQR.fmu"'), r"components.fast.fmu: .*no such FMU file"),
    (lambda s: s.replace('fmu = "FastLQR"', 'fmu = "FastLQRR"'), r"neither a built-in FMU .* \(did you mean 'FastLQR'\?\)"),
    (lambda s: s.replace("Rf = 100.0", "Rff = 100.0"), r"components.fast.parameters.Rff: FastLQR has no variable 'Rff' \(did you mean 'Rf'"),
    (lambda s: s.replace("Rf = 100.0", 'Rf = "big"'), r"components.fast.parameters.Rf: 'big' is not a valid Real value"),
    (lambda s: s + '\n[[events]]\ntime = 1.0\nvariable = "plant.tau_0"\nvalue = 1.0\n', r"events\[0\].variable: plant.tau_0 is connected \(from slow.tau_0\)"),
    (lambda s: s + '\n[[checks]]\nvariable = "plant.q_0"\nstat = "median"\nmax = 1.0\n', r"checks\[\d+\]"),
    (lambda s: s + '\n[[events]]\ntime = 1.0\nvariable = "fast.Rf"\nvalue = 1.0\n', r"events\[0\].variable: fast.Rf is a fixed parameter; events set inputs and tunable parameters"),
])
def test_bad_scenario_names_file_key_and_reason(tmp_path, edit, expected):
    path = _write(tmp_path, edit(BASE))
    with pytest.raises(ScenarioError, match=expected) as info:
        load_scenario(path)
    assert str(path) in str(info.value)


def test_invalid_fmu_file_and_every_problem_collected(tmp_path):
    broken = _write(tmp_path, "not a zip", "broken.fmu")
    text = BASE.replace('fmu = "FastLQR"', f'fmu = "{broken.name}"').replace("step_size = 0.001", "step_size = 0.0007")
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, text))
    problems = info.value.problems
    assert any("not a valid FMU" in p for p in problems)
    assert any("does not divide" in p for p in problems)


def test_schema_wiring_output_and_override_mistakes_come_in_one_pass(tmp_path):
    """Every problem of a file and of its overrides in one ScenarioError: a mistyped key (with
    the nearest allowed one, standing for the required key it misses), a wrong type, a
    connection from a missing output, an unknown recorded variable, a refused value, and each
    mistaken override named as the --set that made it."""
    text = (BASE.replace("stop_time = 20.0", "stop_tme = 20.0").replace("Rf = 100.0", "Rf = [1, 2]")
            + '\n[[connections]]\nfrom = "plant.q_x"\nto = "slow.q_0"\n')
    text = text.replace("interval = 0.01", 'interval = 0.01\nvariables = ["slow.tau_9", "plant.q_0"]')
    with pytest.raises(ScenarioError) as info:
        load_scenario(_write(tmp_path, text), {"experiment.algorithm": "gauss", "slow.Qs_ddelta": -1.0,
                                               "slow.R_f": "abc"})
    problems = info.value.problems
    expected = ["experiment.stop_tme: unknown key (did you mean 'stop_time'?)",
                "--set experiment.algorithm=gauss: 'gauss' is not one of gauss-seidel, jacobi",
                "components.fast.parameters.Rf: [1, 2] is not of type 'number', 'boolean', 'string'",
                "--set slow.Qs_ddelta=-1.0: -1.0 is below the minimum 0 declared for Qs_ddelta",
                "--set slow.R_f=abc: SlowRLC has no variable 'R_f'"]
    assert all(e in problems for e in expected), problems
    assert any(p.startswith("connections[") and "plant has no output 'q_x'" in p for p in problems), problems
    assert any(p.startswith("output.variables[0]: slow has no variable 'tau_9'") for p in problems), problems
    assert not any("required" in p for p in problems), problems  # the mistyped key stands for it


def test_a_mistyped_override_key_is_named_as_the_set_that_made_it():
    with pytest.raises(ScenarioError) as info:
        load_scenario(PAPER, {"experiment.stop_tim": 3.0})
    assert info.value.problems == ["--set experiment.stop_tim=3.0: unknown key (did you mean 'stop_time'?)"]


def test_malformed_toml_is_one_error_line_without_traceback(tmp_path):
    path = _write(tmp_path, "name = \n[experiment")
    proc = subprocess.run(CLI + ["run", str(path)], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.startswith(f"error: {path}: not valid TOML")
    assert "Traceback" not in proc.stderr and len(proc.stderr.strip().splitlines()) == 1



@pytest.mark.slow
def test_cli_run_explain_and_exit_codes(tmp_path):
    proc = subprocess.run(CLI + ["run", str(PAPER), "--explain", "--engine", "direct"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0
    assert "evaluation order: slow -> fast -> plant" in proc.stdout
    assert "plant.q_0 -> slow.q_0: delay 0 step(s)" in proc.stdout
    # a check that fails makes the run exit 1, with the results written
    out = tmp_path / "r"
    proc = subprocess.run(CLI + ["run", str(PAPER), "--engine", "direct", "--quiet", "--out", str(out),
                                 "--set", "experiment.stop_time=1", "--set", "slow.K0_0=400"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "FAIL    eq. 49: |tau_0|" in proc.stdout and (out / "results.csv").is_file()
    assert "SKIPPED tracks q_d: axis 0: the run ends at t = 1 s" in proc.stdout
    proc = subprocess.run(CLI + ["run", str(PAPER), "--set", "fast.Rf"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and proc.stderr.startswith("error: --set 'fast.Rf': expected KEY=VALUE")


def test_scenario_toml_round_trip_keeps_the_design_skeleton():
    data = read_toml(PAPER)
    assert set(data) >= {"name", "description", "experiment", "components", "connections", "output"}
    assert {c["fmu"] for c in data["components"].values()} == {"FlexibleSpaceRobot", "SlowRLC", "FastLQR"}
    sc = load_scenario(PAPER)
    assert len(sc.connections) == 40 and sc.record_every == 10 and sc.n_steps == 20000


def test_real_time_paces_the_steps_with_the_wall_clock_and_reports_the_lag():
    start = time.perf_counter()
    summary = run_scenario(PAPER, {"experiment.stop_time": 1.5, "experiment.real_time": 1.0}, engine="direct")
    wall = time.perf_counter() - start
    assert summary["completed"] and wall >= 1.4
    paced = summary["real_time"]
    assert paced["factor"] == 1.0 and 0 <= paced["late_steps"] <= summary["steps"] and paced["max_lag_s"] >= 0
    fast = run_scenario(PAPER, {"experiment.stop_time": 0.2}, engine="direct")
    assert "real_time" not in fast  # absent: as fast as possible, nothing to report
