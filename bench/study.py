"""The study of the paper's claims (section 4) with our implementation: reruns every experiment
and prints the table of docs/reproduction.md.

    python bench/study.py              # everything (several minutes, one process)
    python bench/study.py --quick      # the search grids reduced
    python bench/study.py --only 2 3   # some experiments only (see EXPERIMENTS)

Not run in CI; tests/test_claims.py asserts the findings on short horizons.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, field

import numpy as np

from flexrobot.controllers.slow import input_bound
from flexrobot.controllers.units import SlowUnit
from flexrobot.robot.paper import closed_loop

Q = ("q_0", "q_1", "q_2")
DELTA = ("delta_11", "delta_12", "delta_21", "delta_22")
SIGMA = ("sigma_1", "sigma_2")
RECORD = (["plant." + n for n in ("q_b",) + Q + DELTA + SIGMA]
          + ["slow." + n for n in ("tau_0", "tau_ns1", "tau_ns2", "qd_0", "qd_1", "qd_2",
                                   "u_rc_0", "u_rc_1", "u_rc_2")]
          + ["fast." + n for n in ("tau_m1", "tau_m2", "tau_nf1", "tau_nf2")])
#: a run "diverged" if it stopped, or an angle error or a joint deformation exceeded this (rad)
DIVERGED_RAD = 3.0

# ----------------------------------------------------------------------------------------------
# settings (start values per unit; every weight is stated, so that changing a default does not
# change the study)

#: the fast LQR weights the project started with (Q_f = I, R_f = I): poles near -7000 1/s
FAST_IDENTITY = {"Qf_base": 1.0, "Qf_dbase": 1.0, "Qf_joint": 1.0, "Qf_djoint": 1.0, "Rf": 1.0}
#: the first bounded setting (R_f = 1000): a limit cycle on the compensated joint mode
FAST_RF1000 = {**FAST_IDENTITY, "Rf": 1000.0}
#: ours, from the search over Q_f / R_f on the linearized sampled loop (experiment "lqr")
FAST_OURS = {**FAST_IDENTITY, "Rf": 100.0, "Qf_joint": 1000.0}
FAST_SETTINGS = {"Q_f=I, R_f=1": FAST_IDENTITY, "R_f=1000": FAST_RF1000, "ours": FAST_OURS}

#: the virtual-force weights the project started with (Q_s = diag(1e4, 1, 1, 1), R_s = 1)
VF_DEFAULT = {"Qs_delta": 1.0e4, "Qs_e": 1.0, "Qs_ddelta": 1.0, "Qs_de": 1.0, "Rs": 1.0}
#: ours: more weight on the link deformation rates (experiment "vf")
VF_OURS = {**VF_DEFAULT, "Qs_ddelta": 300.0}

#: the paper's slow controller (its gains are the unit defaults) with our default VF weights
SLOW_PAPER = dict(VF_DEFAULT)
#: recommended: the paper's gains, our VF weights, sgn(s) -> sat(s / 0.05)
SLOW_REC = {**VF_OURS, "boundary_layer": 0.05}
#: the robust RC variant (not the paper's)
ROBUST_RC = {"rc_leakage": 0.02, "rc_damping": 0.05, "anti_windup": True}
NO_RC = {"enable_rc": False}
NO_VF = {"enable_virtual_force": False}
BL = {"boundary_layer": 0.05}


def sinusoid(amplitude=(0.1, 0.1, 0.1), period=5.0):
    """slow start values of the periodic target q_d = [1, 0.8, 1.2] + A sin(2 pi t / T)."""
    return {"qd_amplitude_0": amplitude[0], "qd_amplitude_1": amplitude[1],
            "qd_amplitude_2": amplitude[2], "period": period}


def rc_scale(scale):
    """slow start values with Q_0, Q_k = scale x the paper's."""
    q0, qk = (15.0, 40.0, 25.0), (20.0, 20.0, 20.0)
    out = {f"Q0_{i}": scale * q0[i] for i in range(3)}
    out.update({f"Qk_{i}": scale * qk[i] for i in range(3)})
    return out


# ----------------------------------------------------------------------------------------------
# one run and its metrics


