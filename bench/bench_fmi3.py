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

``--quick`` runs 0.2 s of the scenario and few calls, once (tests/test_bench.py).
"""

from __future__ import annotations

import argparse
import ctypes
import shutil
import tempfile
import time
import tomllib
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi3 import FMU3Model, FMU3Slave

from flexrobot import plant
from flexrobot.cosim import ensure_fmus, run_scenario
from flexrobot.cosim.build3 import build_fmus3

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


def unzipped(fmu3_dir, dest: Path, raw: bool) -> Path:
    """The plant FMU extracted; raw: with pythonfmu3's binary where the loader was."""
    folder = Path(extract(str(fmu3_dir / f"{MID}.fmu"), str(dest)))
    if raw:
        binaries = folder / "binaries" / "x86_64-linux"
        shutil.copy(binaries / f"{MID}.pythonfmu3.so", binaries / f"{MID}.so")
    return folder


def instance(folder, kind):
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


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args()
    repeat = 1 if args.quick else args.repeat
    stop_time, n = (0.2, 50) if args.quick else (20.0, 2000)
    with tempfile.TemporaryDirectory(prefix="bench_fmi3_") as tmp:
        tmp = Path(tmp)
        fmu2_dir = Path(ensure_fmus(tmp / "fmus2")[MID]).parent
        fmu3_dir = tmp / "fmus3"
        build_fmus3(fmu3_dir)
        print(f"1. the paper scenario, {stop_time:g} s at 1 ms, our master (best of {repeat}):")
        for label, per_step in scenario_costs(fmu2_dir, fmu3_dir, stop_time, repeat).items():
            print(f"   {label} FMUs: {per_step * 1e6:7.1f} us per macro step")
        folders = {"with the loader": unzipped(fmu3_dir, tmp / "loader", False),
                   "pythonfmu3 alone": unzipped(fmu3_dir, tmp / "raw", True)}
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


if __name__ == "__main__":
    main()
