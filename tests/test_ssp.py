"""SSP 1.0 export and import (cosim/scenario/ssp.py): schema validity, round trips, warnings, the CLI, and
the exported paper scenario in libcosim and ecos against our master.

How the other tools run it (read from their sources, confirmed here): both are Jacobi (every
component steps on the outputs of the previous step), and both initialize *simultaneously*:
values are exchanged only while all components are still in initialization mode, then all leave
it together. Our FMUs compute their outputs in initialization mode (as FMI 2.0 expects of
calculated outputs), so that gives the same values at t0 as our sequential initialization; our
master also has ``initialization = "simultaneous"``. The one remaining difference is libcosim's
clock: integer nanoseconds, so it calls doStep(t_k, h_k) with t_k = k*10^6 ns / 10^9 and
h_k = t_k+1 - t_k, which differs from our t0 + k h and h by an ulp now and then; with that clock
our master reproduces libcosim bit for bit too.
"""

import json
import re
import subprocess
import sys
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from lxml import etree

from conftest import have, require
from flexrobot import cli
from flexrobot.cosim import Master, make_components
from flexrobot.cosim.scenario import ScenarioError
from flexrobot.cosim.scenario.ssp import NS, SSD_NAME, SSPWarning, import_ssp, validate_ssd
from flexrobot.robot import export_ssp, load_scenario, run_scenario

ROOT = Path(__file__).parents[1]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
PAPER = ROOT / "scenarios" / "paper-ilrci.toml"
WORKER = Path(__file__).with_name("ssp_worker.py")
H = 1e-3
STOP = 1.0  # s of simulated time in the other tools (each needs ~12 s to start the FMUs' Python)
PLANT = ["plant.q_0", "plant.q_1", "plant.q_2", "plant.delta_11", "plant.sigma_1"]
TORQUES = ["slow.tau_0", "slow.tau_ns1", "fast.tau_m1", "fast.tau_m2"]
RECORD = PLANT + TORQUES
JACOBI = {"experiment.algorithm": "jacobi", "output.interval": H, "output.variables": RECORD}


def _ssd(path) -> bytes:
    with zipfile.ZipFile(path) as z:
        return z.read(SSD_NAME)


@pytest.fixture(scope="module")
def paper_ssp(fmu_dir, tmp_path_factory):
    """The paper scenario, shortened, exported as it is (Gauss-Seidel, checks); and its warnings."""
    out = tmp_path_factory.mktemp("ssp") / "paper.ssp"
    found = export_ssp(PAPER, out, overrides={"experiment.stop_time": STOP}, fmu_dir=fmu_dir, emit_warnings=False)
    return out, found


#: the tests of the other tools share one worker: `tools` starts them once per process
TOOLS = pytest.mark.xdist_group("ssp tools")


