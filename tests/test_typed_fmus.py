"""Every type recorded, nothing lost: FMUs in C (tests/native_fmus/typed.c, built here with gcc)
with Integer, Boolean, String and Real outputs, a generator feeding a feed-through, run with the
scenario's default recording (every output of every instance); every value of results.csv
against what the two FMUs must give, and a failure while writing the results that keeps the
rest."""

import csv
from pathlib import Path

import pytest

from conftest import c_fmu, cs_model_description, require
from flexrobot.cosim.results import read_csv
from flexrobot.robot import run_scenario
from flexrobot.contract import ScenarioError

HERE = Path(__file__).parent
H, STEPS = 0.1, 40
LABELS = ("zero", "one, with a comma", 'two "quoted"')
#: model identifier -> (C macro, [(name, vr, type, causality, start)], the output dependencies)
MODELS = {
    "Generator": ("GENERATOR", [("count", 0, "Integer", "output", None), ("odd", 1, "Boolean", "output", None),
                                ("label", 2, "String", "output", None), ("wave", 3, "Real", "output", None)], ""),
    "Feedthrough": ("FEEDTHROUGH", [("i", 0, "Integer", "input", "0"), ("b", 1, "Boolean", "input", "false"),
                                    ("s", 2, "String", "input", ""), ("r", 3, "Real", "input", "0"),
                                    ("i_out", 4, "Integer", "output", None), ("b_out", 5, "Boolean", "output", None),
                                    ("s_out", 6, "String", "output", None), ("r_out", 7, "Real", "output", None)],
                    "1 2 3 4"),
}


def _model_description(identifier, variables, dependencies) -> str:
    rows = []
    for name, vr, type_, causality, start in variables:
        variability = "continuous" if type_ == "Real" else "discrete"
        element = f'<{type_} start="{start}"/>' if start is not None else f"<{type_}/>"
        rows.append(f'    <ScalarVariable name="{name}" valueReference="{vr}" causality="{causality}" '
                    f'variability="{variability}">{element}</ScalarVariable>')
    outputs = "\n".join(f'      <Unknown index="{i + 1}" dependencies="{dependencies}"/>'
                        for i, v in enumerate(variables) if v[3] == "output")
    return cs_model_description(identifier, f"{identifier}-0002", "\n".join(rows), outputs)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    require("gcc")
    out = tmp_path_factory.mktemp("typed_fmus")
    return {identifier: c_fmu(out, identifier, "typed.c", macro, _model_description(identifier, variables, deps))
            for identifier, (macro, variables, deps) in MODELS.items()}


def _scenario(fmus, tmp_path, algorithm) -> Path:
    path = tmp_path / "typed.toml"
    path.write_text(f"""name = "typed"
[experiment]
stop_time = {STEPS * H}
step_size = {H}
algorithm = "{algorithm}"
[components.gen]
fmu = "{fmus['Generator']}"
[components.ft]
fmu = "{fmus['Feedthrough']}"
[[connections]]
from = "gen.count"
to = "ft.i"
[[connections]]
from = "gen.odd"
to = "ft.b"
[[connections]]
from = "gen.label"
to = "ft.s"
[[connections]]
from = "gen.wave"
to = "ft.r"
""")
    return path


def expected_row(j: int) -> dict:
    """The values at t_j: the generator after j steps; the feed-through on the generator's
    outputs at the start of its last step (under either algorithm: the generator is a state
    component, stepped after the feed-through under Gauss-Seidel)."""
    k = max(j - 1, 0)
    return {"time": j * H, "gen.count": j, "gen.odd": j % 2, "gen.label": LABELS[j % 3], "gen.wave": 0.5 * j,
            "ft.i_out": k + 1, "ft.b_out": 1 - k % 2, "ft.s_out": LABELS[k % 3] + "!", "ft.r_out": 2 * 0.5 * k}


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_every_type_is_recorded_and_written_as_it_is(fmus, tmp_path, algorithm):
    summary = run_scenario(_scenario(fmus, tmp_path, algorithm), out_dir=tmp_path / "out")
    assert summary["completed"], summary["stop_reason"]
    assert "write_errors" not in summary and "results.csv" in summary["files"]
    with open(tmp_path / "out" / "results.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == STEPS + 1
    assert list(rows[0]) == ["time", "gen.count", "gen.odd", "gen.label", "gen.wave",
                             "ft.i_out", "ft.b_out", "ft.s_out", "ft.r_out"]
    for j, row in enumerate(rows):
        want = expected_row(j)
        assert row["gen.label"] == want["gen.label"] and row["ft.s_out"] == want["ft.s_out"], j
        for name in ("gen.count", "gen.odd", "ft.i_out", "ft.b_out"):
            assert row[name] == str(want[name]), (j, name)  # whole numbers, as they are
        for name in ("time", "gen.wave", "ft.r_out"):
            assert float(row[name]) == pytest.approx(want[name], abs=1e-12), (j, name)
    columns = read_csv(tmp_path / "out" / "results.csv")
    assert list(columns["ft.s_out"][:3]) == ["zero!", "zero!", "one, with a comma!"]
    assert columns["gen.count"].dtype == float and columns["gen.count"][-1] == STEPS


def test_a_check_of_a_string_is_refused_before_the_run(fmus, tmp_path):
    path = _scenario(fmus, tmp_path, "jacobi")
    path.write_text(path.read_text() + '[[checks]]\nvariable = "ft.s_out"\nstat = "max"\nmax = 1.0\n')
    with pytest.raises(ScenarioError, match=r"checks\[0\].variable: ft.s_out is a String; a check takes a statistic of a number"):
        run_scenario(path)


def test_a_file_that_cannot_be_written_is_reported_and_the_others_are_written(fmus, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr("flexrobot.visuals.report.write_report", broken)
    summary = run_scenario(_scenario(fmus, tmp_path, "jacobi"), out_dir=tmp_path / "out")
    assert summary["write_errors"] == ["report.html: OSError: disk full"]
    assert "report.html" not in summary["files"]
    assert (tmp_path / "out" / "results.csv").is_file() and (tmp_path / "out" / "summary.json").is_file()
