"""The three FMUs as black boxes: model descriptions, validation, fresh-process runs, state,
robustness, other hosts, the closed loop against the direct engine, and what a host meets
around the run: the time a start takes, the messages of a refused value or a missing module,
and another machine."""

import json
import os
import resource
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

from conftest import WORKER, require
from flexrobot.cli import main
from flexrobot.contract import declaration, units
from flexrobot.robot.paper import closed_loop
from flexrobot.fmus.adapter import FAILED_VARIABLE
from flexrobot.fmus.codecache import cache_root

pytestmark = pytest.mark.slow  # FMUs in fresh processes and other hosts
MIDS = list(units())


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


def test_closed_loop_through_fmus_equals_direct_engine(run_worker, fmu_dir):
    out = run_worker("closed_loop")
    # the FMUs ran their own copy, from the per-user copy of it (fmus/codecache.py)
    digest = json.loads((fmu_dir / "build-info.json").read_text())["code_hash"]
    assert Path(out["bundled_from"]) == cache_root() / f"code-{digest[:16]}" / "flexrobot" / "plant" / "__init__.py"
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


# ---- around the run: starts, messages, another machine ------------------------------------------

def fresh(code: str, cwd: Path, python=sys.executable, **env) -> subprocess.CompletedProcess:
    """A fresh Python process running code; fmpy's default logger prints to its stdout."""
    return subprocess.run([str(python), "-c", code], cwd=cwd, capture_output=True, text=True, timeout=600,
                          env={**os.environ, **env})


