"""Closed-loop and co-simulation benchmark (run by hand, not in CI).

    python bench/bench_cosim.py [--repeat 3]

For the paper scenario (scenarios/paper-ilrci.toml: 20 s at a 1 ms step, 20 000 macro steps)
it prints the wall time of the master loop (``summary["wall_time_s"]``, best of --repeat) in the
direct engine (the three units in-process) and through the three FMUs on fmpy, for both plant
integrators; the cost of one macro step and what the FMUs add per step and per FMU; and the
master's own overhead per step, measured with do-nothing components of the same shape.
"""

import argparse
import time
from pathlib import Path

import numpy as np

from flexrobot.contract import catalogue
from flexrobot.cosim import Master, ensure_fmus, load_scenario, run_scenario

PAPER = Path(__file__).parents[1] / "scenarios" / "paper-ilrci.toml"


def best_wall(engine, overrides, repeat, fmu_dir):
    walls = []
    for _ in range(repeat):
        s = run_scenario(PAPER, overrides, engine=engine, fmu_dir=fmu_dir, plots=False)
        assert s["completed"], s["stop_reason"]
        walls.append(s["wall_time_s"])
    return min(walls), s["steps"]


class Null:
    """A component that does nothing, with the variables of a real one."""

    def __init__(self, name, variables, sampler):
        self.name, self.variables, self.is_sampler = name, variables, sampler

    def setup(self, start_values, t0, t_end):
        pass

    def bind(self, inputs, outputs, out):
        return np.zeros(len(inputs))

    def push_inputs(self):
        pass

    def pull_outputs(self):
        pass

    def exit_initialization(self):
        pass

    def do_step(self, t, h):
        pass

    def get(self, names):
        return [0.0] * len(names)

    def set(self, names, values):
        pass

    def terminate(self):
        pass


def master_overhead(repeat):
    """Seconds per step of the master alone, on the paper scenario's wiring and recording."""
    sc = load_scenario(PAPER)
    comps = {}
    for name, spec in sc.components.items():
        variables = catalogue(spec.fmu)
        sampler = any(v.depends_on_inputs for v in variables.values())
        comps[name] = Null(name, variables, sampler)
    best = float("inf")
    for _ in range(repeat):
        m = Master(comps, sc.connections, record=sc.record, record_every=sc.record_every)
        t = time.perf_counter()
        m.run(sc.start_time, sc.stop_time, sc.step_size, {})
        best = min(best, time.perf_counter() - t)
    return best / sc.n_steps


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    fmu_dir = Path("build/fmus")
    ensure_fmus(fmu_dir)
    run_scenario(PAPER, {"experiment.stop_time": 0.1}, engine="direct", plots=False)  # warm the caches
    print(f"paper scenario: {PAPER.name}, best of {args.repeat}, wall time of the master loop")
    print(f"{'plant integrator':18s} {'direct':>9s} {'FMUs':>9s} {'FMUs/direct':>12s} {'direct us/step':>15s} {'FMUs add us/step':>17s}")
    for integrator in ("rk4", "dopri5"):
        ov = {"plant.integrator": integrator}
        direct, steps = best_wall("direct", ov, args.repeat, fmu_dir)
        fmus, _ = best_wall("fmpy", ov, args.repeat, fmu_dir)
        added = (fmus - direct) / steps * 1e6
        print(f"{integrator:18s} {direct:8.2f}s {fmus:8.2f}s {fmus / direct:12.2f} "
              f"{direct / steps * 1e6:15.1f} {added:10.1f} ({added / 3:.1f} per FMU)")
    print(f"master overhead (do-nothing components, same wiring and recording): "
          f"{master_overhead(args.repeat) * 1e6:.1f} us per step")


if __name__ == "__main__":
    main()
