"""FMI 3.0 against FMI 2.0, and what the FMI 3.0 loader buys (run by hand).

    python bench/bench_fmi3.py [--repeat 5] [--quick]

1. the paper scenario (scenarios/paper-ilrci.toml, 20 s at 1 ms) through the FMI 2.0 and the FMI
   3.0 FMUs on our master: wall time per macro step, best of --repeat, interleaved;
2. the calls of one co-simulation step of the FMI 3.0 plant (fmi3SetFloat64 of the 3 torques,
   fmi3DoStep, fmi3GetFloat64 of the 20 states) through fmpy, with the loader and with
   pythonfmu3's own binary: us per step, best of --repeat;
3. the plant as Model Exchange: one fmi3SetContinuousStates + fmi3GetContinuousStateDerivatives
   through fmpy, with the loader and without; and fmpy's CVode over 1 s from a deformed start,
   per relative tolerance: wall time, the largest distance of q_0, q_1, q_2 to the plant's
   Co-Simulation (rk6, 1 ms) at 1 s, and the energy's relative drift.

4. process exits: --processes fresh processes each running the three FMI 3.0 FMUs (two
   Co-Simulation lifecycles each, the plant once as Model Exchange) in fmpy and exiting, with
   the loader and with pythonfmu3's own binary: how many ended abnormally (pythonfmu3 releases
   its interpreter state from an ELF destructor after the C++ runtime freed it).

5. ecos' command-line host (ecospy's binaries/ecos, a native host) on an SSP of the three FMI 3.0
   FMUs (paper-ilrci, 0.1 s), with an empty environment (but LD_LIBRARY_PATH, where libtbb may
   be): its CSV against our master's Jacobi run of the same SSP, and the FMUs' messages. Skipped
   where ecospy or its libtbb is missing.

``--quick`` runs 0.2 s of the scenario, few calls and one process each, once, and no ecos
(tests/test_bench.py).
"""

from __future__ import annotations

import argparse
import csv
import ctypes
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Model, FMU3Slave

from flexrobot import plant
from flexrobot.cosim import ensure_fmus
from flexrobot.robot import run_scenario
from flexrobot.cosim.build import build_fmus

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper-ilrci.toml"
MID = "FlexibleSpaceRobot"
DEFORMED = {"q_b_start": 0.01, "delta_11_start": 0.01, "delta_21_start": -0.005, "q_m1_start": 0.75,
            "dq_1_start": 0.1}  #: as tests/test_fmi3.py


def paper(stop_time, fmu3_dir=None):
    raw = tomllib.loads(PAPER.read_text())
    raw["experiment"]["stop_time"] = stop_time
    if fmu3_dir is not None:
        raw["components"] = {k: {**v, "fmu": str(fmu3_dir / f"{v['fmu']}.fmu")} for k, v in raw["components"].items()}
    return raw


def scenario_costs(fmu2_dir, fmu3_dir, stop_time, repeat):
    walls = {"FMI 2.0": [], "FMI 3.0": []}
    for _ in range(repeat):  # interleaved: both see the same machine load
        for label, source in (("FMI 2.0", paper(stop_time)), ("FMI 3.0", paper(stop_time, fmu3_dir))):
            s = run_scenario(source, fmu_dir=fmu2_dir, plots=False, checks=False)
            assert s["completed"], s["stop_reason"]
            walls[label].append(s["wall_time_s"] / s["steps"])
    return {k: min(v) for k, v in walls.items()}


def unzipped(fmu3_dir, mid: str, dest: Path, raw: bool) -> Path:
    """An FMU extracted; raw: with pythonfmu3's binary where the loader was."""
    folder = Path(extract(str(fmu3_dir / f"{mid}.fmu"), str(dest)))
    if raw:
        binaries = folder / "binaries" / "x86_64-linux"
        shutil.copy(binaries / f"{mid}.pythonfmu3.so", binaries / f"{mid}.so")
    return folder


def instance(folder, kind):
    folder = folder / MID
    md = read_model_description(str(folder))
    fmu = kind(guid=md.guid, unzipDirectory=str(folder), modelIdentifier=MID, instanceName="bench")
    fmu.instantiate()
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}


def best_us(fn, n, repeat):
    best = float("inf")
    for _ in range(repeat):
        start = time.perf_counter()
        for k in range(n):
            fn(k)
        best = min(best, (time.perf_counter() - start) / n)
    return best * 1e6


