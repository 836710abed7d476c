"""Sweeps on Dask (flexrobot.sweeps): the designs, the validation of sweep files, a local
cluster, a scheduler with workers started here, a worker killed mid-sweep, a sweep killed and
resumed, and the rows against run_scenario, bit for bit. Runs are a few tenths of a second of
simulated time; every listener binds to 127.0.0.1."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from flexrobot.cli import main
from flexrobot.robot.run import run_scenario
from flexrobot.sweeps import load_sweep, plan, points, run_sweep
from flexrobot.sweeps.table import flatten

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def write(tmp_path: Path, text: str, name: str = "sweep.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def processes() -> set[int]:
    """The processes this one started, and theirs."""
    import psutil

    return {p.pid for p in psutil.Process().children(recursive=True)}


def rows_of(path: Path) -> int:
    return max(0, len(path.read_text().splitlines()) - 1) if path.exists() else 0


# ---- designs ---------------------------------------------------------------------------------

GRID = """name = "g"
scenario = "paper-ilrci"
[parameters]
"fast.Rf" = [10.0, 100.0]
"slow.boundary_layer" = [0.0, 0.02, 0.05]
"""


def test_grid_is_the_product_in_written_order_last_key_fastest(tmp_path):
    sweep = load_sweep(write(tmp_path, GRID))
    assert points(sweep) == [{"fast.Rf": r, "slow.boundary_layer": b}
                             for r in (10.0, 100.0) for b in (0.0, 0.02, 0.05)]


def random_sweep(tmp_path, kind: str, seed: int, samples: int = 64) -> list[dict]:
    text = f"""name = "r"
scenario = "paper-ilrci"
[parameters]
"plant.m_0" = {{ normal = [40.0, 2.0] }}
"plant.k_b" = {{ uniform = [450.0, 550.0] }}
"fast.Rf" = {{ loguniform = [1.0, 1000.0] }}
"slow.N" = [1, 2, 3]
[design]
kind = "{kind}"
samples = {samples}
seed = {seed}
"""
    return points(load_sweep(write(tmp_path, text, f"{kind}-{seed}.toml")))


@pytest.mark.parametrize("kind", ["random", "latin-hypercube", "sobol"])
def test_random_designs_are_reproducible_and_in_range(tmp_path, kind):
    a, b, c = (random_sweep(tmp_path, kind, s) for s in (1, 1, 2))
    assert a == b and a != c and len(a) == 64
    k_b = np.array([p["plant.k_b"] for p in a])
    rf = np.array([p["fast.Rf"] for p in a])
    assert k_b.min() >= 450.0 and k_b.max() <= 550.0
    assert rf.min() >= 1.0 and rf.max() <= 1000.0
    assert {p["slow.N"] for p in a} == {1, 2, 3}
    m_0 = np.array([p["plant.m_0"] for p in a])
    assert abs(m_0.mean() - 40.0) < 3 * 2.0 / math.sqrt(64)
    if kind != "random":  # LHS and a Sobol net of 2^6 points: one point in each 1/64 stratum
        strata = np.floor((k_b - 450.0) / 100.0 * 64).astype(int)
        assert sorted(strata) == list(range(64))
        log_strata = np.floor(np.log10(rf) / 3.0 * 64).astype(int)
        assert sorted(log_strata) == list(range(64))


def test_derived_keys_follow_the_sweep_variable(tmp_path):
    sweep = load_sweep(write(tmp_path, """name = "d"
