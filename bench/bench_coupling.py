"""What iterative coupling buys on a stiff loop, and what it costs (run by hand; docs/master.md).

    python bench/bench_coupling.py

The three-part control loop of tests/test_coupling.py, built from the toy FMUs (no output
dependencies declared, so a feedthrough cycle): ctrl (u = a y_s + b), plant (y' = g u, exact over
a step) and sensor (y_s = y), g = 1.5, b = -a / 2, y(0) = 0.3, h = 10 ms, 2 s. The loop gain per
step g h a sets the stiffness; the exact motion is y = 0.5 + (y0 - 0.5) exp(g a t). For each gain
it prints, per coupling, the largest error against the exact motion (or "diverged"), the
repetitions per step and the master's wall time.
"""

import math
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

from flexrobot.contract import FlexrobotWarning
from flexrobot.robot import run_scenario

ROOT = Path(__file__).resolve().parents[1]
G, Y0, H, T_END = 1.5, 0.3, 0.01, 2.0
COUPLINGS = {
    "Jacobi": {"algorithm": "jacobi"},
    "Gauss-Seidel (sensor, ctrl, plant)": {"order": ["sensor", "ctrl", "plant"]},
    "iterated Gauss-Seidel (tol 1e-10)": {"order": ["sensor", "ctrl", "plant"], "iterations": 200, "tolerance": 1e-10},
    "iterated Jacobi (tol 1e-10)": {"algorithm": "jacobi", "iterations": 600, "tolerance": 1e-10},
}


def build_toys(dest: Path) -> dict:
    subprocess.run([sys.executable, str(ROOT / "tests" / "toy_fmus" / "build_toys.py"), str(dest)],
                   check=True, capture_output=True, text=True)
    return {name: dest / f"{name}.fmu" for name in ("Affine", "Plant")}


def loop(toys, a, experiment):
    return {"name": "stiff-loop", "experiment": {"stop_time": T_END, "step_size": H, **experiment},
            "components": {"ctrl": {"fmu": str(toys["Affine"]), "parameters": {"a": a, "b": -a / 2}},
                           "plant": {"fmu": str(toys["Plant"]), "parameters": {"g": G, "y0": Y0}},
                           "sensor": {"fmu": str(toys["Affine"]), "parameters": {"a": 1.0, "b": 0.0}}},
            "connections": [{"from": "sensor.y", "to": "ctrl.u"}, {"from": "ctrl.y", "to": "plant.u"},
                            {"from": "plant.y", "to": "sensor.u"}],
            "output": {"variables": ["plant.y"]}}


def main():
    with tempfile.TemporaryDirectory() as tmp:
        toys = build_toys(Path(tmp) / "toys")
        print(f"{'g h a':>6s}  {'coupling':36s} {'max |y - exact|':>16s} {'repetitions/step':>17s} {'wall (s)':>9s}")
        for gha in (-0.2, -0.5, -0.75, -0.9):
            a = gha / (G * H)
            for name, experiment in COUPLINGS.items():
                out = Path(tmp) / "run"
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", FlexrobotWarning)
                    start = time.perf_counter()
                    s = run_scenario(loop(toys, a, experiment), out_dir=out, plots=False)
                    wall = time.perf_counter() - start
                table = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)
                t, y = table[:, 0], table[:, 1]
                exact = 0.5 + (Y0 - 0.5) * np.exp(G * a * t)
                err = np.abs(y - exact).max()
                diverged = not s["completed"] or not math.isfinite(err) or err > 10
                reps = s["coupling"].get("iterations", {}).get("mean", 1.0)
                print(f"{gha:6.2f}  {name:36s} {'diverged' if diverged else f'{err:16.3g}':>16s} "
                      f"{reps:17.1f} {wall:9.3f}")


if __name__ == "__main__":
    main()
