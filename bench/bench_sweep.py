"""Throughput of a sweep on 1 and 2 Dask workers, and what the sweep adds per run.

    python bench/bench_sweep.py                      # 16 runs of 5 s, fmpy, best of 3
    python bench/bench_sweep.py --engine direct --repeats 5

Each worker count gets its own local cluster, started and warmed up (compiled kernels, extracted
FMUs) before the clock starts, then ``run_sweep`` on it is timed (validation, FMU check, warm-up
plugin, submission, runs.csv, checks; no plots) with the best of ``--repeats``. The per-run
overhead of the sweep is what it spends beyond the master's own stepping (the runs'
``wall_time_s``) on 1 worker, minus what a plain loop of run_scenario in this process spends
beyond it (run_scenario's own set-up: scenario, FMU instances, metrics), over the number of runs:
subtracting the stepping makes it insensitive to the runs' speed, which other work on a shared
machine changes from one measurement to the next (the plain difference of wall times is
printed too). Compare the runs' mean stepping time on 1 and 2 workers to see that slowdown.
"""

from __future__ import annotations

import argparse
import os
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


def timed_sweep(path: Path, address: str, engine: str, out: Path) -> tuple[float, float]:
    """(wall time of run_sweep, sum of the runs' master wall times)."""
    from flexrobot.sweeps import run_sweep

    start = time.perf_counter()
    table = run_sweep(path, scheduler=address, engine=engine, out_dir=out, plots=False)
    wall = time.perf_counter() - start
    assert bool(table["completed"].all()), table["stop_reason"]
    return wall, float(table["wall_time_s"].sum())


def on_cluster(n_workers: int, path: Path, engine: str, repeats: int, tmp: Path) -> tuple[float, float]:
    """Best (wall, sum of run wall times) of ``repeats`` sweeps on a warmed local cluster."""
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=n_workers, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None) as cluster, Client(cluster):
        timed_sweep(path, cluster.scheduler_address, engine, tmp / f"warm-{n_workers}")
        best = min(timed_sweep(path, cluster.scheduler_address, engine, tmp / f"w{n_workers}-{r}")
                   for r in range(repeats))
    return best


def plain_loop(path: Path, engine: str, repeats: int) -> tuple[float, float]:
    """Best (time, sum of the runs' master wall times) of the same runs, one after the other,
    with run_scenario in this process."""
    from flexrobot.robot.run import run_scenario
    from flexrobot.sweeps import load_sweep, plan

    sweep = load_sweep(path)
    runs = plan(sweep)
    run_scenario(sweep.scenario, runs[0].overrides, engine=engine, plots=False)  # warm-up
    best = (float("inf"), 0.0)
    for _ in range(repeats):
        start = time.perf_counter()
        stepping = sum(run_scenario(sweep.scenario, r.overrides, engine=engine, plots=False)["wall_time_s"]
                       for r in runs)
        best = min(best, (time.perf_counter() - start, stepping))
    return best


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--stop-time", type=float, default=5.0)
    ap.add_argument("--engine", choices=("fmpy", "direct"), default="fmpy")
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    values = [100.0 + i for i in range(args.runs)]  # distinct runs of the same cost
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        tmp = Path(tmp)
        path = tmp / "sweep.toml"
        path.write_text(SWEEP.format(stop=args.stop_time, values=values))
        load = os.getloadavg()[0]
        loop, loop_steps = plain_loop(path, args.engine, args.repeats)
        (w1, runs1), (w2, runs2) = (on_cluster(n, path, args.engine, args.repeats, tmp) for n in (1, 2))
    n = args.runs
    print(f"{n} runs of {args.stop_time:g} s, paper-ilrci, engine {args.engine}, best of {args.repeats} "
          f"(load average {load:.1f} at the start, {os.getloadavg()[0]:.1f} at the end, {os.cpu_count()} cores)")
    print(f"  plain loop of run_scenario:  {loop:7.2f} s  ({n / loop:.2f} runs/s)")
    print(f"  sweep, 1 worker:             {w1:7.2f} s  ({n / w1:.2f} runs/s)")
    print(f"  sweep, 2 workers:            {w2:7.2f} s  ({n / w2:.2f} runs/s, {w1 / w2:.2f}x 1 worker)")
    print(f"  a run's own stepping (wall_time_s), mean: {runs1 / n:.3f} s on 1 worker, {runs2 / n:.3f} s on 2; "
          f"workers stepping {runs1 / w1:.0%} / {runs2 / (2 * w2):.0%} of the sweep's time")
    print(f"  per run beyond the master's stepping: {1e3 * (w1 - runs1) / n:5.1f} ms in the sweep (1 worker), "
          f"{1e3 * (loop - loop_steps) / n:5.1f} ms in the plain loop (run_scenario's own set-up)")
    print(f"  overhead per run of the sweep over run_scenario: {1e3 * ((w1 - runs1) - (loop - loop_steps)) / n:5.1f} ms "
          f"(the difference; the plain difference of wall times: {1e3 * (w1 - loop) / n:.1f} ms)")


if __name__ == "__main__":
    main()