@dataclass
class Run:
    """A closed-loop run and its recorded signals (every ``record_every`` steps)."""

    h: float
    t_end: float
    slow: dict
    fast: dict
    completed: bool
    stop_reason: str
    t_stop: float
    wall: float
    t: np.ndarray
    sig: dict = field(repr=False)
    bound: np.ndarray = None  # k0 + k1 + k2 + gamma per axis (eq. 49)

    def e(self):
        """q_d - q, (n, 3)."""
        return np.column_stack([self.sig["qd_" + i] - self.sig["q_" + i] for i in "012"])

    @property
    def diverged(self) -> bool:
        if not self.completed:
            return True
        big = np.abs(self.e()).max() if len(self.t) else 0.0
        sig = max(np.abs(self.sig[s]).max() for s in SIGMA)
        return bool(big > DIVERGED_RAD or sig > DIVERGED_RAD or not np.isfinite(big))

    def window(self, t0=None, t1=None):
        t0 = -np.inf if t0 is None else t0
        t1 = np.inf if t1 is None else t1
        return (self.t >= t0) & (self.t <= t1)

    def rms(self, names, t0=None, t1=None):
        m = self.window(t0, t1)
        return np.array([math.sqrt(np.mean(self.sig[n][m] ** 2)) for n in names])

    def rms_e(self, t0=None, t1=None):
        m = self.window(t0, t1)
        return np.sqrt(np.mean(self.e()[m] ** 2, axis=0))

    def final_e(self, last=1.0):
        """max |e| over the last ``last`` seconds, per axis."""
        m = self.t >= self.t[-1] - last
        return np.abs(self.e()[m]).max(axis=0)

    def peak(self, names, t0=None, t1=None):
        m = self.window(t0, t1)
        return np.array([np.abs(self.sig[n][m]).max() for n in names])

    def tau_oj_peak(self):
        return self.peak(("tau_0", "tau_ns1", "tau_ns2"))

    def tau_m_peak(self):
        return self.peak(("tau_m1", "tau_m2"))


def torque_bound(slow: dict) -> np.ndarray:
    """k_0 + k_1 + k_2 + gamma per axis (eq. 49) for slow start values."""
    return input_bound(SlowUnit(**slow).slow_params())


def run(t_end=20.0, h=1e-3, slow=None, fast=None, integrator="rk4", record_every=None,
        plant=None) -> Run:
    """The direct closed loop from the paper's initial state, recorded every ~10 ms."""
    slow, fast = dict(slow or {}), dict(fast or {})
    if record_every is None:
        record_every = max(1, int(round(1e-2 / h)))
    plant = {"integrator": integrator, **(plant or {})}
    wall = time.perf_counter()
    r = closed_loop(t_end=t_end, h=h, plant=plant, slow=slow, fast=fast, record=list(RECORD),
                    record_every=record_every)
    wall = time.perf_counter() - wall
    A = r.array()
    sig = {c.split(".", 1)[1]: A[:, k] for k, c in enumerate(r.columns)}
    return Run(h, t_end, slow, fast, r.completed, r.stop_reason, r.t_end, wall,
               np.asarray(r.times), sig, torque_bound(slow))


def fmt(v, digits=2):
    v = np.atleast_1d(v)
    return "[" + ", ".join(f"{x:.{digits}g}" for x in v) + "]"


# ----------------------------------------------------------------------------------------------
# linearized sampled-data loop about the target at rest


def sampled_loop_jacobian(h=1e-3, slow=None, fast=None, eps=1e-7, pose=None):
    """Jacobian of the one-step map of the sampled closed loop (plant state 20 + controller
    states) about rest at the target, built from our own units (tanh linearized; with
    boundary_layer = 0 the sgn term has no linearization and is left out, K_2 -> 0)."""
    from flexrobot.controllers.units import FastUnit
    from flexrobot.plant.integrate import Integrator
    from flexrobot.plant.params import DEFAULT_PARAMS

    slow, fast = dict(slow or {}), dict(fast or {})
    if not slow.get("boundary_layer"):
        slow.update({"K2_0": 0.0, "K2_1": 0.0, "K2_2": 0.0})
    su, fu = SlowUnit(**slow), FastUnit(**fast)
    su.setup()
    fu.setup()
    sc, fc = su.controller, fu.controller
    integ = Integrator(DEFAULT_PARAMS, "rk4")
    pose = np.array(sc.params.trajectory.offset if pose is None else pose)
    x0 = np.zeros(20)
    x0[1:4], x0[8:10] = pose, pose[1:]
    nw = sc.w.size
    X0 = np.concatenate([x0, np.zeros(nw)])

    def step(X, t=0.0):
        x, w = X[:20], X[20:]
        sc.w = w.copy()
        tau, _ = sc.output(t, x[1:4], x[11:14], x[4:8], x[14:18])
        tau_m, _ = fc.output(x, tau[0], tau[1:])
        sc.advance(h)
        x1 = integ.advance(x, np.array([tau[0], tau_m[0], tau_m[1]]), h)
        return np.concatenate([x1, sc.w])

    n = X0.size
    J = np.empty((n, n))
    for i in range(n):
        d = np.zeros(n)
        d[i] = eps
        J[:, i] = (step(X0 + d) - step(X0 - d)) / (2 * eps)
    return J


