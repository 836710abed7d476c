"""Closed-loop and co-simulation benchmark (run by hand; the README's speed table comes from it).

    python bench/bench_cosim.py [--repeat 3] [--quick]

On the paper scenario (scenarios/paper-ilrci.toml: 20 s at a 1 ms step, 20 000 macro steps, the
default rk6 plant integrator) it prints:

1. the master's wall time (``summary["wall_time_s"]``, best of --repeat) in the direct engine (the
   three units in-process) and through the three FMUs on fmpy, per run and per macro step, and
   what the FMUs add per step;
2. where a macro step goes, per part (each component's inputs gathered from the bus, its step,
   which sets them, steps and writes its outputs into the bus (for an FMU one call into it), the
   finiteness check, the recording with its envelope), in both engines;
3. the master's own overhead per step, with do-nothing components of the same shape, wiring and
   recording;
4. libcosim (libcosimpy, in a fresh process) and our master side by side on the same FMUs: the
   scenario exported as SSP (Jacobi, as `flexrobot export --ssp` writes it) and run by each.

Before 1 and after 4 it prints the machine's speed of the moment: a compiled loop of cos and sin
(ns per pair, best of 5). On a shared machine it changes within an hour by more than the code's
changes do, and so do the figures above with it: it tells which runs to compare.

``--quick`` runs 0.2 s of simulated time, once, to check that the script works (tests/test_bench.py).
"""

from __future__ import annotations

import argparse
import importlib.util
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from numba import njit

from flexrobot.contract import catalogue
from flexrobot.cosim import Master, ensure_fmus, make_components
from flexrobot.robot import export_ssp, load_scenario, run_scenario

PAPER = Path(__file__).resolve().parents[1] / "scenarios" / "paper-ilrci.toml"
GOALS = {"direct": 0.2, "fmpy": 0.5}  #: s of master wall time for the 20 s paper scenario
ENGINES = {"direct": "direct", "fmpy": "FMUs (fmpy)"}
MARK = "libcosim-seconds"  #: the worker's line among what the FMUs print


@njit(cache=True)
def _trig_loop(n, a):
    s = 0.0
    for _ in range(n):
        a += 1e-9
        s += math.cos(a) + math.sin(a)
    return s


def machine_speed(when: str) -> None:
    """Print ns per cos + sin pair of a compiled loop, best of 5."""
    _trig_loop(10, 0.3)
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        _trig_loop(1_000_000, 0.3)
        best = min(best, time.perf_counter() - t)
    print(f"the machine's speed {when}: {best * 1e3:.1f} ns per cos + sin pair (a compiled loop, best of 5)")


def best_wall(source, overrides, engine, repeat, fmu_dir):
    """(best master wall time, macro steps) of running the scenario repeat times."""
    walls = []
    for _ in range(repeat):
        s = run_scenario(source, overrides, engine=engine, fmu_dir=fmu_dir, plots=False, checks=False)
        assert s["completed"], s["stop_reason"]
        walls.append(s["wall_time_s"])
    return min(walls), s["steps"]


def whole_runs(overrides, repeat, fmu_dir, full):
    """Section 1; returns {engine: seconds per step}."""
    print(f"1. the paper scenario ({PAPER.name}), master wall time, best of {repeat}")
    per_step = {}
    for engine, label in ENGINES.items():
        wall, steps = best_wall(PAPER, overrides, engine, repeat, fmu_dir)
        per_step[engine] = wall / steps
        goal = f"   (goal <= {GOALS[engine]} s)" if full else ""
        print(f"   {label:14s} {wall:7.3f} s  {wall / steps * 1e6:6.1f} us per step{goal}")
    added = (per_step["fmpy"] - per_step["direct"]) * 1e6
    print(f"   the three FMUs add {added:.1f} us per step ({added / 3:.1f} per FMU; goal <= 10 for all three)")
    return per_step


def _started(scenario, comps):
    """A master on the components, set up, wired and initialized as Master.run does it."""
    m = Master(comps, scenario.connections, algorithm=scenario.algorithm, order=scenario.order,
               record=scenario.record, record_every=scenario.record_every, envelope=scenario.envelope)
    for name in m.init_order:
        comps[name].setup(scenario.components[name].parameters, scenario.start_time, scenario.stop_time)
    m._wire()
    m._initialize(scenario.start_time)
    m._bind_steps()
    for obs in m.observers:
        obs.initialized(m, scenario.start_time)
    return m


def part_costs(scenario, comps, n_steps):
    """{part: us per step} of n_steps Gauss-Seidel macro steps, timed part by part."""
    m = _started(scenario, comps)
    clock, gather_into, bus, h = time.perf_counter_ns, m.gather, m.bus, scenario.step_size
    spent = {}
    for k in range(n_steps):
        t = scenario.start_time + k * h
        for name, (gather, inbuf, run, _) in zip(m.order, m.algorithm.ports):
            a = clock()
            if gather is not None:
                gather_into(bus, gather, inbuf)
            b = clock()
            run(t, h)
            c = clock()
            spent[f"{name} gather"] = spent.get(f"{name} gather", 0) + b - a
            spent[f"{name} step"] = spent.get(f"{name} step", 0) + c - b
        a = clock()
        m.check(t + h)
        b = clock()
        for obs in m.observers:
            obs.step_complete(m, k, t + h)
        c = clock()
        spent["check"] = spent.get("check", 0) + b - a
        spent["recording"] = spent.get("recording", 0) + c - b
    for comp in comps.values():
        comp.terminate()
    return {part: ns / n_steps / 1e3 for part, ns in spent.items()}


