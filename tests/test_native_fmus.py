"""The master on FMUs written in C, as third-party FMUs are: no Python inside, no output
dependencies declared, and (unless a test says otherwise) no get/set of their state
(tests/native_fmus/mechanics.c, built here with gcc). Two point masses joined by a spring-damper: every part counts as direct feedthrough, so the
connection graph is one algebraic loop.

Each run is checked against the recurrence its algorithm defines, written out here from the
definitions (docs/master.md), and the Jacobi run against libcosim on the same FMUs."""

import json
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest

from conftest import c_fmu, cs_model_description, require
from flexrobot.contract import FlexrobotWarning
from flexrobot.cosim import ScenarioError, load_scenario
from flexrobot.robot import run_scenario

HERE = Path(__file__).parent
H, STEPS = 1e-3, 400
M_A, M_B, K, C, X0_B = 1.0, 2.0, 40.0, 0.3, 0.5

MODELS = {  # model identifier -> (C macro, [(name, vr, causality, variability, start)])
    "Mass1D": ("MASS", [("m", 0, "parameter", "fixed", 1.0), ("x0", 1, "parameter", "fixed", 0.0),
                        ("v0", 2, "parameter", "fixed", 0.0), ("F", 3, "input", "continuous", 0.0),
                        ("x", 4, "output", "continuous", None), ("v", 5, "output", "continuous", None),
                        ("no_set_prior", 6, "output", "discrete", None)]),
    "Spring1D": ("SPRING", [("k", 0, "parameter", "fixed", 1.0), ("c", 1, "parameter", "fixed", 0.0),
                            ("x_a", 2, "input", "continuous", 0.0), ("v_a", 3, "input", "continuous", 0.0),
                            ("x_b", 4, "input", "continuous", 0.0), ("v_b", 5, "input", "continuous", 0.0),
                            ("F_a", 6, "output", "continuous", None), ("F_b", 7, "output", "continuous", None)]),
}


def _model_description(identifier, variables, flags="") -> str:
    rows = "\n".join(
        f'    <ScalarVariable name="{n}" valueReference="{vr}" causality="{ca}" variability="{va}"'
        + (' initial="exact"' if ca == "parameter" else "") + ">"
        + (f'<Real start="{s}"/>' if s is not None else "<Real/>") + "</ScalarVariable>"
        for n, vr, ca, va, s in variables)
    outputs = "\n".join(f'      <Unknown index="{i + 1}"/>' for i, v in enumerate(variables) if v[2] == "output")
    return cs_model_description(identifier, f"{identifier}-0001", rows, outputs, flags)


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """{model identifier: path of its .fmu}, compiled from tests/native_fmus/mechanics.c."""
    require("gcc")
    out = tmp_path_factory.mktemp("native_fmus")
    return {identifier: c_fmu(out, identifier, "mechanics.c", macro, _model_description(identifier, variables))
            for identifier, (macro, variables) in MODELS.items()}


def _with_flags(fmu: Path, dest: Path, flags: str, identifier="Mass1D") -> Path:
    """A copy of an FMU whose model description sets the given CoSimulation attributes."""
    binary = f"binaries/linux64/{identifier}.so"
    with zipfile.ZipFile(fmu) as src, zipfile.ZipFile(dest, "w") as z:
        z.writestr("modelDescription.xml", _model_description(identifier, MODELS[identifier][1], flags))
        z.writestr(binary, src.read(binary))
    return dest


def _scenario(fmus, tmp_path, experiment: str, mass=None) -> Path:
    path = tmp_path / "masses.toml"
    path.write_text(f"""name = "masses"
description = "two point masses joined by a spring-damper, every part a C FMU"
[experiment]
start_time = 0.0
stop_time = {STEPS * H}
step_size = {H}
{experiment}
[components.a]
fmu = "{mass or fmus['Mass1D']}"
[components.a.parameters]
m = {M_A}
[components.b]
fmu = "{mass or fmus['Mass1D']}"
[components.b.parameters]
m = {M_B}
x0 = {X0_B}
[components.spring]
fmu = "{fmus['Spring1D']}"
[components.spring.parameters]
k = {K}
c = {C}
[[connections]]
from = "a.x"
to = "spring.x_a"
[[connections]]
from = "a.v"
to = "spring.v_a"
[[connections]]
from = "b.x"
to = "spring.x_b"
[[connections]]
from = "b.v"
to = "spring.v_b"
[[connections]]
from = "spring.F_a"
to = "a.F"
[[connections]]
from = "spring.F_b"
to = "b.F"
[output]
interval = {H}
variables = ["a.x", "a.v", "b.x", "b.v", "spring.F_a"]
""")
    return path