def loop_growth(h=1e-3, slow=None, fast=None):
    """Largest growth rate ln|lambda| / h (1/s) of the linearized one-step map, over the modes
    that feed back (with enable_rc false the repetitive states, which then neither move nor act,
    are left out). < 0: the sampled loop is locally exponentially stable about the target.
    Also returns the frequency |Im ln(lambda)| / h (rad/s) of that mode."""
    slow = dict(slow or {})
    J = sampled_loop_jacobian(h, slow, fast)
    if slow.get("enable_rc") is False:
        n_rc = 3 + 6 * int(slow.get("N", 3))
        keep = list(range(20)) + list(range(20 + n_rc, J.shape[0]))
        J = J[np.ix_(keep, keep)]
    s = np.log(np.linalg.eigvals(J).astype(complex)) / h
    i = int(np.argmax(s.real))
    return float(s[i].real), float(abs(s[i].imag))


def t_diverged(r: Run):
    """First recorded time at which |e| or |sigma| exceeded DIVERGED_RAD (or the stop time of an
    aborted run); None if it never did."""
    e = np.abs(r.e()).max(axis=1)
    s = np.maximum(np.abs(r.sig["sigma_1"]), np.abs(r.sig["sigma_2"]))
    bad = np.where(~np.isfinite(e) | (e > DIVERGED_RAD) | (s > DIVERGED_RAD))[0]
    if len(bad):
        return float(r.t[bad[0]])
    return None if r.completed else float(r.t_stop)


def per_period_rms(r: Run, period: float):
    """RMS of e per axis over each full period, (n_periods, 3)."""
    n = int(round(r.t[-1] / period))
    return np.array([r.rms_e(k * period, (k + 1) * period) for k in range(n)])


# ----------------------------------------------------------------------------------------------
# the experiments; each prints its own lines and returns rows of the summary table

ROWS = []


def row(claim, setting, measured):
    ROWS.append((claim, setting, measured))
    print(f"  [{claim}] {setting}: {measured}", flush=True)


def status(r: Run):
    td = t_diverged(r)
    return "bounded" if td is None else f"diverged at {td:.2f} s"


def exp_lqr(quick=False):
    """Local stability of the sampled loop (linearized about the target at rest) vs the fast LQR
    weights and h; the search that gave FAST_OURS."""
    print("\n== lqr: growth rate (1/s) of the linearized sampled loop, paper's slow gains ==")
    variants = {"ILRCI": {}, "no RC": NO_RC, "no RC, BL": {**NO_RC, **BL}}
    for name, fast in FAST_SETTINGS.items():
        for h in (1e-2, 1e-3, 5e-4):
            g = {v: loop_growth(h, sl, fast) for v, sl in variants.items()}
            txt = ", ".join(f"{v}: {gv[0]:+.3g} at {gv[1]:.0f} rad/s" for v, gv in g.items())
            print(f"  fast {name:14s} h = {h * 1e3:4.1f} ms: {txt}")
            if h != 5e-4:
                row("lqr", f"fast {name}, h = {h * 1e3:g} ms", "max growth " + ", ".join(
                    f"{v} {gv[0]:+.3g} 1/s" for v, gv in g.items()))
    print("  search (h = 1 ms): worst growth over {sgn, BL 0.02, 0.05, 0.1} x {VF on, off}, RC off")
    grid = [(rf, ratio, qdj) for rf in ((100.0,) if quick else (10.0, 100.0, 1000.0))
            for ratio in (1.0, 3.0, 10.0, 30.0) for qdj in (0.01, 1.0, 10.0)]
    res = []
    for rf, ratio, qdj in grid:
        fast = {**FAST_IDENTITY, "Rf": rf, "Qf_joint": rf * ratio, "Qf_djoint": qdj}
        worst = max(loop_growth(1e-3, {**NO_RC, "boundary_layer": bl, "enable_virtual_force": vf},
                                fast)[0] for bl in (0.0, 0.02, 0.05, 0.1) for vf in (True, False))
        res.append((worst, rf, rf * ratio, qdj))
    res.sort()
    for worst, rf, qj, qdj in res[:6]:
        print(f"    worst {worst:+.3f} 1/s  Rf = {rf:g}, Qf_joint = {qj:g}, Qf_djoint = {qdj:g}")
    print(f"    ... worst of the grid: {res[-1][0]:+.3g} 1/s")
    ours = max(loop_growth(1e-3, {**NO_RC, "boundary_layer": bl, "enable_virtual_force": vf},
                           FAST_OURS)[0] for bl in (0.0, 0.02, 0.05, 0.1) for vf in (True, False))
    row("lqr", "search: fast ours (Rf=100, Qf_joint=1000)", f"worst growth {ours:+.3f} 1/s "
        f"(best of grid {res[0][0]:+.3f})")