def step_costs(folders, n, repeat):
    out = {}
    for label, folder in folders.items():
        fmu, vr = instance(folder, FMU3Slave)
        ins = [vr[i] for i in plant.INPUT_NAMES]
        outs = [vr[s] for s in plant.STATE_NAMES]

        def step(k, fmu=fmu, ins=ins, outs=outs):
            fmu.setFloat64(ins, [0.1, 0.2, 0.3])
            fmu.doStep(k * 1e-3, 1e-3)
            fmu.getFloat64(outs)

        out[label] = best_us(step, n, repeat)
        fmu.terminate()
        fmu.freeInstance()
    return out


def rhs_costs(folders, n, repeat):
    out = {}
    x = (ctypes.c_double * 20)(*plant.INITIAL_STATE)
    dx = (ctypes.c_double * 20)()
    for label, folder in folders.items():
        fmu, _ = instance(folder, FMU3Model)
        fmu.enterContinuousTimeMode()

        def rhs(k, fmu=fmu):
            fmu.setContinuousStates(x, 20)
            fmu.getContinuousStateDerivatives(dx, 20)

        out[label] = best_us(rhs, n, repeat)
        fmu.terminate()
        fmu.freeInstance()
    return out


_LIFECYCLES = """
import sys, fmpy
import flexrobot.plant, flexrobot.controllers
for mid in ("FlexibleSpaceRobot", "SlowRLC", "FastLQR"):
    for _ in range(2):
        fmpy.simulate_fmu(f"{sys.argv[1]}/{mid}", fmi_type="CoSimulation", stop_time=0.05, step_size=1e-3,
                          output_interval=1e-3, logger=lambda *a: None)
fmpy.simulate_fmu(f"{sys.argv[1]}/FlexibleSpaceRobot", fmi_type="ModelExchange", solver="CVode",
                  stop_time=0.05, output_interval=1e-2)
print("lifecycles done")
"""


def exits(folders: dict, processes: int) -> dict:
    """label -> (abnormal exits, the last abnormal one's stderr tail) over fresh processes."""
    out = {}
    for label, folder in folders.items():
        bad, tail = 0, ""
        for _ in range(processes):
            proc = subprocess.run([sys.executable, "-c", _LIFECYCLES, str(folder)], capture_output=True,
                                  text=True, timeout=600)
            if proc.returncode != 0 or "lifecycles done" not in proc.stdout:
                bad += 1
                tail = f"exit status {proc.returncode}: {proc.stderr.strip().splitlines()[-1:]}"
        out[label] = (bad, tail)
    return out