def _force(xa, va, xb, vb):
    return -K * (xa - xb) - C * (va - vb)


def _advance(x, v, F, m):
    return x + v * H + 0.5 * F / m * H * H, v + F / m * H


def _jacobi():
    """libcosim's and ecos' Jacobi, initialized simultaneously: every step reads every output,
    then sets every input, then steps every FMU; the spring's force is computed from the inputs
    it was given before the read, so it reaches a mass from the positions of two steps back
    (after the first step)."""
    a, b = (0.0, 0.0), (X0_B, 0.0)
    spring_in = (*a, *b)  # the rounds of exchange in initialization mode
    rows = []
    for _ in range(STEPS):
        F = _force(*spring_in)  # read
        spring_in = (*a, *b)  # set
        a, b = _advance(*a, F, M_A), _advance(*b, -F, M_B)  # step
        rows.append((*a, *b, _force(*spring_in)))
    return np.array(rows)


def _gauss_seidel_spring_first():
    """Gauss-Seidel in the order spring, a, b: the spring reads the masses at t_k, then each
    mass steps on its force (the spring's recorded force is the one its inputs at t_k give)."""
    a, b = (0.0, 0.0), (X0_B, 0.0)
    rows = []
    for _ in range(STEPS):
        F = _force(*a, *b)
        a, b = _advance(*a, F, M_A), _advance(*b, -F, M_B)
        rows.append((*a, *b, F))
    return np.array(rows)


def _results(out_dir) -> np.ndarray:
    return np.loadtxt(out_dir / "results.csv", delimiter=",", skiprows=1)


def _run(path, tmp_path, tag, overrides=None):
    summary = run_scenario(path, overrides, out_dir=tmp_path / tag, plots=False)
    assert summary["completed"], summary["stop_reason"]
    return summary, _results(tmp_path / tag)[1:, 1:]  # the rows after each step, without time


def test_jacobi_runs_the_loop_as_libcosim_and_ecos_define_it(fmus, tmp_path):
    path = _scenario(fmus, tmp_path, 'algorithm = "jacobi"\ninitialization = "simultaneous"')
    _, ours = _run(path, tmp_path, "jacobi")
    np.testing.assert_allclose(ours, _jacobi(), rtol=1e-12, atol=1e-14)