def exp_tracking(quick=False):
    """Claim 1: constant target q_d = [1, 0.8, 1.2] from the paper's initial state."""
    print("\n== claim 1: ILRCI tracks the constant target (40 s) ==")
    T = 20.0 if quick else 40.0
    cases = [
        ("paper as printed: h = 10 ms, Q_f = I, R_f = 1", 1e-2, SLOW_PAPER, FAST_IDENTITY),
        ("h = 1 ms, Q_f = I, R_f = 1", 1e-3, SLOW_PAPER, FAST_IDENTITY),
        ("h = 1 ms, R_f = 1000", 1e-3, SLOW_PAPER, FAST_RF1000),
        ("h = 10 ms, fast ours", 1e-2, SLOW_PAPER, FAST_OURS),
        ("h = 1 ms, fast ours", 1e-3, SLOW_PAPER, FAST_OURS),
        ("h = 0.5 ms, fast ours", 5e-4, SLOW_PAPER, FAST_OURS),
        ("h = 1 ms, fast ours, RC off", 1e-3, {**SLOW_PAPER, **NO_RC}, FAST_OURS),
        ("h = 1 ms, fast ours, RC off, BL 0.05", 1e-3, {**SLOW_PAPER, **NO_RC, **BL}, FAST_OURS),
        ("recommended (h = 1 ms)", 1e-3, SLOW_REC, FAST_OURS),
    ]
    for name, h, slow, fast in cases:
        r = run(T, h, slow, fast)
        if r.diverged:
            row(1, name, status(r))
            continue
        row(1, name, f"max abs e over the last 1 s {fmt(r.final_e())} rad, RMS e {T - 10:g}-{T:g} s "
            f"{fmt(r.rms_e(T - 10, T))}, RMS sigma {fmt(r.rms(SIGMA, T - 10, T))} rad")
    r = run(T, 1e-3, SLOW_REC, FAST_OURS, integrator="dopri5")
    row(1, "recommended, plant dopri5", f"max abs e over the last 1 s {fmt(r.final_e())} rad")


def exp_rc(quick=False):
    """Claim 2: the RC term lowers the error of a periodic target, period after period."""
    print("\n== claim 2: RC on a periodic target (per-period RMS e) ==")
    targets = [((0.1, 0.1, 0.1), 5.0, 12)] if quick else [((0.1, 0.1, 0.1), 5.0, 12),
                                                          ((0.2, 0.2, 0.2), 10.0, 8)]
    for amp, T, n in targets:
        for bl_name, bl in (("sgn", {}), ("BL 0.05", BL)):
            for fast_name, fast in (("fast ours", FAST_OURS),) + ((("R_f=1000", FAST_RF1000),)
                                                                   if bl_name == "sgn" else ()):
                base = {**SLOW_PAPER, **bl, **sinusoid(amp, T)}
                on = per_period_rms(run(n * T, 1e-3, base, fast), T)
                off = per_period_rms(run(n * T, 1e-3, {**base, **NO_RC}, fast), T)
                for k in range(n):
                    print(f"    A={amp[0]} T={T:g} {bl_name} {fast_name} period {k + 1:2d}: "
                          f"RC on {fmt(on[k])}  off {fmt(off[k])}")
                row(2, f"A = {amp[0]}, T = {T:g} s, {bl_name}, {fast_name}",
                    f"RMS e period 2 -> {n}: RC on {fmt(on[1])} -> {fmt(on[-1])}, "
                    f"RC off {fmt(off[1])} -> {fmt(off[-1])}; off/on last period "
                    f"{fmt(off[-1] / on[-1])}")
    # what the recommended VF weights cost on a periodic target
    amp, T, n = (0.1, 0.1, 0.1), 5.0, 12
    rec = per_period_rms(run(n * T, 1e-3, {**SLOW_REC, **sinusoid(amp, T)}, FAST_OURS), T)
    row(2, "A = 0.1, T = 5 s, recommended (Qs_ddelta 300, BL)", f"RMS e last period {fmt(rec[-1])}")


