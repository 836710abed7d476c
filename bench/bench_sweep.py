"""What a sweep costs: the whole ``flexrobot sweep`` command from a cold start on 1 and 2 workers,
and a run inside a sweep against the same run_scenario alone.

    python bench/bench_sweep.py                          # 8 runs of 3 s, fmpy, best of 3
    python bench/bench_sweep.py --engine direct --repeats 5
    python bench/bench_sweep.py --compare /path/to/other/checkout   # and that code's command, interleaved

**The command, cold**: ``python -m flexrobot.cli sweep FILE --workers N --engine E --quiet`` in a
fresh process, as a user types it (a local cluster, with its dashboard, plots and report), timed
from its start until it and its stderr are closed; its parts are sweep.json's ``phases_s``
(validation, preparation, cluster start, warm-up, runs, close, finish up to sweep.json), and the
rest is Python's start, the imports, the report page and the exit. Each repeat runs every
variant once (1 and 2 workers, and ``--compare``'s); the best of ``--repeats`` is shown.
``--compare DIR`` runs the command on another checkout's code (its packages put first on the path
of the fresh process), e.g. ``git worktree add ../base <commit>``.

**A run inside a sweep**: on a local cluster started and warmed before the clock (the same
cluster the command starts), ``run_sweep`` with ``scheduler=`` its address, no plots; its
``runs`` phase (the first submission to the last row) over the number of runs, against a plain
loop of the same runs with run_scenario in this process, interleaved, best of ``--repeats``. On a
shared machine the runs' own stepping (``wall_time_s``) changes speed from one measurement to the
next by more than what is compared, so the difference is also taken beyond it: what the sweep
spends per run beyond the stepping, minus what run_scenario alone spends beyond it (its own
set-up). The load average and the core count are printed with the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

SWEEP = """name = "bench-sweep"
scenario = "paper-ilrci"
[set]
"experiment.stop_time" = {stop}
[parameters]
"fast.Rf" = {values}
"""
PACKAGES = ("cli", "contract", "controllers", "cosim", "fmus", "plant", "robot", "scenarios", "sweeps", "visuals")
PHASES = ("validation", "preparation", "cluster", "warm_up", "runs", "close", "finish")


def checkout_path(source: Path, tmp: Path) -> str:
    """A folder to put first on PYTHONPATH so that ``flexrobot`` is imported from the checkout."""
    root = tmp / "checkout" / "flexrobot"
    root.mkdir(parents=True)
    for name in PACKAGES:
        (root / name).symlink_to(source.resolve() / name, target_is_directory=True)
    return str(root.parent)


def command(path: Path, workers: int, engine: str, out: Path, fmus: Path, pythonpath: str | None) -> dict:
    """The sweep command in a fresh process: its wall time, and sweep.json's phases (None for
    code that does not write them)."""
    shutil.rmtree(out, ignore_errors=True)
    env = dict(os.environ)
    if pythonpath:
        env["PYTHONPATH"] = pythonpath + os.pathsep + env.get("PYTHONPATH", "")
    cmd = [sys.executable, "-m", "flexrobot.cli", "sweep", str(path), "--workers", str(workers),
           "--engine", engine, "--out", str(out), "--fmu-dir", str(fmus), "--quiet"]
    start = time.perf_counter()
    proc = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr}")
    info = json.loads((out / "sweep.json").read_text())
    return {"wall": wall, "phases": info.get("phases_s"), "stepping": _stepping(out / "runs.csv")}


def _stepping(runs_csv: Path) -> float:
    import pandas as pd

    return float(pd.read_csv(runs_csv)["wall_time_s"].sum())


def cold(path: Path, engine: str, repeats: int, tmp: Path, compare: Path | None) -> dict:
    """variant -> best command of ``repeats`` (by wall time), the variants interleaved."""
    variants = {f"{n} worker{'s' * (n > 1)}": (n, tmp / "fmus", None) for n in (1, 2)}
    if compare is not None:
        other = checkout_path(compare, tmp)
        variants.update({f"{n} worker{'s' * (n > 1)}, --compare": (n, tmp / "fmus-compare", other) for n in (1, 2)})
    for n, fmus, pythonpath in variants.values():  # the FMUs built, the kernels compiled: not timed
        command(path, n, engine, tmp / "cold-first", fmus, pythonpath)
    best: dict = {}
    for r in range(repeats):
        for name, (n, fmus, pythonpath) in variants.items():
            result = command(path, n, engine, tmp / f"cold-{r}-{n}", fmus, pythonpath)
            if name not in best or result["wall"] < best[name]["wall"]:
                best[name] = result
    return best


def warm(path: Path, engine: str, repeats: int, tmp: Path) -> dict:
    """Best (by time) plain loop and sweeps on warmed local clusters of 1 and 2 workers, each
    {"time", "stepping", "phases"}, interleaved repeat by repeat."""
    from flexrobot.robot.run import run_scenario
    from flexrobot.sweeps import load_sweep, plan, run_sweep
    from flexrobot.sweeps.cluster import dask_client

    sweep = load_sweep(path)
    runs = plan(sweep)
    fmus = tmp / "fmus"
    run_scenario(sweep.scenario, runs[0].overrides, engine=engine, fmu_dir=fmus, plots=False)  # this process's warm-up

    def loop() -> dict:
        start = time.perf_counter()
        stepping = sum(run_scenario(sweep.scenario, r.overrides, engine=engine, fmu_dir=fmus, plots=False)["wall_time_s"]
                       for r in runs)
        return {"time": time.perf_counter() - start, "stepping": stepping}

    def swept(client, name: str) -> dict:
        table = run_sweep(path, scheduler=client.scheduler.address, engine=engine, out_dir=tmp / name,
                          fmu_dir=fmus, plots=False)
        assert bool(table["completed"].all()), table["stop_reason"]
        phases = table.attrs["phases_s"]
        return {"time": phases["runs"], "stepping": float(table["wall_time_s"].sum()), "phases": phases}

    best: dict = {}

    def keep(name: str, result: dict) -> None:
        if name not in best or result["time"] < best[name]["time"]:
            best[name] = result

    with dask_client(workers=1, dashboard=None) as one, dask_client(workers=2, dashboard=None) as two:
        swept(one, "warm-1"), swept(two, "warm-2")  # each worker's warm-up, and this process's
        for r in range(repeats):
            keep("loop", loop())
            keep("1 worker", swept(one, f"w1-{r}"))
            keep("2 workers", swept(two, f"w2-{r}"))
    return best


def report_cold(n: int, coldest: dict) -> None:
    print("the command from a cold start (a fresh process, a local cluster, plots and report):")
    for name, c in coldest.items():
        print(f"  {name:24s} {c['wall']:6.2f} s  ({n / c['wall']:.2f} runs/s; the runs' own stepping "
              f"{c['stepping']:.2f} s in all)")
        if c["phases"]:
            p = c["phases"]
            rest = c["wall"] - sum(p.values())
            print("      " + ", ".join(f"{k.replace('_', '-')} {p[k]:.2f}" for k in PHASES if k in p)
                  + f", Python's start, imports, report and exit {rest:.2f}")


def report_warm(n: int, warmest: dict) -> None:
    loop = warmest["loop"]
    print("a run inside a sweep (its runs phase, the cluster warmed before the clock) against run_scenario alone:")
    print(f"  plain loop of run_scenario: {1e3 * loop['time'] / n:7.1f} ms per run ({n / loop['time']:.2f} runs/s), "
          f"of which stepping {1e3 * loop['stepping'] / n:.1f} ms")
    for name, workers in (("1 worker", 1), ("2 workers", 2)):
        w = warmest[name]
        print(f"  sweep, {name + ':':20s} {1e3 * w['time'] / n:7.1f} ms per run ({n / w['time']:.2f} runs/s), "
              f"of which stepping {1e3 * w['stepping'] / n / workers:.1f} ms per worker")
    one = warmest["1 worker"]
    beyond = (one["time"] - one["stepping"]) / n - (loop["time"] - loop["stepping"]) / n
    print(f"  a run in a sweep (1 worker) costs {one['time'] / loop['time'] - 1:+.1%} against run_scenario alone; "
          f"beyond the stepping {1e3 * beyond:+.1f} ms per run ({beyond / (loop['time'] / n):+.1%} of a run alone)")
    fixed = {k: v for k, v in one["phases"].items() if k != "runs"}
    print("  run_sweep's fixed costs on that warm cluster (no plots): "
          + ", ".join(f"{k.replace('_', '-')} {v:.2f} s" for k, v in fixed.items()))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=8)
    ap.add_argument("--stop-time", type=float, default=3.0)
    ap.add_argument("--engine", choices=("fmpy", "direct"), default="fmpy")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--compare", type=Path, metavar="DIR",
                    help="also time the command on the code of this checkout (a folder with cli/, sweeps/, ...)")
    ap.add_argument("--skip-cold", action="store_true", help="only the runs inside a warm cluster")
    ap.add_argument("--skip-warm", action="store_true", help="only the command from a cold start")
    args = ap.parse_args()
    values = [100.0 + i for i in range(args.runs)]  # distinct runs of the same cost
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        tmp = Path(tmp)
        path = tmp / "sweep.toml"
        path.write_text(SWEEP.format(stop=args.stop_time, values=values))
        load = os.getloadavg()[0]
        coldest = {} if args.skip_cold else cold(path, args.engine, args.repeats, tmp, args.compare)
        warmest = {} if args.skip_warm else warm(path, args.engine, args.repeats, tmp)
        end = os.getloadavg()[0]
    print(f"{args.runs} runs of {args.stop_time:g} s of paper-ilrci, engine {args.engine}, best of {args.repeats} "
          f"(load average {load:.1f} at the start, {end:.1f} at the end; {os.cpu_count()} cores)")
    if coldest:
        report_cold(args.runs, coldest)
    if warmest:
        report_warm(args.runs, warmest)


if __name__ == "__main__":
    main()