def parts(n_steps, fmu_dir):
    """Section 2."""
    scenario = load_scenario(PAPER, {"experiment.stop_time": n_steps * 1e-3})
    costs = {e: part_costs(scenario, make_components(scenario, e, fmu_dir), n_steps) for e in ENGINES}
    print(f"2. where a macro step goes, us per step over {n_steps} steps (timers add about 0.1 us per part)")
    print(f"   {'part':18s} {'direct':>8s} {'FMUs':>8s}")
    for part in costs["direct"]:
        print(f"   {part:18s} {costs['direct'][part]:8.2f} {costs['fmpy'][part]:8.2f}")
    print(f"   {'sum':18s} {sum(costs['direct'].values()):8.2f} {sum(costs['fmpy'].values()):8.2f}")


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

    def stepper(self):  # a step is one call, as for our units and FMUs
        return self.do_step

    def get(self, names):
        return [0.0] * len(names)

    def set(self, names, values):
        pass

    def terminate(self):
        pass


def master_overhead(overrides, repeat):
    """Section 3: seconds per step of the master alone, on the paper scenario's wiring, recording
    and envelope."""
    sc = load_scenario(PAPER, overrides)
    comps = {}
    for name, spec in sc.components.items():
        variables = catalogue(spec.fmu)
        comps[name] = Null(name, variables, any(v.depends_on_inputs for v in variables.values()))
    best = float("inf")
    for _ in range(repeat):
        m = Master(comps, sc.connections, record=sc.record, record_every=sc.record_every, envelope=sc.envelope)
        r = m.run(sc.start_time, sc.stop_time, sc.step_size, {})
        best = min(best, r.wall_time_s)
    print(f"3. the master's own overhead (do-nothing components, the same wiring and recording): "
          f"{best / sc.n_steps * 1e6:.2f} us per step (goal <= 2)")


def libcosim_worker(ssp: str, n_steps: int) -> None:
    """In a fresh process: libcosim runs the SSP; prints the seconds of its steps after the first
    (the first one initializes)."""
    from libcosimpy.CosimExecution import CosimExecution

    ex = CosimExecution.from_ssp_file(ssp_path=ssp)
    if not ex.step(1):
        raise SystemExit("libcosim: the first step failed")
    t = time.perf_counter()
    if not ex.step(n_steps - 1):
        raise SystemExit("libcosim: a step failed")
    print(f"{MARK} {time.perf_counter() - t!r}")


def side_by_side(overrides, repeat, fmu_dir):
    """Section 4."""
    print("4. libcosim and our master on the same FMUs (the scenario exported as SSP, Jacobi)")
    if importlib.util.find_spec("libcosimpy") is None:
        print("   skipped: libcosimpy is not installed (pip install libcosimpy)")
        return
    with tempfile.TemporaryDirectory() as tmp:
        ssp = Path(tmp) / "paper.ssp"
        export_ssp(PAPER, ssp, overrides=overrides, fmu_dir=fmu_dir, emit_warnings=False)
        ours, steps = best_wall(ssp, {}, "fmpy", repeat, fmu_dir)
        theirs = float("inf")
        for _ in range(repeat):
            out = subprocess.run([sys.executable, __file__, "--libcosim-worker", str(ssp), str(steps)],
                                 capture_output=True, text=True, check=True)
            seconds = next(line.split()[1] for line in out.stdout.splitlines() if line.startswith(MARK))
            theirs = min(theirs, float(seconds) / (steps - 1))
    ours /= steps
    print(f"   libcosim {theirs * 1e6:8.1f} us per step")
    print(f"   ours     {ours * 1e6:8.1f} us per step: {theirs / ours:.1f}x faster (goal >= 5x)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--quick", action="store_true", help="0.2 s of simulated time, once")
    parser.add_argument("--libcosim-worker", nargs=2, metavar=("SSP", "STEPS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.libcosim_worker:
        return libcosim_worker(args.libcosim_worker[0], int(args.libcosim_worker[1]))
    repeat = 1 if args.quick else args.repeat
    overrides = {"experiment.stop_time": 0.2} if args.quick else {}
    fmu_dir = Path("build/fmus")
    ensure_fmus(fmu_dir)
    run_scenario(PAPER, {"experiment.stop_time": 0.1}, engine="direct", plots=False)  # compile, warm caches
    machine_speed("before")
    whole_runs(overrides, repeat, fmu_dir, full=not args.quick)
    parts(200 if args.quick else 5000, fmu_dir)
    master_overhead(overrides, repeat)
    side_by_side(overrides, repeat, fmu_dir)
    machine_speed("after")


if __name__ == "__main__":
    main()