def exp_fast(quick=False):
    """Claim 3: tau_nf suppresses base and joint vibration."""
    print("\n== claim 3: fast LQR tau_nf on / off ==")
    for name, slow in (("paper slow", SLOW_PAPER), ("recommended slow", SLOW_REC)):
        for fname, fast in (("fast ours", FAST_OURS), ("R_f=1000", FAST_RF1000)):
            off = run(10.0, 1e-3, slow, {**fast, "enable_fast": False})
            on = run(10.0, 1e-3, slow, fast)
            t1 = min(0.05, 0.5 * (t_diverged(off) or 0.1))
            row(3, f"{name}, {fname}", f"tau_nf off: {status(off)}; RMS q_b, sigma over "
                f"[0, {t1:.2g}] s off {fmt(off.rms(['q_b'], 0, t1))} m, {fmt(off.rms(SIGMA, 0, t1))} "
                f"rad, on {fmt(on.rms(['q_b'], 0, t1))} m, {fmt(on.rms(SIGMA, 0, t1))} rad; "
                f"on: {status(on)}, RMS q_b 5-10 s {fmt(on.rms(['q_b'], 5, 10))} m, sigma "
                f"{fmt(on.rms(SIGMA, 5, 10))} rad")


def exp_vf(quick=False):
    """Claim 4: the virtual force suppresses link vibration."""
    print("\n== claim 4: virtual force on / off (RMS delta) ==")
    cases = [("constant target, RC off, BL, VF default weights", {**VF_DEFAULT, **NO_RC, **BL}),
             ("constant target, RC off, BL, VF ours", {**VF_OURS, **NO_RC, **BL}),
             ("constant target, ILRCI sgn, VF default weights", SLOW_PAPER),
             ("constant target, ILRCI sgn, VF ours", VF_OURS),
             ("constant target, recommended", SLOW_REC),
             ("periodic A=0.1 T=5, recommended", {**SLOW_REC, **sinusoid((0.1,) * 3, 5.0)}),
             ("periodic A=0.1 T=5, VF default weights, BL", {**VF_DEFAULT, **BL,
                                                            **sinusoid((0.1,) * 3, 5.0)})]
    for name, slow in cases:
        on = run(20.0, 1e-3, slow, FAST_OURS)
        off = run(20.0, 1e-3, {**slow, **NO_VF}, FAST_OURS)
        row(4, name, f"RMS delta off/on 0-3 s {fmt(off.rms(DELTA, 0, 3) / on.rms(DELTA, 0, 3))}, "
            f"3-20 s {fmt(off.rms(DELTA, 3, 20) / on.rms(DELTA, 3, 20))}; RMS e 10-20 s on "
            f"{fmt(on.rms_e(10, 20))} off {fmt(off.rms_e(10, 20))}; growth on "
            f"{loop_growth(1e-3, slow, FAST_OURS)[0]:+.3f} 1/s")


def exp_comp(quick=False):
    """Claim 5: without the joint flexibility compensation the loop diverges within ~1 s."""
    print("\n== claim 5: compensation off (K_c = 0 in eq. 13 and in the fast design) ==")
    for fname, fast in FAST_SETTINGS.items():
        for sname, slow in (("paper slow", SLOW_PAPER), ("recommended slow", SLOW_REC)):
            f = {**fast, "enable_compensation": False}
            r = run(10.0, 1e-3, slow, f)
            g = loop_growth(1e-3, slow, f)[0]
            extra = "" if r.diverged else (f", max abs e over the last 1 s {fmt(r.final_e())} rad, RMS sigma "
                                           f"5-10 s {fmt(r.rms(SIGMA, 5, 10))} rad")
            row(5, f"fast {fname}, {sname}", f"{status(r)}{extra}; linear growth {g:+.3g} 1/s")