def test_gauss_seidel_in_a_given_order_and_with_the_loop_broken_by_the_rule(fmus, tmp_path):
    path = _scenario(fmus, tmp_path, 'order = ["spring", "a", "b"]')
    summary, ours = _run(path, tmp_path, "given")
    np.testing.assert_allclose(ours, _gauss_seidel_spring_first(), rtol=1e-12, atol=1e-14)
    assert summary["coupling"]["order"] == ["spring", "a", "b"]
    # without an order the loop is broken by the documented rule, and the run says where
    with pytest.warns(FlexrobotWarning, match=r"algebraic loop .* breaks it at spring.F_a -> a.F, spring.F_b -> b.F"):
        summary, rule = _run(_scenario(fmus, tmp_path, ""), tmp_path, "rule")
    # the rule takes a, then b (one connection each from the others), then the spring: the
    # masses step on the force of t_k as before, and the spring then reads them at t_k+1
    assert summary["coupling"]["order"] == ["a", "b", "spring"]
    np.testing.assert_allclose(rule[:, :4], _gauss_seidel_spring_first()[:, :4], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(rule[:, 4], _force(*rule[:, :4].T), rtol=1e-12, atol=1e-12)


def test_iterations_over_fmus_that_cannot_save_their_state_are_refused(fmus, tmp_path):
    path = _scenario(fmus, tmp_path, "iterations = 5")
    with pytest.raises(ScenarioError, match=r"experiment.iterations: spring cannot get and set its FMU state \(canGetAndSetFMUstate is false\)"):
        load_scenario(path)


def test_libcosim_agrees_under_jacobi(fmus, tmp_path):
    require("libcosim")
    from flexrobot.cosim.scenario.ssp import export_ssp

    path = _scenario(fmus, tmp_path, 'algorithm = "jacobi"\ninitialization = "simultaneous"')
    _, ours = _run(path, tmp_path, "ours")
    ssp = tmp_path / "masses.ssp"
    export_ssp(path, ssp, emit_warnings=False)
    names = ["a.x", "a.v", "b.x", "b.v", "spring.F_a"]
    proc = subprocess.run([sys.executable, str(HERE / "ssp_worker.py"), "libcosim", str(ssp),
                           str(tmp_path / "lc.json"), repr(H), str(STEPS), *names],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    libcosim = np.array(json.loads((tmp_path / "lc.json").read_text())["rows"])
    np.testing.assert_allclose(libcosim, ours, rtol=1e-9, atol=1e-12)


def test_an_fmu_whose_tool_is_missing_stops_the_run_saying_so(fmus, tmp_path, monkeypatch):
    tool = _with_flags(fmus["Mass1D"], tmp_path / "tool.fmu", ' needsExecutionTool="true"')
    path = _scenario(fmus, tmp_path, 'algorithm = "jacobi"', mass=tool)
    monkeypatch.setenv("MECHANICS_TOOL_MISSING", "1")
    summary = run_scenario(path, out_dir=tmp_path / "r", plots=False)
    assert not summary["completed"]
    assert summary["stop_reason"].endswith("cannot reach the tool (the FMU needs its exporting tool, "
                                           "needsExecutionTool = true: is that installed here?)")


def test_a_second_instance_of_an_fmu_that_allows_one_is_refused_with_the_reason(fmus, tmp_path):
    once = _with_flags(fmus["Mass1D"], tmp_path / "once.fmu", ' canBeInstantiatedOnlyOncePerProcess="true"')
    with pytest.raises(ScenarioError) as info:
        load_scenario(_scenario(fmus, tmp_path, "", mass=once))
    assert info.value.problems == ["components.b.fmu: once.fmu allows one instance per process "
                                   "(canBeInstantiatedOnlyOncePerProcess = true), and a is one"]
    assert str(tmp_path / "masses.toml") in str(info.value)


def _implicit():
    """Iterated coupling, converged: each mass steps on the spring's force at the end of the step,
    F = force(x_k+1, v_k+1), the fixed point of step and read (solved here by iterating it)."""
    a, b = (0.0, 0.0), (X0_B, 0.0)
    rows = []
    for _ in range(STEPS):
        F = _force(*a, *b)
        for _ in range(200):
            a1, b1 = _advance(*a, F, M_A), _advance(*b, -F, M_B)
            F, previous = _force(*a1, *b1), F
            if abs(F - previous) <= 1e-15 * max(1.0, abs(F)):
                break
        a, b = a1, b1
        rows.append((*a, *b, F))
    return np.array(rows)


def test_iterative_coupling_rolls_back_c_fmus_and_tells_them_so(fmus, tmp_path):
    """FMI 2.0: a step that may be rolled back is made with noSetFMUStatePriorToCurrentPoint =
    false; without iterations it is true."""
    stateful = _with_flags(fmus["Mass1D"], tmp_path / "stateful.fmu", ' canGetAndSetFMUstate="true"')
    spring = _with_flags(fmus["Spring1D"], tmp_path / "spring.fmu", ' canGetAndSetFMUstate="true"',
                         identifier="Spring1D")
    recorded = {"output.variables": ["a.x", "a.v", "b.x", "b.v", "spring.F_a", "a.no_set_prior"]}
    path = _scenario({**fmus, "Spring1D": spring}, tmp_path, "iterations = 100\ntolerance = 1e-14", mass=stateful)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # iterated, the loop the order breaks is no warning
        summary, rows = _run(path, tmp_path, "iterated", recorded)
    np.testing.assert_allclose(rows[:, :5], _implicit(), rtol=1e-10, atol=1e-12)
    assert np.all(rows[:, 5] == 0.0)  # fmi2False at every step
    assert summary["coupling"]["iterations"]["steps_not_converged"] == 0
    _, plain = _run(_scenario(fmus, tmp_path, 'order = ["spring", "a", "b"]'), tmp_path, "plain", recorded)
    assert np.all(plain[:, 5] == 1.0)