def ecos_native(fmu3_dir: Path, tmp: Path) -> str:
    """Section 5: what ecos' command line computes on the FMI 3.0 SSP, against our master."""
    try:
        import ecospy
    except (ImportError, OSError) as exc:  # OSError: ecospy's library needs libtbb.so.12
        return f"   skipped: ecospy cannot load here ({exc})"
    from flexrobot import cli

    names = ["plant.q_0", "plant.delta_11", "slow.tau_0", "fast.tau_m1"]
    text = PAPER.read_text()
    for mid in ("FlexibleSpaceRobot", "SlowRLC", "FastLQR"):
        text = text.replace(f'fmu = "{mid}"', f'fmu = "{fmu3_dir / mid}.fmu"')
    (tmp / "paper3.toml").write_text(text)
    ssp = tmp / "paper3.ssp"
    cli.main(["export", str(tmp / "paper3.toml"), "--ssp", str(ssp), "--set", "experiment.stop_time=0.1"])
    ecos = tmp / "ecos"
    shutil.copy(Path(ecospy.__file__).parent / "binaries" / "ecos", ecos)  # pip drops the executable bit
    os.chmod(ecos, 0o755)
    env = {k: v for k, v in os.environ.items() if k == "LD_LIBRARY_PATH"}
    start = time.perf_counter()
    proc = subprocess.run([str(ecos), "simulate", "--path", str(ssp), "--stepSize", "0.001", "--stopTime", "0.1",
                           "--parameterSet", "default", "-l", "debug"], env=env, cwd=tmp, capture_output=True,
                          text=True, timeout=900)
    wall = time.perf_counter() - start
    if proc.returncode != 0:
        return f"   ecos ended with status {proc.returncode}: {(proc.stdout + proc.stderr).strip().splitlines()[-3:]}"
    with open(tmp / "paper3.csv") as f:
        rows = list(csv.DictReader(f, skipinitialspace=True))
    theirs = np.array([[float(r[n.replace(".", "::") + "[REAL]"]) for n in names] for r in rows])
    run_scenario(ssp, {"experiment.algorithm": "jacobi", "output.interval": 1e-3, "output.variables": names},
                 out_dir=tmp / "ours", plots=False)
    with open(tmp / "ours" / "results.csv") as f:
        ours = np.array([[float(r[n]) for n in names] for r in csv.DictReader(f)])
    failed = sorted({r["plant::fmu_failed[BOOL]"] for r in rows})
    messages = sorted(set(re.findall(r"\[(?:plant|slow|fast)\] (.*)", proc.stdout + proc.stderr)))
    return (f"   {len(rows)} steps in {wall:.1f} s wall; largest difference to our Jacobi master: "
            f"{np.abs(theirs - ours[:len(theirs)]).max():.1e} (ecos writes 6 decimals); plant fmu_failed: "
            f"{', '.join(failed)}\n" + "".join(f"   message: {m}\n" for m in messages))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--processes", type=int, default=15)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    repeat = 1 if args.quick else args.repeat
    stop_time, n = (0.2, 50) if args.quick else (20.0, 2000)
    with tempfile.TemporaryDirectory(prefix="bench_fmi3_") as tmp:
        tmp = Path(tmp)
        fmu2_dir = Path(ensure_fmus(tmp / "fmus2")[MID]).parent
        fmu3_dir = tmp / "fmus3"
        build_fmus(fmu3_dir, fmi="3")
        print(f"1. the paper scenario, {stop_time:g} s at 1 ms, our master (best of {repeat}):")
        for label, per_step in scenario_costs(fmu2_dir, fmu3_dir, stop_time, repeat).items():
            print(f"   {label} FMUs: {per_step * 1e6:7.1f} us per macro step")
        folders = {"with the loader": tmp / "loader", "pythonfmu3 alone": tmp / "raw"}
        for label, folder in folders.items():
            for mid in ("FlexibleSpaceRobot", "SlowRLC", "FastLQR"):
                unzipped(fmu3_dir, mid, folder / mid, folder.name == "raw")
        print(f"2. one co-simulation step of the FMI 3.0 plant through fmpy (set 3, doStep, get 20; {n} steps):")
        for label, us in step_costs(folders, n, repeat).items():
            print(f"   {label}: {us:7.1f} us")
        print("3. Model Exchange: setContinuousStates + getContinuousStateDerivatives through fmpy:")
        for label, us in rhs_costs(folders, n, repeat).items():
            print(f"   {label}: {us:7.1f} us")
        path, names = str(fmu3_dir / f"{MID}.fmu"), ["q_0", "q_1", "q_2", "E_total"]
        common = dict(stop_time=0.1 if args.quick else 1.0, output_interval=0.01, start_values=DEFORMED, output=names)
        cs = simulate_fmu(path, fmi_type="CoSimulation", step_size=1e-3, **common)
        for rtol in (1e-8, 1e-10, 1e-12):
            start = time.perf_counter()
            me = simulate_fmu(path, fmi_type="ModelExchange", solver="CVode", relative_tolerance=rtol, **common)
            wall = time.perf_counter() - start
            error = max(abs(me[n][-1] - cs[n][-1]) for n in names[:3])
            drift = np.abs(me["E_total"] - me["E_total"][0]).max() / me["E_total"][0]
            print(f"   CVode rtol {rtol:g} over {me['time'][-1]:g} s: {wall:5.2f} s wall, {error:.1e} rad from the "
                  f"Co-Simulation, energy drift {drift:.1e}")
        drift = np.abs(cs["E_total"] - cs["E_total"][0]).max() / cs["E_total"][0]
        print(f"   (the Co-Simulation's own energy drift: {drift:.1e})")
        processes = 1 if args.quick else args.processes
        print(f"4. {processes} fresh processes running the three FMI 3.0 FMUs in fmpy, then exiting:")
        for label, (bad, tail) in exits(folders, processes).items():
            print(f"   {label}: {bad} of {processes} ended abnormally{' (' + tail + ')' if bad else ''}")
        print("5. ecos' command-line host (native) on an SSP of the three FMI 3.0 FMUs, 0.1 s:")
        print("   skipped with --quick (a fresh process compiles the plant's kernels)" if args.quick
              else ecos_native(fmu3_dir, tmp).rstrip())


if __name__ == "__main__":
    main()
