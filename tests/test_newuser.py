"""What a new user meets first: results folders that do not overwrite each other, checks that do
not apply reported as skipped, strict JSON, shipped scenarios by name from any directory, and
errors that name the file, the key and the reason before anything runs."""

import json
import subprocess
import sys

import pytest

from flexrobot.cli.main import first_sentence
from flexrobot.contract import units
from flexrobot.cosim import ScenarioError, shipped_scenarios
from flexrobot.cosim.scenario import read_toml
from flexrobot.robot import run_scenario

CLI = [sys.executable, "-m", "flexrobot.cli"]
SHORT = ["--engine", "direct", "--quiet", "--set", "experiment.stop_time=0.05"]


def flexrobot(*args, cwd=None, timeout=300):
    return subprocess.run(CLI + list(args), capture_output=True, text=True, timeout=timeout, cwd=cwd)


def _strict(text):
    def refuse(constant):
        raise ValueError(f"{constant} is not JSON")
    return json.loads(text, parse_constant=refuse)



@pytest.mark.slow
def test_runs_with_other_overrides_or_engine_do_not_overwrite_each_other(tmp_path):
    a = flexrobot("run", "paper-ilrci", *SHORT, cwd=tmp_path)
    assert a.returncode == 0, a.stdout + a.stderr
    first = tmp_path / "results" / "paper-ilrci--experiment.stop_time=0.05--direct"
    assert f"results in {first.relative_to(tmp_path)}/" in a.stdout
    before = (first / "results.csv").read_bytes()
    b = flexrobot("run", "paper-ilrci", *SHORT, "--set", "slow.enable_rc=false", cwd=tmp_path)
    assert b.returncode == 0, b.stdout + b.stderr
    second = tmp_path / "results" / "paper-ilrci--experiment.stop_time=0.05,slow.enable_rc=false--direct"
    assert (second / "results.csv").is_file()
    assert (first / "results.csv").read_bytes() == before



@pytest.mark.slow
def test_shipped_scenario_by_name_from_any_directory_with_strict_json_and_skipped_checks(tmp_path):
    proc = flexrobot("run", "paper-ilrci", *SHORT, "--out", "r", cwd=tmp_path)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    summary = _strict((tmp_path / "r" / "summary.json").read_text())
    skipped = [c for c in summary["checks"] if c["status"] == "skipped"]
    assert skipped and all(c["passed"] is None and "the run ends at t = 0.05 s" in c["detail"] for c in skipped)
    assert summary["passed"] is True
    proc = flexrobot("run", "paper-ilrci", *SHORT, "--no-checks", "--out", "n", cwd=tmp_path)
    assert proc.returncode == 0 and _strict((tmp_path / "n" / "summary.json").read_text())["checks"] == []