def exp_torque(quick=False):
    """Claim 6: |tau_oj,i| <= k0 + k1 + k2 + gamma (eq. 49) at every step; tau_m."""
    print("\n== claim 6: torque bounds, every step recorded ==")
    for name, slow, fast in (("paper slow, R_f=1000", SLOW_PAPER, FAST_RF1000),
                             ("paper slow, fast ours", SLOW_PAPER, FAST_OURS),
                             ("recommended", SLOW_REC, FAST_OURS)):
        r = run(10.0, 1e-3, slow, fast, record_every=1)
        ratio = r.tau_oj_peak() / r.bound
        row(6, name, f"peak abs tau_oj {fmt(r.tau_oj_peak(), 3)} N.m, bound {fmt(r.bound, 3)}, "
            f"peak/bound {fmt(ratio)}; peak abs tau_m {fmt(r.tau_m_peak(), 3)} N.m, "
            f"over 5-10 s {fmt(r.peak(['tau_m1', 'tau_m2'], 5, 10), 3)} N.m")


def exp_robust(quick=False):
    """The robust RC variant (leakage, damping, anti-windup; not the paper's) over long horizons."""
    print("\n== robust RC variant, periodic A=0.1 T=5 ==")
    T_end = 60.0 if quick else 150.0
    amp, T = (0.1, 0.1, 0.1), 5.0
    for fname, fast, bl in (("fast ours, sgn", FAST_OURS, {}), ("fast ours, BL", FAST_OURS, BL),
                            ("R_f=1000, sgn", FAST_RF1000, {})):
        for scale in ((1.0,) if quick or fname != "fast ours, BL" else (1.0, 2.0)):
            base = {**SLOW_PAPER, **bl, **sinusoid(amp, T), **rc_scale(scale)}
            out = {}
            for vname, v in (("no RC", NO_RC), ("plain RC", {}), ("robust RC", ROBUST_RC)):
                r = run(T_end, 1e-3, {**base, **v}, fast)
                out[vname] = r.rms_e(T_end - T, T_end)
            row("RC+", f"{fname}, RC x{scale:g}, {T_end:g} s", "RMS e last period: " + ", ".join(
                f"{k} {fmt(v)}" for k, v in out.items()))


def exp_rcscale(quick=False):
    """The window of RC gains: linear growth vs a common scale of Q_0, Q_k (periodic T = 5 s)."""
    print("\n== RC gain window: growth of the linearized loop, Q_0, Q_k x scale ==")
    for scale in (0.1, 1.0, 1.5, 2.0, 3.0):
        base = {**SLOW_PAPER, **BL, **sinusoid((0.1,) * 3, 5.0), **rc_scale(scale)}
        g, w = loop_growth(1e-3, base, FAST_OURS)
        gr, wr = loop_growth(1e-3, {**base, **ROBUST_RC}, FAST_OURS)
        row("RC+", f"RC x{scale:g}, BL, fast ours (linear)", f"growth {g:+.3g} 1/s at {w:.3g} "
            f"rad/s; robust variant {gr:+.3g} 1/s at {wr:.3g} rad/s")


EXPERIMENTS = {"lqr": exp_lqr, "1": exp_tracking, "2": exp_rc, "3": exp_fast, "4": exp_vf,
               "5": exp_comp, "6": exp_torque, "robust": exp_robust, "rcscale": exp_rcscale}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--only", nargs="*", choices=list(EXPERIMENTS))
    a = ap.parse_args(argv)
    wall = time.perf_counter()
    for key in a.only or EXPERIMENTS:
        EXPERIMENTS[key](a.quick)
    print("\n| claim | setting | measured |\n|---|---|---|")
    for claim, setting, measured in ROWS:
        print(f"| {claim} | {setting} | {measured} |")
    print(f"\n(total {time.perf_counter() - wall:.0f} s)")


if __name__ == "__main__":
    sys.exit(main())