scenario = "periodic"
[set]
"experiment.stop_time" = 1.0
[parameters]
rc_scale = [0.5, 2.0]
[derived]
"slow.Q0_0" = "15 * rc_scale"
"slow.Qk_2" = "20.0 * rc_scale ** 2"
"""))
    runs = plan(sweep)
    assert [r.overrides for r in runs] == [
        {"experiment.stop_time": 1.0, "slow.Q0_0": 7.5, "slow.Qk_2": 5.0},
        {"experiment.stop_time": 1.0, "slow.Q0_0": 30.0, "slow.Qk_2": 80.0}]
    assert runs[0].values == {"rc_scale": 0.5, "slow.Q0_0": 7.5, "slow.Qk_2": 5.0}


def test_every_shipped_sweep_is_valid():
    from flexrobot.sweeps import shipped_sweeps

    sweeps = {name: load_sweep(name) for name in shipped_sweeps()}
    assert set(sweeps) == {"fast-lqr-map", "rc-window", "step-size", "model-mismatch"}
    assert len(plan(sweeps["model-mismatch"])) == 200 and all(s.checks for s in sweeps.values())


def test_sweep_checks_count_filter_and_take_statistics():
    import pandas as pd

    from flexrobot.sweeps.checks import evaluate
    from flexrobot.sweeps.spec import SweepCheck

    table = pd.DataFrame({"k": [1.0, 2.0, 3.0, 4.0], "completed": [True, True, True, False],
                          "passed": [True, False, True, False],
                          "outcome": ["converged", "limit_cycle", "converged", "diverged"],
                          "e": [0.1, 0.2, 0.3, float("nan")]})
    checks = [SweepCheck("a", "fraction", where="converged", min=0.5),
              SweepCheck("b", "count", where="not completed", filter={"k": {"min": 3.0}}, max=0),
              SweepCheck("c", "quantile", column="e", q=0.5, where="completed", max=0.2),
              SweepCheck("d", "max", column="e", filter={"k": [1.0, 3.0]}, max=0.3),
              SweepCheck("e", "max", column="e", max=1.0),
              SweepCheck("f", "mean", column="e", filter={"k": 9.0}, max=1.0)]
    results = evaluate(checks, table)
    assert [(r["status"], r["value"]) for r in results[:4]] == [
        ("pass", 0.5), ("fail", 1.0), ("pass", 0.2), ("pass", 0.3)]
    assert results[4]["status"] == "fail" and results[4]["detail"].startswith("1 of 4 runs have no e")
    assert results[5]["status"] == "fail" and results[5]["detail"] == "no run matches the filter"


# ---- bad sweep files: exit 2, one error line each, nothing run -----------------------------------

BAD = {
    "unknown key": ('"fast.Qf_jont" = [1.0]', "", 'parameters."fast.Qf_jont": FastLQR has no variable'),
    "not a distribution": ('"plant.m_0" = { gaussian = [40.0, 2.0] }', "",
                           'parameters."plant.m_0": {\'gaussian\'} is not a distribution'),
    "empty list": ('"fast.Rf" = []', "", 'parameters."fast.Rf": an empty list'),
    "random without samples": ('"plant.k_b" = { uniform = [450.0, 550.0] }', '[design]\nkind = "random"',
                               "design.samples: a random design needs samples"),
    "refused value": ('"slow.Q0_0" = [15.0, -1.0]', "", 'parameters."slow.Q0_0": -1.0 is below the minimum 0'),
    "grid of a distribution": ('"plant.k_b" = { uniform = [450.0, 550.0] }', "",
                               'parameters."plant.k_b": is a distribution (uniform); a grid takes lists'),
    "unknown check column": ('"fast.Rf" = [1.0]', '[[checks]]\nstat = "max"\ncolumn = "final_err_0"\nmax = 1.0',
                             "checks[0].column: 'final_err_0' is not a numeric column of runs.csv"),
    "unknown derived name": ('s = [1.0]', '[derived]\n"slow.Q0_0" = "15 * scale"',
                             "derived.\"slow.Q0_0\": '15 * scale' uses 'scale', which is not a sweep variable"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_a_bad_sweep_file_is_one_error_line_and_exit_2(tmp_path, capsys, case):
    params, extra, expected = BAD[case]
    path = write(tmp_path, f'name = "bad"\nscenario = "paper-ilrci"\n[parameters]\n{params}\n{extra}\n')
    out = tmp_path / "out"
    before = processes()
    assert main(["sweep", str(path), "--out", str(out)]) == 2
    lines = capsys.readouterr().err.splitlines()
    assert lines == [f"error: {path}: {lines[0].split(': ', 2)[2]}"] and expected in lines[0], lines
    assert not out.exists()
    assert processes() == before  # no worker, scheduler or forkserver was started


def test_a_missing_scenario_is_named(tmp_path, capsys):
    path = write(tmp_path, 'name = "bad"\nscenario = "paper-ilrc"\n[parameters]\n"fast.Rf" = [1.0]\n')
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [f"error: {path}: scenario: 'paper-ilrc': no such file, and no shipped scenario of that "
                   f"name (did you mean 'paper-ilrci', 'paper-ilrci-10ms'?) (flexrobot scenarios lists them)"]


# ---- a local cluster; rows against run_scenario --------------------------------------------------

LOCAL = """name = "local"
scenario = "paper-ilrci"
[set]
"experiment.stop_time" = 0.3
"output.interval" = 0.01
[parameters]
"experiment.step_size" = [0.001, 0.01]
"slow.boundary_layer" = [0.0, 0.05]
[[checks]]
name = "the 1 ms runs complete"
stat = "fraction"
where = "completed"
filter = { "experiment.step_size" = 0.001 }
min = 1.0
[[checks]]
name = "the 10 ms runs diverge"
stat = "count"
where = "diverged"
filter = { "experiment.step_size" = { min = 0.005 } }
min = 2
"""


def same(a, b) -> bool:
    return (a == b) or (isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b))



@pytest.mark.slow
def test_local_cluster_rows_equal_run_scenario_bit_for_bit(tmp_path):
    path = write(tmp_path, LOCAL)
    out = tmp_path / "out"
    table = run_sweep(path, workers=2, engine="direct", out_dir=out)
    sweep = load_sweep(path)
    assert list(table["run"]) == [0, 1, 2, 3]
    assert list(table.columns[:8]) == ["run", "experiment.step_size", "slow.boundary_layer", "completed",
                                       "passed", "stop_reason", "t_end", "wall_time_s"]
    for run, planned in zip(table.itertuples(index=False), plan(sweep)):
        s = run_scenario(sweep.scenario, planned.overrides, engine="direct", plots=False)
        row = table.iloc[run.run]
        assert row["completed"] == s["completed"] and row["stop_reason"] == s["stop_reason"]
        assert row["t_end"] == s["t_end"]
        for name, value in flatten(s["metrics"]).items():
            assert same(row[name], value), (run.run, name, row[name], value)
    assert list(table["outcome"][table["experiment.step_size"] == 0.01]) == ["diverged", "diverged"]
    info = json.loads((out / "sweep.json").read_text())
    assert [c["status"] for c in info["checks"]] == ["pass", "pass"] and info["passed"] is True
    assert info["counts"]["rows"] == 4 and info["counts"]["completed"] == 2 and info["status"] == "done"
    assert (out / "heatmap.png").stat().st_size > 0
    report = (out / "report.html").read_text()  # the sweep's page: its table and its plots, inline
    assert report.count("data:image/png;base64,") == sum(f.endswith(".png") for f in info["files"]) > 0
    assert "report.html" in info["files"] and info["name"] in report


def _loaded_kernels() -> tuple[int, set[str]]:
    """(this process's parent, the flexrobot kernels loaded in it)."""
    from numba.core.dispatcher import Dispatcher

    return os.getppid(), {f"{name}.{k}" for name, m in list(sys.modules.items()) if name.startswith("flexrobot.")
                          for k, obj in vars(m).items() if isinstance(obj, Dispatcher) and obj.overloads}


@pytest.mark.slow
def test_local_workers_are_forked_with_every_units_kernels_loaded():
    import psutil

    from flexrobot.sweeps.cluster import dask_client

    with dask_client(workers=2, dashboard=None) as client:
        found = client.run(_loaded_kernels)  # before any task: what each worker started with
    code = (f"import json, sys\nsys.path.insert(0, {str(Path(__file__).parent)!r})\n"
            "from test_sweeps import _loaded_kernels\nfrom flexrobot.contract.registry import units\n"
            "from flexrobot.cosim.components import warm_up\nwarm_up(units())\n"
            "print(json.dumps(sorted(_loaded_kernels()[1])))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr
    needed = set(json.loads(proc.stdout))  # what the units' first steps use, in a fresh process
    parents, kernels = zip(*found.values())
    forkserver = [p.pid for p in psutil.Process().children() if "multiprocessing.forkserver" in " ".join(p.cmdline())]
    assert len(found) == 2 and set(parents) == set(forkserver) and len(forkserver) == 1
    assert needed and all(needed <= k for k in kernels), [needed - k for k in kernels]


# ---- a scheduler and workers started here; one of them killed mid-sweep -----------------------------

@pytest.fixture
def scheduler(tmp_path):
    """(scheduler file, worker nanny processes) of a scheduler and two workers on 127.0.0.1."""
    file = tmp_path / "scheduler.json"
    dask = str(Path(sys.executable).with_name("dask"))
    procs = [subprocess.Popen([dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--dashboard-address",
                               "127.0.0.1:0", "--scheduler-file", str(file)],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    deadline = time.monotonic() + 60
    while not file.exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    worker = [dask, "worker", "--scheduler-file", str(file), "--host", "127.0.0.1", "--nthreads", "1",
              "--nworkers", "1", "--no-dashboard"]
    procs += [subprocess.Popen(worker, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) for _ in range(2)]
    try:
        yield file, procs[1:]
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()


def worker_child(nanny: subprocess.Popen, other_than: int | None = None):
    """The live worker process a nanny started (another than ``other_than``)."""
    import psutil

    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        children = [c for c in psutil.Process(nanny.pid).children()
                    if c.pid != other_than and c.status() != psutil.STATUS_ZOMBIE]
        if children:
            return children[0]
        time.sleep(0.2)
    raise AssertionError("the nanny started no worker")



@pytest.mark.slow
def test_scheduler_fmus_and_a_worker_killed_mid_sweep(tmp_path, scheduler, fmu_dir):
    file, nannies = scheduler
    path = write(tmp_path, """name = "remote"
scenario = "paper-ilrci"
[set]
"experiment.stop_time" = 0.5
[parameters]
"fast.Rf" = [90.0, 100.0, 110.0, 120.0, 130.0, 140.0, 150.0, 160.0]
""")
    out = tmp_path / "out"
    result = {}
    thread = threading.Thread(target=lambda: result.update(table=run_sweep(
        path, scheduler=str(file), workers=2, engine="fmpy", fmu_dir=fmu_dir, out_dir=out, plots=False)))
    thread.start()
    victim = worker_child(nannies[0])
    deadline = time.monotonic() + 120
    while rows_of(out / "runs.csv") < 1 and time.monotonic() < deadline:
        time.sleep(0.05)
    assert rows_of(out / "runs.csv") < 7, "the sweep ended before a worker could be killed"
    victim.send_signal(signal.SIGKILL)
    thread.join(timeout=300)
    table = result["table"]
    assert sorted(table["run"]) == list(range(8)) and bool(table["completed"].all())
    worker_child(nannies[0], other_than=victim.pid)  # the nanny replaced the killed worker
    assert table.attrs["workers"] == 2



def local_workers() -> list:
    """The live worker processes of this process's local clusters: those its forkserver forked."""
    import psutil

    servers = [c for c in psutil.Process().children() if "multiprocessing.forkserver" in " ".join(c.cmdline())]
    return [w for s in servers for w in s.children() if w.status() != psutil.STATUS_ZOMBIE]


@pytest.mark.slow
def test_a_run_whose_workers_die_is_a_failed_row_and_the_sweep_goes_on(tmp_path):
    import dask
    import distributed  # noqa: F401 - its configuration: dask.config.set below would otherwise
    # take the whole "distributed" section for its own and remove it when it ends

    path = write(tmp_path, """name = "dying"
scenario = "paper-ilrci"
[set]
"experiment.stop_time" = 0.5
[parameters]
"fast.Rf" = [90.0, 100.0, 110.0, 120.0, 130.0, 140.0]
""")
    out = tmp_path / "out"
    result = {}
    # no second chance: the run on the worker killed here is recorded at once, as one that
    # killed allowed-failures + 1 workers would be
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        thread = threading.Thread(target=lambda: result.update(table=run_sweep(
            path, workers=1, engine="direct", out_dir=out, plots=False)))
        thread.start()
        deadline = time.monotonic() + 120
        while rows_of(out / "runs.csv") < 1 and time.monotonic() < deadline:
            time.sleep(0.05)
        assert rows_of(out / "runs.csv") < 5, "the sweep ended before its worker could be killed"
        workers = local_workers()
        assert len(workers) == 1
        workers[0].kill()
        thread.join(timeout=300)
    table = result["table"]
    assert sorted(table["run"]) == list(range(6))
    # the run it was running, and the one Dask had already queued there (worker-saturation)
    lost = table[table["stop_reason"].str.startswith("worker lost: KilledWorker")]
    assert 1 <= len(lost) <= 2 and not lost["completed"].any() and set(lost["outcome"]) == {"failed"}
    assert int(table["completed"].sum()) == 6 - len(lost)


# ---- a sweep killed, then resumed ----------------------------------------------------------------

RESUMED = """name = "resumed"
scenario = "paper-ilrci"
[set]
"experiment.stop_time" = 1.5
[parameters]
"slow.Q0_0" = { normal = [10.0, 10.0] }
"fast.Rf" = { uniform = [90.0, 110.0] }
[design]
kind = "random"
samples = 10
seed = 3
"""



@pytest.mark.slow
def test_a_killed_sweep_resumes_with_every_run_once(tmp_path, capsys):
    path = write(tmp_path, RESUMED)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "flexrobot.cli", "sweep", str(path), "--workers", "1", "--engine",
           "direct", "--out", str(out), "--quiet"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    while rows_of(out / "runs.csv") < 3 and time.monotonic() < deadline:
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)  # the command and its local cluster
    proc.wait()
    before = (out / "runs.csv").read_text()
    assert 3 <= rows_of(out / "runs.csv") < 10
    assert main(["sweep", str(path), "--out", str(out)]) == 2  # not without --resume
    assert "--resume finishes it" in capsys.readouterr().err
    assert main(["sweep", str(path), "--workers", "1", "--engine", "direct", "--out", str(out), "--resume"]) == 0
    printed = capsys.readouterr().out
    after = (out / "runs.csv").read_text()
    kept = before[: before.rfind("\n") + 1]
    assert after.startswith(kept)
    runs = [int(line.split(",")[0]) for line in after.splitlines()[1:]]
    assert sorted(runs) == list(range(10))
    refused = [line for line in after.splitlines()[1:] if "below the minimum 0 declared for Q0_0" in line]
    assert refused and all(",false,false,error: ScenarioError:" in line and line.endswith(",failed") for line in refused)
    # the summary's counts add up, and "failed" means one thing: the outcome of a run with no result
    counts = json.loads((out / "sweep.json").read_text())["counts"]
    assert counts["completed"] + counts["stopped"] == sum(counts["outcomes"].values()) == counts["rows"] == 10
    assert counts["outcomes"]["failed"] == len(refused) <= counts["stopped"]
    assert f"{counts['completed']} completed and {counts['stopped']} stopped before their stop time" in printed
    assert f"failed {len(refused)} (failed: the run left no result)" in printed
    path.write_text(RESUMED.replace("seed = 3", "seed = 4"))
    capsys.readouterr()
    assert main(["sweep", str(path), "--engine", "direct", "--out", str(out), "--resume"]) == 2
    assert "holds a different sweep" in capsys.readouterr().err