def cpu_seconds(action):
    """(what action returns, the CPU seconds, user and system, of the processes it ran): what a
    start costs, whatever else the machine is doing (on a quiet machine its wall time; the
    wall times are measured by bench/bench_start.py)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    result = action()
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return result, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime


def simulate(fmu: Path, **kwargs) -> str:
    """The code of a `python -c` that simulates fmu with fmpy for 0.05 s and prints what it raised."""
    return ("import fmpy\ntry:\n"
            f"    fmpy.simulate_fmu({str(fmu)!r}, stop_time=0.05{''.join(f', {k}={v!r}' for k, v in kwargs.items())})\n"
            "except Exception as exc:\n    print('raised', type(exc).__name__, exc)\n")


def requirements(fmu: Path) -> list[str]:
    with zipfile.ZipFile(fmu) as z:
        lines = (ln.split("#")[0].strip() for ln in z.read("resources/requirements.txt").decode().splitlines())
    return [ln for ln in lines if ln]


def copied(fmu: Path, folder: Path) -> Path:
    folder.mkdir(parents=True)
    return Path(shutil.copy(fmu, folder))


@pytest.mark.parametrize("mid", MIDS)
def test_a_later_start_of_a_new_copy_in_a_fresh_process_takes_at_most_3_s(fmu_dir, tmp_path, mid):
    """The issue's check: each FMU copied to a new folder, in a fresh `python -c` process after one
    earlier run, is instantiated, initialized and run for 0.05 s within 3 s of its CPU (before,
    12-15 s: every process compiled the kernels anew in the folder the host unpacked the FMU into)."""
    def start(name):
        copy = copied(fmu_dir / f"{mid}.fmu", tmp_path / name)
        proc, cpu = cpu_seconds(lambda: fresh(simulate(copy), tmp_path))
        assert proc.returncode == 0 and "raised" not in proc.stdout, proc.stdout + proc.stderr
        return cpu

    start("first")
    assert start("later") <= 3.0


@pytest.mark.parametrize("debug_logging", [False, True])
def test_fmpy_prints_why_a_value_is_refused_with_or_without_debug_logging(fmu_dir, tmp_path, debug_logging):
    """Errors reach the host's logger whatever loggingOn says (fmpy's default: off), debug
    messages only when it is on."""
    proc = fresh(simulate(fmu_dir / "FlexibleSpaceRobot.fmu", start_values={"k_b": -500}, debug_logging=debug_logging),
                 tmp_path)
    lines = proc.stdout.splitlines()
    assert ("[ERROR] initialization failed: flexrobot.contract.errors.ParameterError: k_b = -500.0 must be a "
            "finite positive number") in lines, proc.stdout
    assert lines[-1] == "raised FMICallException fmi2ExitInitializationMode failed with status 3 (error)."
    assert any(ln.startswith("[OK] flexrobot code imported from ") for ln in lines) == debug_logging


def test_a_missing_module_names_the_packages_and_the_command_that_installs_them(fmu_dir, tmp_path):
    fmu = fmu_dir / "FastLQR.fmu"
    hide_numba = ("import sys\nclass NoNumba:\n    def find_spec(self, name, path=None, target=None):\n"
                  "        if name.partition('.')[0] == 'numba':\n"
                  "            raise ModuleNotFoundError(f'No module named {name!r}', name=name)\n"
                  "sys.meta_path.insert(0, NoNumba())\n")
    proc = fresh(hide_numba + simulate(fmu), tmp_path)
    needed = requirements(fmu)
    assert {r.partition(">")[0] for r in needed} >= {"numpy", "scipy", "numba", "platformdirs"}
    assert (f"No module named 'numba' in {sys.executable}, the Python that runs this FMU: it needs "
            f"{', '.join(needed)} (resources/requirements.txt in the FMU); install them with: {sys.executable} "
            f"-m pip install {' '.join(repr(r) for r in needed)}") in proc.stdout, proc.stdout
    assert proc.stdout.splitlines()[-1] == "raised Exception Failed to instantiate model"


def test_a_cache_folder_that_cannot_be_written_is_a_warning_and_the_fmu_starts(fmu_dir, tmp_path):
    blocked = tmp_path / "a-file"
    blocked.write_text("")
    code = ("from fmpy import extract, read_model_description\nfrom fmpy.fmi2 import FMU2Slave\n"
            f"path = {str(fmu_dir / 'SlowRLC.fmu')!r}\n"
            "fmu = FMU2Slave(guid=read_model_description(path).guid, unzipDirectory=extract(path), "
            "modelIdentifier='SlowRLC', instanceName='slow')\n"
            "fmu.instantiate()\nfmu.freeInstance()\nprint('freed')\n")
    proc = fresh(code, tmp_path, FLEXROBOT_CACHE_DIR=str(blocked / "cache"))
    assert proc.returncode == 0 and proc.stdout.endswith("freed\n"), proc.stdout + proc.stderr
    assert (f"[WARNING] no per-user copy of the FMU's code (NotADirectoryError: [Errno 20] Not a directory: "
            f"'{blocked / 'cache'}'): its kernels are compiled again in every process; set FLEXROBOT_CACHE_DIR to "
            f"a folder this user can write") in proc.stdout.splitlines(), proc.stdout


def numba_version() -> str:
    import numba

    return numba.__version__


#: the set-up docs/other-tools.md gives for a Python that has none of the FMUs' packages
SETUP = "unzip -p FlexibleSpaceRobot.fmu resources/requirements.txt > requirements.txt && python -m pip install -r requirements.txt"


def test_on_another_machine_the_documented_setup_makes_the_fmus_run_and_start_fast(fmu_dir, tmp_path):
    """A new virtual environment with fmpy only and a copy of the FMUs in another folder: the FMUs
    say what to install, the documented one line installs it, and then each FMU runs, its first
    start without compiling (the kernels it ships, where numba and Python are those of the build)
    and its second within the 3 s of a later start. About a minute, most of it pip, from its
    cache: the environment gets pip and fmpy with just the packages fmpy.simulate_fmu imports
    (numpy, lxml, attrs), without compiling them to bytecode."""
    if shutil.which("unzip") is None:
        pytest.skip("unzip not found: the documented set-up uses it")
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", str(venv)], check=True, timeout=300)
    python = venv / "bin" / "python"
    pip_env = {**os.environ, "PATH": f"{venv / 'bin'}{os.pathsep}{os.environ['PATH']}", "PIP_NO_COMPILE": "1"}
    proc = subprocess.run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps", "pip", "fmpy",
                           "numpy", "lxml", "attrs"], capture_output=True, text=True, timeout=600, env=pip_env)
    assert proc.returncode == 0, proc.stderr
    machine = tmp_path / "machine"  # the FMUs in another folder, and that machine's user cache
    for mid in MIDS:
        copied(fmu_dir / f"{mid}.fmu", machine / "fmus" / mid)
    shutil.copy(fmu_dir / "FlexibleSpaceRobot.fmu", machine / "fmus")
    cache = {"FLEXROBOT_CACHE_DIR": str(machine / "cache")}

    proc = fresh(simulate(machine / "fmus" / "SlowRLC" / "SlowRLC.fmu"), tmp_path, python, **cache)
    assert f"in {python}, the Python that runs this FMU: it needs " in proc.stdout, proc.stdout
    assert f"install them with: {python} -m pip install " in proc.stdout

    proc = subprocess.run(SETUP, shell=True, cwd=machine / "fmus", capture_output=True, text=True, timeout=600,
                          env=pip_env)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    same_kind = fresh("import numba; print(numba.__version__)", tmp_path, python).stdout.strip() == numba_version()
    for mid in MIDS:
        fmu = machine / "fmus" / mid / f"{mid}.fmu"
        proc = fresh(simulate(fmu), tmp_path, python, NUMBA_DEBUG_CACHE="1", **cache)
        assert proc.returncode == 0 and "raised" not in proc.stdout, proc.stdout + proc.stderr
        if same_kind:  # the Python and the CPU are the build's: the shipped kernels serve
            assert "[cache] data saved" not in proc.stdout
        proc, cpu = cpu_seconds(lambda: fresh(simulate(copied(fmu, machine / "again" / mid)), tmp_path, python,
                                              **cache))
        assert proc.returncode == 0 and "raised" not in proc.stdout, proc.stdout + proc.stderr
        assert cpu <= 3.0


def _unzipped(fmu: Path, dest: Path) -> tuple[Path, str]:
    """The resources folder of fmu unzipped into dest, and the code hash of its entry script."""
    with zipfile.ZipFile(fmu) as z:
        z.extractall(dest)
    digest = json.loads((fmu.parent / "build-info.json").read_text())["code_hash"]
    return dest / "resources", digest


def test_processes_that_start_at_once_share_one_complete_copy_of_the_code(fmu_dir, tmp_path):
    resources, digest = _unzipped(fmu_dir / "SlowRLC.fmu", tmp_path / "unzipped")
    code = ("import importlib.util, sys\n"
            f"spec = importlib.util.spec_from_file_location('c', {str(resources / 'flexrobot' / 'fmus' / 'codecache.py')!r})\n"
            "c = importlib.util.module_from_spec(spec); spec.loader.exec_module(c)\n"
            f"print(*c.use_cached_copy(c.Path({str(resources)!r}), {digest!r}), sys.path[0])\n")
    env = {**os.environ, "FLEXROBOT_CACHE_DIR": str(tmp_path / "cache")}
    starts = [subprocess.Popen([sys.executable, "-c", code], env=env, stdout=subprocess.PIPE, text=True) for _ in range(4)]
    folder = tmp_path / "cache" / f"code-{digest[:16]}"
    assert {p.communicate(timeout=120)[0] for p in starts} == {f"{folder} None {folder}\n"}  # first on sys.path
    assert sorted(p.name for p in (tmp_path / "cache").iterdir()) == [folder.name]  # no half-made copy left
    bundled = sorted(p.relative_to(resources / "flexrobot") for p in (resources / "flexrobot").rglob("*.py"))
    assert sorted(p.relative_to(folder / "flexrobot") for p in (folder / "flexrobot").rglob("*.py")) == bundled
    assert all((folder / "flexrobot" / p).read_bytes() == (resources / "flexrobot" / p).read_bytes() for p in bundled)
    shipped = sorted((resources / "flexrobot-kernels").rglob("*.nb[ic]"))
    assert shipped and all((folder / "flexrobot" / p.parent.relative_to(resources / "flexrobot-kernels") / "__pycache__"
                            / p.name).read_bytes() == p.read_bytes() for p in shipped)


def test_copies_unused_for_30_days_are_removed_when_a_new_one_is_made(fmu_dir, tmp_path, monkeypatch):
    from flexrobot.fmus import codecache

    resources, digest = _unzipped(fmu_dir / "FastLQR.fmu", tmp_path / "unzipped")
    root = tmp_path / "cache"
    monkeypatch.setenv(codecache.ENV, str(root))
    month, now = 31 * 86400, time.time()
    for name, age in (("code-old", month), ("code-recent", 86400)):
        (root / name / "flexrobot").mkdir(parents=True)
        (root / name / ".used").touch()
        os.utime(root / name / ".used", (now - age, now - age))
    for name, age in ((".incoming-dead", 2 * 86400), (".incoming-busy", 60)):  # a process that died; one copying
        (root / name).mkdir()
        os.utime(root / name, (now - age, now - age))
    folder = codecache.cached_copy(resources, digest)
    assert sorted(p.name for p in root.iterdir()) == sorted([".incoming-busy", "code-recent", folder.name])
    assert codecache.cached_copy(resources, digest) == folder  # there: made once


@pytest.mark.slow
def test_fmus_built_after_a_pythonfmu_fmu_ran_in_the_process_have_their_binaries(tmp_path):
    """A pythonfmu FMU instantiated first puts its bundled copy of pythonfmu (no binaries) in the
    installed one's place in sys.modules; the FMUs built after it still get pythonfmu's binaries."""
    import pythonfmu

    bundled = tmp_path / "resources"
    shutil.copytree(Path(pythonfmu.__file__).parent, bundled / "pythonfmu",
                    ignore=shutil.ignore_patterns("binaries", "__pycache__"))
    code = (f"import sys, zipfile\nsys.path.insert(0, {str(bundled)!r})\nimport pythonfmu\n"
            f"assert pythonfmu.__file__.startswith({str(bundled)!r})\n"
            f"from flexrobot.cosim.build import build_fmus\nbuilt = build_fmus({str(tmp_path / 'fmus')!r})\n"
            f"print(sorted(n for n in zipfile.ZipFile(built['SlowRLC']).namelist() if n.startswith('binaries/')))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    assert "binaries/linux64/SlowRLC.pythonfmu.so" in proc.stdout and "binaries/linux64/SlowRLC.so" in proc.stdout


def test_reads_of_many_sets_of_outputs_in_turn_give_each_its_values(fmu_dir):
    """The native loader keeps where the values of its last few calls are (a step's and a
    recorder's reads alternate): six sets of outputs read in turn, more than it keeps, each give
    the values of one read of all of them, before and after steps."""
    from flexrobot.cosim import FMUComponent

    comp = FMUComponent("slow", fmu_dir / "SlowRLC.fmu")
    comp.setup({}, 0.0, 1.0)
    comp.exit_initialization()
    outputs = [n for n, v in comp.variables.items() if v.causality == "output" and v.type == "Real"]
    sets = [outputs[i::3] for i in range(3)] + [outputs[:4], outputs[2:9], outputs[::-1]]
    try:
        for k in range(3):
            everything = dict(zip(outputs, comp.get(outputs)))
            for _ in range(2):
                for names in sets:
                    assert comp.get(names) == [everything[n] for n in names], (k, names)
            comp.do_step(k * 1e-3, 1e-3)
        assert len(set(everything.values())) > 5  # (distinct values: a wrong place would show)
    finally:
        comp.terminate()