@pytest.fixture(scope="module")
def tools(paper_ssp, tmp_path_factory):
    """libcosim and ecos running the exported SSP unchanged, each in a fresh process, in parallel
    (those that can run here: a test of one that cannot skips, saying why)."""
    ssp, _ = paper_ssp
    dest = tmp_path_factory.mktemp("tools")
    procs = {tool: subprocess.Popen([sys.executable, str(WORKER), tool, str(ssp), str(dest / f"{tool}.json"),
                                     repr(H), str(round(STOP / H)), *RECORD],
                                    stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for tool in ("libcosim", "ecos") if have(tool)}
    out = {}
    for tool, proc in procs.items():
        stdout, stderr = proc.communicate(timeout=300)
        assert proc.returncode == 0, f"{tool} failed ({proc.returncode}):\n{stdout[-3000:]}\n{stderr[-3000:]}"
        data = json.loads((dest / f"{tool}.json").read_text())
        out[tool] = {"times": np.array(data["times"]), "rows": np.array(data["rows"]),
                     "initial": data["initial"]}
    return out


def _ours(ssp, fmu_dir, tmp_path, **overrides) -> np.ndarray:
    """Our master on the SSP through `flexrobot run`'s library function: rows at t_0 .. t_N."""
    run_scenario(ssp, {**JACOBI, **overrides}, out_dir=tmp_path, fmu_dir=fmu_dir, plots=False)
    with open(tmp_path / "results.csv") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(tmp_path / "results.csv", delimiter=",", skiprows=1)  # written with %.17g
    return data[:, [header.index(v) for v in RECORD]]


# ---- the package ---------------------------------------------------------------------------------

def test_exported_ssd_validates_against_the_ssp_schemas(paper_ssp):
    ssp, _ = paper_ssp
    xml = _ssd(ssp)
    assert validate_ssd(xml) == []
    from fmpy.ssp.ssd import read_ssd  # fmpy's reader validates against the same schema

    ssd = read_ssd(str(ssp), validate=True)
    assert {c.name for c in ssd.system.elements} == {"plant", "slow", "fast"}
    # the validator is not a no-op
    broken = etree.fromstring(xml)
    del broken.attrib["version"]
    broken.find(".//ssv:Parameter", NS).set("bogus", "1")
    problems = validate_ssd(etree.tostring(broken))
    assert any("version" in p for p in problems) and any("bogus" in p for p in problems)


def test_package_holds_the_fmus_components_parameters_connections_and_experiment(paper_ssp, fmu_dir):
    ssp, _ = paper_ssp
    with zipfile.ZipFile(ssp) as z:
        names = set(z.namelist())
        for mid in ("FlexibleSpaceRobot", "SlowRLC", "FastLQR"):
            assert z.read(f"resources/{mid}.fmu") == (fmu_dir / f"{mid}.fmu").read_bytes()
    assert names == {SSD_NAME, "resources/FlexibleSpaceRobot.fmu", "resources/SlowRLC.fmu", "resources/FastLQR.fmu"}
    root = etree.fromstring(_ssd(ssp))
    scenario = load_scenario(PAPER, {"experiment.stop_time": STOP, "experiment.algorithm": "jacobi"})  # as exported
    comps = {c.get("name"): c for c in root.iterfind(".//ssd:Component", NS)}
    assert {n: c.get("source") for n, c in comps.items()} == {
        "plant": "resources/FlexibleSpaceRobot.fmu", "slow": "resources/SlowRLC.fmu", "fast": "resources/FastLQR.fmu"}
    for name, spec in scenario.components.items():
        bound = {p.get("name"): p[0].get("value") for p in comps[name].iterfind(".//ssv:Parameter", NS)}
        assert bound == {k: str(v) if type(v) is int else repr(float(v)) for k, v in spec.parameters.items()}
        if spec.parameters:
            assert comps[name].find(".//ssv:ParameterSet", NS).get("name") == "default"
    assert scenario.components["slow"].parameters["input_delay"] == 2  # told the Jacobi host's delay
    assert scenario.components["fast"].parameters["input_delay"] == 1
    conns = [(c.get("startElement"), c.get("startConnector"), c.get("endElement"), c.get("endConnector"))
             for c in root.iterfind(".//ssd:Connection", NS)]
    assert conns == [(c.src, c.output, c.dst, c.input) for c in scenario.connections]
    assert len(conns) == 40  # plant -> slow 14, plant -> fast 20, slow -> fast 3, slow -> plant 1, fast -> plant 2
    ex = root.find("ssd:DefaultExperiment", NS)
    assert (float(ex.get("startTime")), float(ex.get("stopTime"))) == (0.0, STOP)
    fixed = ex.find("ssd:Annotations/ssc:Annotation[@type='com.opensimulationplatform']/osp:Algorithm/osp:FixedStepAlgorithm", NS)
    assert float(fixed.get("baseStepSize")) == H


def test_what_does_not_carry_over_is_warned_about(paper_ssp, fmu_dir, tmp_path):
    _, found = paper_ssp
    text = "\n".join(found)
    assert "exported for the Jacobi masters of libcosim and ecos" in text
    assert "the controllers predict across its delay: slow.input_delay = 2, fast.input_delay = 1" in text
    assert "initialization" not in text  # our FMUs initialize the same in the tools
    assert "9 checks" in text
    assert "event" not in text  # the paper scenario has none
    with pytest.warns(SSPWarning) as issued:
        returned = export_ssp(ROOT / "scenarios" / "plant-free-vibration.toml", tmp_path / "free.ssp", fmu_dir=fmu_dir)
    assert [str(w.message) for w in issued] == returned
    assert any(w.startswith("2 events ([[events]]) are not part of SSP 1.0") for w in returned)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing left to warn about: no warning at all
        assert export_ssp(PAPER, tmp_path / "clean.ssp", fmu_dir=fmu_dir, overrides={
            "experiment.algorithm": "jacobi", "checks": []}) == []


# ---- round trips ---------------------------------------------------------------------------------

def _same_scenario(a, b):
    assert {n: (c.fmu, c.builtin, c.parameters) for n, c in a.components.items()} == \
           {n: (c.fmu, c.builtin, c.parameters) for n, c in b.components.items()}
    assert a.connections == b.connections
    assert (a.start_time, a.stop_time, a.step_size, a.algorithm, a.initialization) == \
           (b.start_time, b.stop_time, b.step_size, b.algorithm, b.initialization)
    assert (a.name, a.description, a.record, a.record_every, a.events, a.checks) == \
           (b.name, b.description, b.record, b.record_every, b.events, b.checks)


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_export_then_import_gives_the_same_scenario(path, fmu_dir, tmp_path):
    out = tmp_path / f"{path.stem}.ssp"
    export_ssp(path, out, fmu_dir=fmu_dir, emit_warnings=False, as_written=True)
    _same_scenario(load_scenario(path), load_scenario(out))
    again = tmp_path / "again.ssp"  # and an export of the import: the same SSD
    export_ssp(out, again, fmu_dir=fmu_dir, emit_warnings=False, as_written=True)
    assert _ssd(again) == _ssd(out)
    for_jacobi = tmp_path / "jacobi.ssp"  # by default: the scenario under a Jacobi master
    export_ssp(path, for_jacobi, fmu_dir=fmu_dir, emit_warnings=False)
    _same_scenario(load_scenario(path, {"experiment.algorithm": "jacobi"}), load_scenario(for_jacobi))


def test_round_trip_keeps_overrides_and_file_components(fmu_dir, tmp_path):
    # one of our FMUs built from other code: imported as a file component (with a warning)
    foreign = tmp_path / "OtherPlant.fmu"
    with zipfile.ZipFile(fmu_dir / "FlexibleSpaceRobot.fmu") as src, zipfile.ZipFile(foreign, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "resources/flexrobot_fmu_FlexibleSpaceRobot.py":
                data = re.sub(rb'CODE_HASH = "[0-9a-f]+"', b'CODE_HASH = "' + b"0" * 64 + b'"', data)
            dst.writestr(item, data)
    data = {"name": "file-plant", "experiment": {"stop_time": 0.5, "step_size": 0.002, "algorithm": "jacobi"},
            "components": {"plant": {"fmu": str(foreign), "parameters": {"integrator": "rk4", "q_0_start": 1.0}},
                           "slow": {"fmu": "SlowRLC", "parameters": {"enable_rc": False, "N": 3}}},
            "connections": [{"from": "plant.*", "to": "slow.*"}, {"from": "slow.tau_0", "to": "plant.tau_0"}]}
    overrides = {"slow.Qs_ddelta": 12.5}
    out = tmp_path / "file-plant.ssp"
    export_ssp(data, out, overrides=overrides, fmu_dir=fmu_dir, emit_warnings=False)
    with pytest.warns(SSPWarning, match="built from other flexrobot code"):
        back = load_scenario(out)
    a = load_scenario(data, overrides)
    plant = back.components["plant"]
    assert not plant.builtin and Path(plant.fmu).read_bytes() == foreign.read_bytes()
    assert ".flexrobot-cache" in plant.fmu and Path(plant.fmu).parent.parent.parent == tmp_path / ".flexrobot-cache"
    assert plant.parameters == {"integrator": "rk4", "q_0_start": 1.0}
    # slow feeds the plant directly: under Jacobi its torque acts one step late
    assert back.components["slow"].parameters == {"enable_rc": False, "N": 3, "Qs_ddelta": 12.5, "input_delay": 1}
    assert type(back.components["slow"].parameters["N"]) is int  # typed as the FMU declares it
    assert back.connections == a.connections
    assert (back.stop_time, back.step_size, back.algorithm) == (0.5, 0.002, "jacobi")



@pytest.mark.slow
def test_an_ssp_from_elsewhere_runs_as_libcosim_and_ecos_run_it(paper_ssp, tmp_path):
    ssp, _ = paper_ssp
    root = etree.fromstring(_ssd(ssp))
    for ann in root.findall("ssd:Annotations", NS):  # no flexrobot annotation
        root.remove(ann)
    bare = tmp_path / "bare.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(bare, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, etree.tostring(root) if item.filename == SSD_NAME else src.read(item))
    data = import_ssp(bare)
    assert data["experiment"] == {"start_time": 0.0, "stop_time": STOP, "step_size": H,
                                  "algorithm": "jacobi", "initialization": "simultaneous"}
    assert data["name"] == "paper-ilrci" and "checks" not in data
    assert load_scenario(bare).components["slow"].parameters == {"Qs_ddelta": 300.0, "input_delay": 2}


def test_unsupported_or_broken_packages_are_scenario_errors(paper_ssp, tmp_path):
    ssp, _ = paper_ssp
    root = etree.fromstring(_ssd(ssp))
    conn = root.find(".//ssd:Connection", NS)
    etree.SubElement(conn, f"{{{NS['ssc']}}}LinearTransformation", factor="2")
    root.find(".//ssd:Component", NS).set("source", "resources/Missing.fmu")
    bad = tmp_path / "bad.ssp"
    with zipfile.ZipFile(ssp) as src, zipfile.ZipFile(bad, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, etree.tostring(root) if item.filename == SSD_NAME else src.read(item))
    with pytest.raises(ScenarioError) as err:
        load_scenario(bad)
    assert "transformations are not supported" in str(err.value)
    assert "'resources/Missing.fmu' is not a file in the package" in str(err.value)
    (tmp_path / "junk.ssp").write_text("not a zip")
    with pytest.raises(ScenarioError, match="not an SSP package"):
        load_scenario(tmp_path / "junk.ssp")



@pytest.mark.slow
def test_cli_export_and_run_an_ssp(fmu_dir, tmp_path, capsys):
    out = tmp_path / "paper.ssp"
    rc = cli.main(["export", str(PAPER), "--ssp", str(out), "--fmu-dir", str(fmu_dir),
                   "--set", "experiment.stop_time=0.05"])
    captured = capsys.readouterr()
    assert rc == 0 and out.is_file() and f"wrote {out}" in captured.out
    lines = captured.err.strip().splitlines()
    assert len(lines) == 2 and all(line.startswith("warning: ") for line in lines)
    rc = cli.main(["run", str(out), "--quiet", "--out", str(tmp_path / "res"), "--fmu-dir", str(fmu_dir)])
    captured = capsys.readouterr()
    assert "paper-ilrci: completed (t = 0.05 s, 50 steps" in captured.out, captured.err
    # the checks came along; 0.05 s is too short for those over [15, 20] s, which are skipped
    assert rc == 0 and "SKIPPED tracks q_d: axis 0: the run ends at t = 0.05 s" in captured.out
    assert (tmp_path / "res" / "results.csv").is_file()
    assert cli.main(["export", str(PAPER), "--ssp", str(tmp_path / "x.zip")]) == 2
    assert cli.main(["export", str(tmp_path / "missing.toml"), "--ssp", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("error: ") == 2 and "Traceback" not in err


# ---- other tools -------------------------------------------------------------------------------

@pytest.mark.slow
@TOOLS
@pytest.mark.parametrize("tool", ["libcosim", "ecos"])
def test_libcosim_and_ecos_run_the_exported_scenario_as_our_jacobi_master(tool, paper_ssp, tools, fmu_dir, tmp_path):
    require(tool)
    ssp, _ = paper_ssp
    ours = _ours(ssp, fmu_dir, tmp_path, **{"experiment.initialization": "simultaneous"})
    n = round(STOP / H)
    assert ours.shape == (n + 1, len(RECORD))
    plant, torques = slice(0, len(PLANT)), slice(len(PLANT), len(RECORD))
    got = tools[tool]
    np.testing.assert_allclose(got["times"], np.arange(1, n + 1) * H, rtol=0, atol=1e-12)
    rows = got["rows"]
    assert rows.shape == (n, len(RECORD))
    np.testing.assert_allclose(rows[:, plant], ours[1:, plant], rtol=0, atol=1e-9)
    scale = np.abs(ours[:, torques]).max(axis=0)  # tau_m chatters at thousands of N.m
    np.testing.assert_array_less(np.abs(rows[:, torques] - ours[1:, torques]).max(axis=0), 1e-9 * scale)
    assert np.ptp(rows[:, 0]) > 1e-3  # the loop moved


@pytest.mark.slow
@TOOLS
def test_ecos_runs_the_exported_scenario_identically(paper_ssp, tools, fmu_dir, tmp_path):
    """ecos calls doStep(t, h) with h = 0.001 exactly, as we do: identical, from t0 on."""
    require("ecos")
    ssp, _ = paper_ssp
    ours = _ours(ssp, fmu_dir, tmp_path, **{"experiment.initialization": "simultaneous"})
    np.testing.assert_array_equal(tools["ecos"]["rows"], ours[1:])
    assert tools["ecos"]["initial"] == ours[0].tolist()


@pytest.mark.slow
@TOOLS
def test_libcosim_differs_only_by_its_nanosecond_clock(paper_ssp, tools, fmu_dir):
    require("libcosim")
    ssp, _ = paper_ssp
    scenario = load_scenario(ssp, {**JACOBI, "experiment.initialization": "simultaneous"})
    comps = make_components(scenario, "fmpy", fmu_dir)
    step_ns = round(H * 1e9)
    for comp in comps.values():
        def do_step(t, h, _step=comp.do_step):
            k = round(t / H)
            t_k, t_next = k * step_ns / 1e9, (k + 1) * step_ns / 1e9
            _step(t_k, t_next - t_k)
        comp.do_step = do_step
        comp.stepper = lambda: None  # the master's three calls, through the do_step above
    master = Master(comps, scenario.connections, algorithm="jacobi", initialization="simultaneous",
                    record=RECORD)
    result = master.run(0.0, STOP, H, {n: s.parameters for n, s in scenario.components.items()})
    assert result.completed, result.stop_reason
    np.testing.assert_array_equal(tools["libcosim"]["rows"], result.array()[1:])


@pytest.mark.slow
@TOOLS
def test_the_tools_initialize_as_our_default_master(paper_ssp, tools, fmu_dir, tmp_path):
    """Our FMUs' outputs are valid in initialization mode, so the tools' simultaneous
    initialization reaches the values of our sequential one: the controllers start from the
    plant's initial state (tau_0 = -140.085 N.m from q(0) of the paper, not +146.019 from q = 0)."""
    require("ecos")
    require("libcosim")
    ssp, _ = paper_ssp
    ours = _ours(ssp, fmu_dir, tmp_path, **{"experiment.initialization": "sequential"})
    tau_0 = RECORD.index("slow.tau_0")
    assert ours[0, tau_0] == pytest.approx(-140.085, abs=1e-3)
    assert tools["ecos"]["initial"] == ours[0].tolist()
    np.testing.assert_array_equal(tools["ecos"]["rows"], ours[1:])
    np.testing.assert_allclose(tools["libcosim"]["rows"][:, :len(PLANT)], ours[1:, :len(PLANT)], rtol=0, atol=1e-9)


def test_simultaneous_initialization_in_the_master_on_both_engines(fmu_dir, tmp_path):
    """The master option on its own (no other tool): with outputs valid in initialization mode,
    both initializations give the same values at t0; the direct engine's units behave as the FMUs."""
    short = {"experiment.stop_time": 0.01, "output.interval": H, "output.variables": ["slow.tau_0", "plant.q_0"]}
    t0 = {}
    for init in ("sequential", "simultaneous"):
        for engine in ("direct", "fmpy"):
            out = tmp_path / f"{init}-{engine}"
            summary = run_scenario(PAPER, {**short, "experiment.initialization": init}, out_dir=out,
                                   engine=engine, fmu_dir=fmu_dir, plots=False)
            assert summary["experiment"]["initialization"] == init
            t0[init, engine] = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)[0, 1:3]
    assert t0["sequential", "direct"] == pytest.approx([-140.085, 1.9], abs=1e-3)
    assert t0["simultaneous", "direct"] == pytest.approx([-140.085, 1.9], abs=1e-3)
    for init in ("sequential", "simultaneous"):
        np.testing.assert_array_equal(t0[init, "direct"], t0[init, "fmpy"])
    with pytest.raises(ScenarioError, match="initialization"):
        load_scenario(PAPER, {"experiment.initialization": "iterative"})


@pytest.mark.slow
@pytest.mark.parametrize("name", ["paper-ilrci", "ours"])
def test_the_exported_closed_loop_runs_20_s_in_libcosim_and_under_jacobi_near_gauss_seidel(name, fmu_dir, tmp_path):
    """libcosim's Jacobi master delays every controller output by a step: the exported SSP tells
    the controllers so (input_delay), and the loop ends as close to the target as under
    Gauss-Seidel (at most 2x the final error, or 1e-3 rad)."""
    require("libcosim")
    gs = run_scenario(name, engine="direct", plots=False, checks=False)
    jacobi = run_scenario(name, {"experiment.algorithm": "jacobi"}, engine="direct", plots=False)
    ssp = tmp_path / f"{name}.ssp"
    export_ssp(name, ssp, fmu_dir=fmu_dir, emit_warnings=False)
    steps = gs["steps"]
    proc = subprocess.run([sys.executable, str(WORKER), "libcosim", str(ssp), str(tmp_path / "lc.json"), repr(H),
                           str(-steps), "plant.q_0", "plant.q_1", "plant.q_2"], capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads((tmp_path / "lc.json").read_text())
    assert out["times"] == [pytest.approx(gs["t_end"], abs=1e-9)]
    final = np.array(out["rows"][-1])
    libcosim_error = np.abs(np.array([1.0, 0.8, 1.2]) - final)
    bound = np.maximum(2 * np.array(gs["metrics"]["final_error"]), 1e-3)
    assert gs["completed"] and jacobi["completed"] and jacobi["passed"], jacobi["stop_reason"]
    assert jacobi["coupling"]["input_delay"] == {"slow": 2, "fast": 1}
    np.testing.assert_array_less(jacobi["metrics"]["final_error"], bound)
    np.testing.assert_array_less(libcosim_error, bound)


def test_a_run_of_an_ssp_or_a_copied_file_never_shares_the_shipped_scenarios_folder(paper_ssp, tmp_path, monkeypatch):
    """docs/results.md: a shipped scenario gets results/<name>/, any other file a folder of its
    own (its name and a hash of its path), whatever name its scenario carries."""
    from flexrobot.cosim.results import default_results_dir

    ssp, _ = paper_ssp
    copy = tmp_path / "paper-ilrci.toml"
    copy.write_text(PAPER.read_text())
    monkeypatch.chdir(tmp_path)  # the shipped scenario's folder does not depend on where it runs from
    shipped, by_path, copied, exported = (default_results_dir(load_scenario(s)) for s in ("paper-ilrci", PAPER, copy, ssp))
    assert shipped == by_path == Path("results/paper-ilrci")
    assert copied.name.startswith("paper-ilrci--paper-ilrci.toml-") and exported.name.startswith("paper-ilrci--paper.ssp-")
    assert len({shipped, copied, exported}) == 3
    again = tmp_path / "other" / "paper.ssp"
    again.parent.mkdir()
    again.write_bytes(ssp.read_bytes())
    assert default_results_dir(load_scenario(again)) != exported  # another file, another folder
    with_set = default_results_dir(load_scenario(ssp, {"experiment.stop_time": 0.01}), "direct")
    assert with_set == Path("results") / f"{exported.name}--experiment.stop_time=0.01--direct"
