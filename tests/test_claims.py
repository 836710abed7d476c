"""The paper's claims (section 4) as measured with our implementation (docs/reproduction.md).

Each test asserts what we measured, true or false for the paper: a ratio or a bound on short
horizons (plant integrated by rk4 with 0.25 ms substeps, controllers sampled at h). The full
study, with longer horizons and dopri5, is bench/study.py.

Settings are spelled out here, not taken from the defaults, so that a change of default does
not silently change what a test measures.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from flexrobot.controllers.slow import gamma_eq42
from flexrobot.controllers.units import FastUnit, SlowUnit
from flexrobot.robot.paper import closed_loop
from flexrobot.plant.integrate import Integrator

FAST_IDENTITY = {"Qf_base": 1.0, "Qf_dbase": 1.0, "Qf_joint": 1.0, "Qf_djoint": 1.0, "Rf": 1.0}
FAST_RF1000 = {**FAST_IDENTITY, "Rf": 1000.0}
FAST_OURS = {**FAST_IDENTITY, "Rf": 100.0, "Qf_joint": 1000.0}
VF_DEFAULT = {"Qs_delta": 1.0e4, "Qs_e": 1.0, "Qs_ddelta": 1.0, "Qs_de": 1.0, "Rs": 1.0}
VF_OURS = {**VF_DEFAULT, "Qs_ddelta": 300.0}
SLOW_PAPER = dict(VF_DEFAULT)
SLOW_REC = {**VF_OURS, "boundary_layer": 0.05}
NO_RC = {"enable_rc": False}
NO_VF = {"enable_virtual_force": False}
BL = {"boundary_layer": 0.05}
ROBUST_RC = {"rc_leakage": 0.02, "rc_damping": 0.05, "anti_windup": True}

DELTA = ("delta_11", "delta_12", "delta_21", "delta_22")
SIGMA = ("sigma_1", "sigma_2")
RECORD = (["plant." + n for n in ("q_b", "q_0", "q_1", "q_2") + DELTA + SIGMA]
          + ["slow." + n for n in ("tau_0", "tau_ns1", "tau_ns2", "qd_0", "qd_1", "qd_2")]
          + ["fast.tau_m1", "fast.tau_m2"])


def sinusoid(a, period):
    return {"qd_amplitude_0": a, "qd_amplitude_1": a, "qd_amplitude_2": a, "period": period}


class Run:
    def __init__(self, t_end, h=1e-3, slow=None, fast=None, record_every=None):
        self.slow = dict(slow or {})
        every = record_every or max(1, round(1e-2 / h))
        r = closed_loop(t_end=t_end, h=h, plant={"integrator": "rk4"}, slow=self.slow,
                        fast=dict(fast or {}), record=RECORD, record_every=every)
        self.completed, self.stop_reason = r.completed, r.stop_reason
        A = r.array()
        self.t = np.asarray(r.times)
        self.s = {c.split(".", 1)[1]: A[:, k] for k, c in enumerate(r.columns)}
        self.e = np.column_stack([self.s[f"qd_{i}"] - self.s[f"q_{i}"] for i in "012"])

    def m(self, t0, t1):
        return (self.t >= t0) & (self.t <= t1)

    def rms(self, names, t0, t1):
        m = self.m(t0, t1)
        return np.array([math.sqrt(np.mean(self.s[n][m] ** 2)) for n in names])

    def rms_e(self, t0, t1):
        return np.sqrt(np.mean(self.e[self.m(t0, t1)] ** 2, axis=0))

    def peak(self, names, t0=0.0, t1=np.inf):
        m = self.m(t0, t1)
        return np.array([np.abs(self.s[n][m]).max() for n in names])

    def t_diverged(self, limit=3.0):
        """first time |e| or |sigma| exceeds ``limit`` rad (or the run aborted); None if never."""
        big = np.abs(self.e).max(axis=1)
        sig = np.maximum(np.abs(self.s["sigma_1"]), np.abs(self.s["sigma_2"]))
        bad = np.where(~np.isfinite(big) | (big > limit) | (sig > limit))[0]
        if len(bad):
            return float(self.t[bad[0]])
        return None if self.completed else float(self.t[-1])


def loop_growth(h, slow, fast, eps=1e-7):
    """Largest growth rate (1/s) of the sampled closed loop linearized about rest at the target
    (tanh linearized; literal sgn left out, i.e. K_2 = 0; the RC states left out when off)."""
    slow = dict(slow)
    if not slow.get("boundary_layer"):
        slow.update({"K2_0": 0.0, "K2_1": 0.0, "K2_2": 0.0})
    su, fu = SlowUnit(**slow), FastUnit(**fast)
    su.setup()
    fu.setup()
    sc, fc, integ = su.controller, fu.controller, Integrator(method="rk4")
    x0 = np.zeros(20)
    x0[1:4] = sc.params.trajectory.offset
    x0[8:10] = x0[2:4]
    X0 = np.concatenate([x0, np.zeros(sc.w.size)])

    def step(X):
        x = X[:20]
        sc.w = X[20:].copy()
        tau, _ = sc.output(0.0, x[1:4], x[11:14], x[4:8], x[14:18])
        tau_m, _ = fc.output(x, tau[0], tau[1:])
        sc.advance(h)
        return np.concatenate([integ.advance(x, [tau[0], *tau_m], h), sc.w])

    n = X0.size
    J = np.column_stack([(step(X0 + d) - step(X0 - d)) / (2 * eps) for d in np.eye(n) * eps])
    if slow.get("enable_rc") is False:
        keep = list(range(20)) + list(range(20 + 3 + 6 * 3, n))
        J = J[np.ix_(keep, keep)]
    return float((np.log(np.linalg.eigvals(J).astype(complex)) / h).real.max())


# ---------------------------------------------------------------------------------------------
# the sampled loop: which fast LQR a sampled controller can carry, and the paper's 10 ms step


def test_linearized_loop_stable_only_with_our_fast_lqr_at_1ms():
    ilrc = {**SLOW_PAPER, **NO_RC, **BL}
    assert loop_growth(1e-3, ilrc, FAST_IDENTITY) > 1000.0   # poles beyond the sample rate
    assert loop_growth(1e-3, ilrc, FAST_RF1000) > 5.0        # the compensated joint mode
    assert loop_growth(1e-3, ilrc, FAST_OURS) < -0.5
    assert loop_growth(1e-3, SLOW_REC, FAST_OURS) < 0.0      # with the RC term, barely
    assert loop_growth(5e-4, ilrc, FAST_OURS) < -0.5


@pytest.mark.parametrize("fast", [FAST_IDENTITY, FAST_OURS], ids=["identity", "ours"])
def test_paper_10ms_step_diverges_within_a_second(fast):
    for slow in (SLOW_PAPER, SLOW_REC):
        assert loop_growth(1e-2, slow, fast) > 100.0
        r = Run(1.0, 1e-2, slow, fast)
        assert r.t_diverged() is not None and r.t_diverged() < 0.5


# ---------------------------------------------------------------------------------------------
# claim 1: tracking of the constant target from the paper's initial state


def test_claim1_identity_fast_lqr_diverges_at_1ms():
    r = Run(0.5, 1e-3, SLOW_PAPER, FAST_IDENTITY)
    assert r.t_diverged() is not None and r.t_diverged() < 0.1


def test_claim1_rf1000_limit_cycle_instead_of_convergence():
    r = Run(15.0, 1e-3, SLOW_PAPER, FAST_RF1000)
    assert r.t_diverged() is None
    assert r.rms(SIGMA, 10, 15).min() > 0.2              # the joints oscillate
    assert np.abs(r.e[r.t >= 14]).max() > 0.05            # and joint 2 does not converge



@pytest.mark.slow
def test_claim1_ilrci_converges_with_our_fast_lqr():
    r = Run(20.0, 1e-3, SLOW_PAPER, FAST_OURS)
    e0 = np.abs(r.e[0])                                   # [0.9, 0.1, 0.7] rad
    e_end = np.abs(r.e[r.t >= 19]).max(axis=0)
    assert r.t_diverged() is None
    assert np.all(e_end < 0.05 * e0)
    rec = Run(20.0, 1e-3, SLOW_REC, FAST_OURS)
    assert np.all(np.abs(rec.e[rec.t >= 19]).max(axis=0) < 0.05 * e0)


def test_claim1_ilrc_without_rc_with_boundary_layer_converges_to_machine_precision():
    r = Run(20.0, 1e-3, {**SLOW_PAPER, **NO_RC, **BL}, FAST_OURS)
    assert np.abs(r.e[r.t >= 19]).max() < 1e-8
    assert r.peak(("tau_m1", "tau_m2"), 19).max() < 1e-3


# ---------------------------------------------------------------------------------------------
# claim 2: the RC term on a periodic target


@pytest.mark.slow
@pytest.mark.parametrize("slow", [SLOW_PAPER, {**SLOW_PAPER, **BL}], ids=["sgn", "BL"])
def test_claim2_rc_lowers_the_periodic_error_period_after_period(slow):
    T, n = 5.0, 8
    base = {**slow, **sinusoid(0.1, T)}
    on, off = Run(n * T, 1e-3, base, FAST_OURS), Run(n * T, 1e-3, {**base, **NO_RC}, FAST_OURS)
    per_on = np.array([on.rms_e(k * T, (k + 1) * T) for k in range(n)])
    per_off = np.array([off.rms_e(k * T, (k + 1) * T) for k in range(n)])
    assert np.all(per_off[-1] / per_on[-1] > 1.8)         # every axis, last period
    assert np.all(per_on[-1] < 0.5 * per_on[1])            # learning: period 2 -> period 8
    assert np.all(np.abs(per_off[-1] / per_off[2] - 1) < 0.1)   # without RC: no learning


# ---------------------------------------------------------------------------------------------
# claim 3: tau_nf


@pytest.mark.parametrize("slow", [SLOW_PAPER, SLOW_REC], ids=["paper", "recommended"])
def test_claim3_without_tau_nf_the_loop_diverges(slow):
    off = Run(0.5, 1e-3, slow, {**FAST_OURS, "enable_fast": False})
    assert off.t_diverged() is not None and off.t_diverged() < 0.2
    on = Run(0.5, 1e-3, slow, FAST_OURS)
    assert on.t_diverged() is None
    # already over the first 30 ms, before the blow-up, base and joints move more without tau_nf
    assert off.rms(SIGMA, 0, 0.03).max() > 2 * on.rms(SIGMA, 0, 0.03).max()


# ---------------------------------------------------------------------------------------------
# claim 4: the virtual force



@pytest.mark.slow
def test_claim4_virtual_force_default_weights_no_effect_ours_reduces_link_vibration():
    base = {**NO_RC, **BL}
    off = Run(10.0, 1e-3, {**base, **NO_VF}, FAST_OURS).rms(DELTA, 3, 10)
    default = Run(10.0, 1e-3, {**base, **VF_DEFAULT}, FAST_OURS).rms(DELTA, 3, 10)
    ours = Run(10.0, 1e-3, {**base, **VF_OURS}, FAST_OURS).rms(DELTA, 3, 10)
    assert np.all(np.abs(off / default - 1) < 0.3)       # Q_s = diag(1e4, 1, 1, 1): ~nothing
    assert np.all(off / ours > 1.1)                       # Qs_ddelta = 300: every mode
    assert (off / ours)[[0, 2]].min() > 1.4               # the first modes of both links



@pytest.mark.slow
def test_claim4_virtual_force_does_not_reduce_forced_vibration_of_a_periodic_motion():
    slow = {**SLOW_REC, **sinusoid(0.1, 5.0)}
    on, off = Run(20.0, 1e-3, slow, FAST_OURS), Run(20.0, 1e-3, {**slow, **NO_VF}, FAST_OURS)
    ratio = off.rms(DELTA, 5, 20) / on.rms(DELTA, 5, 20)
    assert np.all(np.abs(ratio - 1) < 0.15)
    assert on.rms_e(10, 20)[0] > 2 * off.rms_e(10, 20)[0]  # and it costs base tracking


# ---------------------------------------------------------------------------------------------
# claim 5: no compensation


def test_claim5_without_compensation_diverges_within_1s_only_for_some_fast_weights():
    r = Run(2.0, 1e-3, SLOW_PAPER, {**FAST_RF1000, "enable_compensation": False})
    assert r.t_diverged() is not None and r.t_diverged() < 1.0
    for fast in (FAST_IDENTITY, FAST_OURS):
        f = {**fast, "enable_compensation": False}
        assert loop_growth(1e-3, SLOW_PAPER, f) > 1.0       # never locally stable ...
        r = Run(10.0, 1e-3, SLOW_PAPER, f)
        assert r.t_diverged() is None                        # ... but bounded over 10 s
        assert np.abs(r.e[r.t >= 9]).max() > 0.03            # and not converging


# ---------------------------------------------------------------------------------------------
# claim 6: torque bounds


@pytest.mark.parametrize("slow, fast, sustained", [(SLOW_PAPER, FAST_OURS, True),
                                                   (SLOW_REC, FAST_OURS, False)],
                         ids=["paper-sgn", "recommended"])
def test_claim6_tau_oj_within_eq49_but_motor_torques_reach_thousands(slow, fast, sustained):
    r = Run(6.0, 1e-3, slow, fast, record_every=1)
    p = SlowUnit(**slow).slow_params()
    bound = np.add(np.add(p.K_0, p.K_1), p.K_2) + gamma_eq42(p)
    assert np.all(r.peak(("tau_0", "tau_ns1", "tau_ns2")) <= bound + 1e-9)  # every step
    assert r.peak(("tau_m1", "tau_m2")).max() > 1000.0       # tau_m is not bounded by eq. 49
    late = r.peak(("tau_m1", "tau_m2"), 5.0).max()
    assert (late > 500.0) if sustained else (late < 20.0)    # sgn chatter x (1 + K_c)


# ---------------------------------------------------------------------------------------------
# the robust RC variant (not the paper's)



@pytest.mark.slow
def test_robust_rc_variant_learns_joint_2_faster_but_not_base_and_joint_1():
    T, t_end = 5.0, 40.0
    base = {**SLOW_PAPER, **sinusoid(0.1, T)}
    plain = Run(t_end, 1e-3, base, FAST_OURS).rms_e(t_end - T, t_end)
    robust = Run(t_end, 1e-3, {**base, **ROBUST_RC}, FAST_OURS).rms_e(t_end - T, t_end)
    assert robust[2] < 0.3 * plain[2]
    assert np.all(robust[:2] > plain[:2])


# ---------------------------------------------------------------------------------------------
# the search integrator (rk4, 0.25 ms substeps) against the study's (dopri5)


def test_rk4_search_runs_agree_with_dopri5():
    runs = [closed_loop(t_end=3.0, h=1e-3, plant={"integrator": m}, slow=SLOW_REC, fast=FAST_OURS,
                        record=["plant.q_1", "plant.q_2", "plant.sigma_2", "plant.delta_21"],
                        record_every=10) for m in ("rk4", "dopri5")]
    a, b = (r.array() for r in runs)
    assert all(r.completed for r in runs)
    assert np.abs(a - b).max() < 1e-6


# ---------------------------------------------------------------------------------------------
# ours: the loop designed for the paper's 10 ms step (issue 16), and under a Jacobi master (issue 9)

from pathlib import Path  # noqa: E402

from flexrobot.controllers.loopmap import loop_growth as sampled_growth  # noqa: E402
from flexrobot.robot import run_scenario  # noqa: E402
from flexrobot.cosim.scenario import read_toml  # noqa: E402

SCENARIOS = Path(__file__).parents[1] / "scenarios"


def scenario_parameters(name):
    """(slow, fast) start values of a shipped scenario (what the FMUs get)."""
    comps = read_toml(SCENARIOS / f"{name}.toml")["components"]
    return dict(comps["slow"].get("parameters", {})), dict(comps["fast"].get("parameters", {}))


def test_ours_10ms_one_step_map_is_stable_at_its_design_point_and_the_papers_is_not():
    slow, fast = scenario_parameters("ours-10ms")
    assert slow["design_step"] == fast["design_step"] == 0.01
    ours = sampled_growth(0.01, slow, fast)
    assert ours.radius < 1.0 and ours.rate < 0
    paper = sampled_growth(0.01, *scenario_parameters("paper-ilrci"))
    assert paper.radius > 10.0                                # diverges within a few samples
    # the paper's RC gains are what 10 ms cannot carry, even with the sampled design
    papers_rc = {**slow, "Q0_0": 15.0, "Q0_1": 40.0, "Q0_2": 25.0, "Qk_0": 20.0, "Qk_1": 20.0, "Qk_2": 20.0}
    assert sampled_growth(0.01, papers_rc, fast).rate > 1.0


def test_ours_10ms_tracks_and_costs_against_1ms():
    ours = run_scenario(SCENARIOS / "ours-10ms.toml", engine="direct", plots=False)
    ref = run_scenario(SCENARIOS / "ours.toml", engine="direct", plots=False)
    assert ours["passed"], [c for c in ours["checks"] if not c["passed"]]
    m, r = ours["metrics"], ref["metrics"]
    assert max(m["final_error"]) <= 0.02
    # the cost: link vibration several times the 1 ms loop's; motor torques far below it
    assert m["rms_deformation"]["delta_21"] > 1.2 * r["rms_deformation"]["delta_21"]
    assert max(m["peak_tau_m"]) < 0.05 * max(r["peak_tau_m"])


@pytest.mark.parametrize("name", ["paper-ilrci", "ours"])
def test_linearized_jacobi_loop_is_unstable_and_the_compensation_restores_gauss_seidel(name):
    slow, fast = scenario_parameters(name)
    gs = sampled_growth(1e-3, slow, fast)
    jacobi = sampled_growth(1e-3, slow, fast, delay=1)
    comp = sampled_growth(1e-3, {**slow, "input_delay": 2}, {**fast, "input_delay": 1}, delay=1)
    assert gs.radius < 1.0 < jacobi.radius and jacobi.rate > 1.0
    assert comp.radius < 1.0
    assert comp.rate == pytest.approx(gs.rate, rel=0.01)      # the slowest mode is the GS one
    # the fast unit's compensation alone is not enough: the slow torques' delay destabilizes the
    # compensated joint mode (the slow unit's alone suffices with the boundary layer of ours.toml)
    assert sampled_growth(1e-3, slow, {**fast, "input_delay": 1}, delay=1).rate > 1.0
    slow_only = sampled_growth(1e-3, {**slow, "input_delay": 2}, fast, delay=1)
    assert (slow_only.rate > 1.0) if name == "paper-ilrci" else (slow_only.radius < 1.0)



@pytest.mark.slow
def test_paper_scenario_under_jacobi_with_the_compensation_stays_within_the_gauss_seidel_error():
    short = {"experiment.stop_time": 6.0}
    jac = {**short, "experiment.algorithm": "jacobi"}
    gs = run_scenario(SCENARIOS / "paper-ilrci.toml", short, engine="direct", plots=False)
    # without the compensation (the controllers told no delay)
    plain = run_scenario(SCENARIOS / "paper-ilrci.toml", {**jac, "fast.input_delay": 0, "slow.input_delay": 0},
                         engine="direct", plots=False)
    # the master tells them the delay of its Jacobi exchange: fast 1, slow 2
    ok = run_scenario(SCENARIOS / "paper-ilrci.toml", jac, engine="direct", plots=False)
    assert not plain["completed"] and plain["t_end"] < 6.0   # measured: non-finite at 4.95 s
    assert ok["completed"] and ok["coupling"]["input_delay"] == {"slow": 2, "fast": 1}
    e_gs, e_ok = np.array(gs["metrics"]["rms_error_second_half"]), np.array(ok["metrics"]["rms_error_second_half"])
    assert np.all(e_ok <= np.maximum(2 * e_gs, 1e-3))
    assert np.all(np.array(ok["metrics"]["final_error"]) <= np.maximum(2 * np.array(gs["metrics"]["final_error"]), 1e-3))