def test_library_runs_a_shipped_scenario_by_name_and_writes_strict_json(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    data = read_toml(shipped_scenarios()["paper-ilrci"])
    # a window between two recorded samples has no value: NaN in memory, null in the file
    data["checks"] = [{"name": "empty window", "variable": "plant.q_0", "stat": "max", "window": [0.011, 0.019], "max": 1.0}]
    out = tmp_path / "r"
    summary = run_scenario(data, {"experiment.stop_time": 0.05}, engine="direct", out_dir=out, plots=False)
    assert summary["completed"] and summary["scenario"] == "paper-ilrci"
    assert summary["checks"][0]["status"] == "fail" and summary["checks"][0]["value"] != summary["checks"][0]["value"]
    written = _strict((out / "summary.json").read_text())
    assert written["checks"][0]["value"] is None and written["checks"][0]["status"] == "fail"


def test_scenarios_lists_every_shipped_scenario_with_the_whole_first_sentence_of_its_description():
    proc = flexrobot("scenarios")
    assert proc.returncode == 0
    entries = [line.split(maxsplit=1) for line in proc.stdout.strip().splitlines() if not line.startswith(" ")]
    assert [e[0] for e in entries] == list(shipped_scenarios())
    text = " ".join(proc.stdout.split())
    for name, path in shipped_scenarios().items():
        first = first_sentence(read_toml(path)["description"])
        assert first.endswith((".", "!", "?")) and f"{name} {first}" in text, name
    assert "(K_c = 0 in eq. 13 and in the fast design)." in text  # 'eq. 13' ends no sentence


def test_unwritable_results_folder_fails_before_the_run(tmp_path):
    proc = flexrobot("run", "periodic", "--out", "/proc/flexrobot-results", "--quiet")
    assert proc.returncode == 2 and proc.stdout == ""  # nothing ran: no run's line
    assert proc.stderr.startswith("error: ") and "results folder /proc/flexrobot-results: cannot write there" in proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("setting,expected", [
    ("slow.Qs_ddelta=-1", "--set slow.Qs_ddelta=-1: -1 is below the minimum 0 declared for Qs_ddelta"),
    ("plant.integrator=euler", "--set plant.integrator=euler: 'euler' is not a valid Enumeration value (one of rk6 (1), dopri5 (2), rk4 (3))"),
    ("slow.enable_rc=0", "--set slow.enable_rc=0: 0 is not a valid Boolean value (true or false)"),
    ("plant.m_0=0", "--set plant.m_0=0: "),
    ("plnt.m_0=1", "--set plnt.m_0=1: 'plnt' is neither a component nor a section of the scenario (did you mean 'plant'?)"),
    ("experiment.stop_time=1e300", "--set experiment.stop_time=1e+300: [0, 1e+300] s at step_size 0.001 s is 1e+303 steps"),
])
def test_a_refused_value_is_one_error_line_naming_file_key_and_reason_before_the_run(setting, expected):
    proc = flexrobot("run", "paper-ilrci", "--set", setting, "--quiet", timeout=60)
    assert proc.returncode == 2, proc.stdout + proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and "paper-ilrci.toml: " in lines[0]
    assert expected in lines[0]
    assert proc.stdout == ""


def test_plant_mass_zero_is_refused_by_the_unit_before_the_run():
    with pytest.raises(ScenarioError, match=r"paper-ilrci.toml: --set plant.m_0=0.0: FlexibleSpaceRobot refuses the value: m_0 = 0.0 must be a finite positive number"):
        run_scenario("paper-ilrci", {"plant.m_0": 0.0})
    data = read_toml(shipped_scenarios()["paper-ilrci"])
    data["components"]["slow"]["parameters"]["nominal_J_0"] = 0.0
    with pytest.raises(ScenarioError, match=r"<scenario>: components.slow.parameters.nominal_J_0: SlowRLC refuses the value: nominal_J_0 = 0.0 must be"):
        run_scenario(data)


def test_check_of_something_that_is_not_an_fmu_is_a_user_error(tmp_path):
    bogus = tmp_path / "notes.fmu"
    bogus.write_text("not a zip")
    proc = flexrobot("check", str(bogus))
    assert proc.returncode == 2 and proc.stderr.startswith(f"error: {bogus}: not a valid FMU")
    proc = flexrobot("check", str(tmp_path))
    assert proc.returncode == 2 and proc.stderr == f"error: {tmp_path}: a folder, not an FMU: give the path of an .fmu file\n"


@pytest.mark.parametrize("command,done", [("run", "0 the run completed and the scenario's checks passed; 1 a check failed"),
                                          ("build", "0 the FMUs were built; 1 the build failed"),
                                          ("check", "0 every check passed; 1 a check failed"),
                                          ("sweep", "0 every run was made and the sweep's checks passed")])
def test_each_subcommands_help_states_its_own_exit_codes(command, done):
    proc = flexrobot(command, "--help")
    text = " ".join(proc.stdout.split())
    assert proc.returncode == 0 and f"exit codes: {done}" in text and "2 a mistake in the input" in text
    assert command == "run" or "scenario's checks" not in text



@pytest.mark.slow
def test_first_run_says_that_it_builds_the_fmus(tmp_path):
    proc = flexrobot("run", "paper-ilrci", "--quiet", "--set", "experiment.stop_time=0.01", "--out", str(tmp_path / "r"),
                     "--fmu-dir", str(tmp_path / "fmus"))
    assert proc.returncode == 0, proc.stderr
    assert f"building the FMUs in {tmp_path / 'fmus'}" in proc.stderr
    assert f"built {len(units())} FMUs in " in proc.stderr
