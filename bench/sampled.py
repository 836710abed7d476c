"""The sampled-data study (issues 16 and 9): the loop designed for its step, and under a Jacobi
master. Prints every number of the sections "Designed for the sample rate" and "Under a Jacobi
master" of docs/reproduction.md.

    python bench/sampled.py                 # everything (a few minutes, one process)
    python bench/sampled.py --only steps    # some experiments (see EXPERIMENTS)

Linear figures come from the one-step map of the whole sampled loop
(flexrobot.controllers.loopmap: plant by rk4 with 0.25 ms substeps, linearized about rest at the
target); nonlinear runs are the scenario files in the direct engine (dopri5, as shipped).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

from flexrobot.controllers.loopmap import loop_growth
from flexrobot.robot.paper import closed_loop
from flexrobot.robot import run_scenario

SCENARIOS = Path(__file__).resolve().parent.parent / "scenarios"

#: the paper's design as in scenarios/paper-ilrci.toml (continuous LQRs, literal sgn)
PAPER_SLOW = {"Qs_ddelta": 300.0}
PAPER_FAST = {"Qf_joint": 1000.0, "Qf_djoint": 1.0, "Qf_base": 1.0, "Qf_dbase": 1.0, "Rf": 100.0}
#: scenarios/ours.toml: the paper's design with a boundary layer of 0.05
OURS_SLOW = {**PAPER_SLOW, "boundary_layer": 0.05}
#: scenarios/ours-10ms.toml without its design step (set by designed())
RC_TENTH = {"Q0_0": 1.5, "Q0_1": 4.0, "Q0_2": 2.5, "Qk_0": 2.0, "Qk_1": 2.0, "Qk_2": 2.0}
SAMPLED_SLOW = {"Qs_ddelta": 300.0, "boundary_layer": 0.2, **RC_TENTH, "anti_windup": True}
SAMPLED_FAST = {"Qf_base": 1.0e4, "Qf_dbase": 1.0e4, "Qf_joint": 100.0, "Qf_djoint": 1.0e4, "Rf": 100.0}
#: a Jacobi host: fast output 1 step late, slow -> fast -> plant 2 steps (per step of delay d)
JACOBI = {"experiment.algorithm": "jacobi"}


def designed(h, slow=SAMPLED_SLOW, fast=SAMPLED_FAST):
    """Our sampled design for the step h: (slow, fast) start values."""
    return {**slow, "design_step": h}, {**fast, "design_step": h}


def compensated(d, slow, fast):
    """The start values with the delay compensation for a host delaying every output d steps."""
    return {**slow, "input_delay": 2 * d}, {**fast, "input_delay": d}


def fmt(v, digits=2):
    return "[" + ", ".join(f"{x:.{digits}g}" for x in np.atleast_1d(v)) + "]"


def g(h, slow, fast, delay=0):
    r = loop_growth(h, slow, fast, delay=delay)
    return r


def gtxt(r):
    return f"{r.rate:+.3g} 1/s at {r.frequency:.0f} rad/s (rho {r.radius:.4g})"


STEPS = (5e-4, 1e-3, 2e-3, 3e-3, 5e-3, 7e-3, 1e-2, 1.2e-2, 1.5e-2, 2e-2)


def exp_steps(quick=False):
    """Growth of the linearized loop against the step: the paper's design (continuous LQRs, at any
    step) and ours (designed for each step), constant target."""
    print("\n== growth rate of the linearized sampled loop vs the step (Gauss-Seidel) ==")
    print("  h (ms) | paper (paper-ilrci.toml) | ours.toml (BL 0.05) | ours, designed for h | ours, RC off")
    largest = None
    for h in STEPS:
        sl, fa = designed(h)
        rows = [g(h, PAPER_SLOW, PAPER_FAST), g(h, OURS_SLOW, PAPER_FAST), g(h, sl, fa),
                g(h, {**sl, "enable_rc": False}, fa)]
        if rows[2].stable:
            largest = h
        print(f"  {h * 1e3:5.1f} | " + " | ".join(gtxt(r) for r in rows), flush=True)
    print(f"  largest step of the grid at which ours (designed for it) is stable: {largest * 1e3:g} ms")
    # what limits the step beyond 10 ms: the paper's RC gains at 10 ms, whatever the fast weights
    h = 1e-2
    for name, extra in (("paper's RC gains", {f"Q0_{i}": q for i, q in enumerate((15.0, 40.0, 25.0))}
                         | {f"Qk_{i}": 20.0 for i in range(3)}),
                        ("RC gains x 0.2", {f"Q0_{i}": 0.2 * q for i, q in enumerate((15.0, 40.0, 25.0))}
                         | {f"Qk_{i}": 4.0 for i in range(3)}),
                        ("boundary layer 0.05", {"boundary_layer": 0.05}),
                        ("virtual force by the continuous LQR", {"design_step": 0.0})):
        sl, fa = designed(h)
        worst = max((g(h, {**sl, **extra}, {**fa, **fw}) for fw in FAST_GRID), key=lambda r: r.rate)
        best = min((g(h, {**sl, **extra}, {**fa, **fw}) for fw in FAST_GRID), key=lambda r: r.rate)
        print(f"  10 ms, ours with {name}: over {len(FAST_GRID)} fast weightings best {gtxt(best)}, "
              f"worst {gtxt(worst)}", flush=True)
    # the compensation K_c once the fast LQR is designed on the sampled model with it inside
    for kc in (10.0, 30.0, 104.0, 300.0):
        sl, fa = designed(h)
        k = {"Kc_1": kc, "Kc_2": kc}
        print(f"  10 ms, ours with K_c = {kc:g} (both joints, slow model too): "
              f"{gtxt(g(h, {**sl, **k}, {**fa, **k}))}", flush=True)


#: fast weightings (with Rf = 100) tried in the ablations at 10 ms
FAST_GRID = [{"Qf_base": qb, "Qf_dbase": qb, "Qf_joint": qj, "Qf_djoint": qdj}
             for qb in (1.0, 1e4) for qj, qdj in ((100.0, 1e4), (1e4, 1e6), (1.0, 1e4))]


def summary_row(s):
    m = s["metrics"]
    d = m.get("rms_deformation", {})
    return (f"completed {s['completed']} (t_end {s['t_end']:g} s); final e {fmt(m.get('final_error', []))} rad, "
            f"RMS e second half {fmt(m.get('rms_error_second_half', []))}; RMS q_b {d.get('q_b', np.nan):.2g} m, "
            f"sigma {fmt([d.get('sigma_1', np.nan), d.get('sigma_2', np.nan)])} rad, delta "
            f"{fmt([d.get(k, np.nan) for k in ('delta_11', 'delta_12', 'delta_21', 'delta_22')])} m; "
            f"peak tau_m {fmt(m.get('peak_tau_m', []), 3)} N.m; checks "
            f"{'pass' if s['passed'] else 'FAIL: ' + ', '.join(c['name'] for c in s['checks'] if not c['passed'])}")


def windows(slow, fast, h, t_end=20.0):
    """max |e| and RMS of q_b, sigma, delta over [10, 20] s of a direct closed loop (dopri5)."""
    rec = ([f"plant.q_{i}" for i in "012"] + [f"slow.qd_{i}" for i in "012"]
           + ["plant.q_b", "plant.sigma_1", "plant.sigma_2", "plant.delta_11", "plant.delta_12",
              "plant.delta_21", "plant.delta_22"])
    r = closed_loop(t_end=t_end, h=h, plant={"integrator": "dopri5"}, slow=slow, fast=fast, record=rec,
                    record_every=max(1, round(0.01 / h)))
    A, t = r.array(), np.asarray(r.times)
    col = {c.split(".")[1]: A[:, i] for i, c in enumerate(r.columns)}
    m = t >= 10.0
    e = np.column_stack([col[f"qd_{i}"][m] - col[f"q_{i}"][m] for i in "012"])
    rms = lambda n: float(np.sqrt(np.mean(col[n][m] ** 2)))  # noqa: E731
    return (f"max |e| 10-20 s {fmt(np.abs(e).max(0))} rad; RMS 10-20 s q_b {rms('q_b'):.2g} m, sigma "
            f"{fmt([rms('sigma_1'), rms('sigma_2')])} rad, delta "
            f"{fmt([rms(n) for n in ('delta_11', 'delta_12', 'delta_21', 'delta_22')])} m")


def exp_10ms(quick=False):
    """What the 10 ms design achieves and costs, against the 1 ms scenarios (nonlinear runs)."""
    print("\n== ours at 10 ms against the 1 ms results (direct engine, dopri5, 20 s) ==")
    for name in ("ours-10ms", "paper-ilrci", "ours"):
        s = run_scenario(SCENARIOS / f"{name}.toml", engine="direct", plots=False)
        print(f"  {name}.toml: {summary_row(s)}", flush=True)
    cases = [("ours-10ms settings at 10 ms", 1e-2, *designed(1e-2)),
             ("the same design at 1 ms (designed for 1 ms)", 1e-3, *designed(1e-3)),
             ("ours-10ms settings, RC off, at 10 ms", 1e-2, *designed(1e-2, {**SAMPLED_SLOW, "enable_rc": False})),
             ("paper-ilrci.toml at 1 ms", 1e-3, PAPER_SLOW, PAPER_FAST),
             ("ours.toml at 1 ms", 1e-3, OURS_SLOW, PAPER_FAST)]
    for name, h, sl, fa in cases:
        print(f"  {name}: {windows(sl, fa, h)}", flush=True)


def exp_jacobi(quick=False):
    """The scenarios under a Jacobi master, without and with the delay compensation."""
    print("\n== Jacobi master (direct engine, dopri5, 20 s) ==")
    comp = {"fast.input_delay": 1, "slow.input_delay": 2}
    for name in ("paper-ilrci", "ours", "periodic", "ours-10ms"):
        for label, ov in (("Gauss-Seidel", {}), ("Jacobi", JACOBI), ("Jacobi + compensation", {**JACOBI, **comp})):
            s = run_scenario(SCENARIOS / f"{name}.toml", ov, engine="direct", plots=False)
            print(f"  {name}, {label}: {summary_row(s)}", flush=True)


def exp_margins(quick=False):
    """Delay and step margins of the linearized loop: every controller output d steps late
    (d = 1: Jacobi), with and without the compensation (input_delay = d fast, 2 d slow)."""
    print("\n== delay margin at h = 1 ms (paper-ilrci.toml and ours.toml settings) ==")
    for name, sl in (("paper-ilrci", PAPER_SLOW), ("ours", OURS_SLOW)):
        for d in range(0, 5 if quick else 7):
            plain = g(1e-3, sl, PAPER_FAST, d)
            comp = g(1e-3, *compensated(d, sl, PAPER_FAST), d)
            print(f"  {name}, delay {d} steps: without {gtxt(plain)}; with {gtxt(comp)}", flush=True)
    print("\n== Jacobi (delay 1) at 1 ms, one unit compensated ==")
    for name, sl in (("paper-ilrci", PAPER_SLOW), ("ours", OURS_SLOW)):
        fast_only = g(1e-3, sl, {**PAPER_FAST, "input_delay": 1}, 1)
        slow_only = g(1e-3, {**sl, "input_delay": 2}, PAPER_FAST, 1)
        print(f"  {name}: fast only {gtxt(fast_only)}; slow only {gtxt(slow_only)}", flush=True)
    print("\n== step margin under Jacobi (delay 1), with the compensation ==")
    for name, sl in (("paper-ilrci", PAPER_SLOW), ("ours", OURS_SLOW)):
        for h in (5e-4, 1e-3, 1.5e-3, 2e-3, 3e-3, 5e-3):
            plain = g(h, sl, PAPER_FAST, 1)
            comp = g(h, *compensated(1, sl, PAPER_FAST), 1)
            print(f"  {name}, h = {h * 1e3:g} ms: without {gtxt(plain)}; with {gtxt(comp)}", flush=True)
    print("\n== ours designed for h, under Jacobi with the compensation ==")
    for h in (1e-3, 2e-3, 5e-3, 1e-2):
        sl, fa = designed(h)
        for d in (1, 2):
            print(f"  h = {h * 1e3:g} ms, delay {d}: without {gtxt(g(h, sl, fa, d))}; with "
                  f"{gtxt(g(h, *compensated(d, sl, fa), d))}", flush=True)


EXPERIMENTS = {"steps": exp_steps, "10ms": exp_10ms, "jacobi": exp_jacobi, "margins": exp_margins}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", nargs="*", choices=list(EXPERIMENTS))
    a = ap.parse_args(argv)
    wall = time.perf_counter()
    for key in a.only or EXPERIMENTS:
        EXPERIMENTS[key](a.quick)
    print(f"\n(total {time.perf_counter() - wall:.0f} s)")


if __name__ == "__main__":
    sys.exit(main())
