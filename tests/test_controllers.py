"""The control laws of sections 2.1 and 3 as implemented, against their equations."""

import numpy as np
import pytest
import scipy.linalg

import flexrobot.plant as plant
from flexrobot.controllers import (FastController, FastParams, SlowController, SlowParams,
                                   Trajectory, fast_gain, virtual_force_model)
from flexrobot.controllers.units import FastUnit, SlowUnit
from flexrobot.contract import ParameterError, StepError

RNG = np.random.default_rng(7)


def random_slow_inputs(rng=RNG):
    return (rng.normal([1, 0.8, 1.2], 1.0), rng.normal(0, 2, 3), rng.normal(0, 0.02, 4),
            rng.normal(0, 0.5, 4))


def test_trajectory_derivatives():
    traj = Trajectory([1, 0.8, 1.2], cos=[[0.1, 0, 0.2], [0, 0.05, 0]],
                      sin=[[0.3, 0.1, 0], [0.02, 0, 0.1]], period=4.0)
    eps = 1e-6
    for t in (0.0, 0.7, 3.1):
        q, dq, ddq = traj(t)
        np.testing.assert_allclose(dq, (traj(t + eps)[0] - traj(t - eps)[0]) / (2 * eps), atol=1e-8)
        np.testing.assert_allclose(ddq, (traj(t + eps)[1] - traj(t - eps)[1]) / (2 * eps), atol=1e-7)
        np.testing.assert_allclose(traj(t + 4.0)[0], q, atol=1e-12)  # period T (eq. 38)
    const = Trajectory()
    np.testing.assert_array_equal(const(5.0)[0], [1, 0.8, 1.2])
    np.testing.assert_array_equal(const(5.0)[1], 0)
    sin = Trajectory.sinusoid(amplitude=[0.1, 0.2, 0.3], period=2.0)
    np.testing.assert_allclose(sin(0.5)[0], [1.1, 1.0, 1.5])


@pytest.mark.parametrize("vf,rc", [(True, True), (False, True), (True, False)])
def test_torque_bound_eq49_holds_for_any_input(vf, rc):
    p = SlowParams(enable_virtual_force=vf, enable_rc=rc, Q_0=(1e3,) * 3, Q_k=(1e3,) * 3)
    ctl = SlowController(p)
    bound = np.add(np.add(p.K_0, p.K_1), p.K_2) + ctl.gamma
    peak = np.zeros(3)
    for k in range(300):
        tau, info = ctl.output(k * 1e-3, *random_slow_inputs())
        ctl.advance(1e-3)
        assert np.all(np.abs(tau) <= bound + 1e-12)
        assert np.all(np.abs(info["u_rc"]) <= ctl.gamma + 1e-12)
        peak = np.maximum(peak, np.abs(tau))
    assert np.all(peak > 0.5 * bound)  # the bound is approached, not vacuous


def test_ilrc_without_virtual_force_is_eq46():
    p = SlowParams(enable_virtual_force=False, enable_rc=False)
    ctl = SlowController(p)
    q, dq, delta, ddelta = random_slow_inputs()
    tau, info = ctl.output(0.0, q, dq, delta, ddelta)
    e, de = np.array([1, 0.8, 1.2]) - q, -dq
    s = de + np.tanh(e)
    expected = np.array(p.K_0) * np.tanh(s) + np.array(p.K_1) * np.tanh(e) + np.array(p.K_2) * np.sign(s)
    np.testing.assert_allclose(tau, expected, rtol=1e-14)
    np.testing.assert_array_equal(info["F"], 0)
    np.testing.assert_array_equal(info["qh"], [1, 0.8, 1.2])


def test_boundary_layer_replaces_sgn_by_saturation():
    p = SlowParams(enable_virtual_force=False, enable_rc=False, boundary_layer=10.0, K_0=(0,) * 3, K_1=(0,) * 3)
    tau, _ = SlowController(p).output(0.0, np.array([1, 0.8, 1.2]), np.array([-1.0, 2.0, -30.0]), np.zeros(4), np.zeros(4))
    np.testing.assert_allclose(tau, np.array(p.K_2) * np.array([0.1, -0.2, 1.0]))


def test_resonators_and_integrator_are_advanced_exactly():
    """With s held constant, z_k'' + (k w)^2 z_k = Q_k s has z_k = Q_k s (1 - cos k w t) / (k w)^2
    and z_0 = Q_0 s t: after 500 steps of 10 ms the states equal the analytic solution."""
    p = SlowParams(enable_virtual_force=False, N=2, trajectory=Trajectory(period=3.0), gamma=(1e9,) * 3)
    ctl = SlowController(p)
    q, dq = np.array([1, 0.8, 1.2]), np.array([-0.3, 0.2, 0.1])  # e = 0, s = -dq
    for k in range(500):
        _, info = ctl.output(k * 0.01, q, dq, np.zeros(4), np.zeros(4))
        ctl.advance(0.01)
    t, s, w = 5.0, -dq, p.trajectory.omega
    rc = np.array(p.Q_0) ** 2 * s * t
    for k in (1, 2):
        rc += np.array(p.Q_k) ** 2 * s * np.sin(k * w * t) / (k * w)
    np.testing.assert_allclose(ctl.output(t, q, dq, np.zeros(4), np.zeros(4))[1]["u_rc"], rc, rtol=1e-10)


def test_virtual_force_model_follows_eqs_73_74():
    """A_s q_s + B_s F equals [ddelta, de, dddelta, dde] computed from eq. 73 (G = 0, ddq_d = 0)
    and eq. 25 on the slow model at the design pose."""
    p = SlowParams()
    A, B = virtual_force_model(p)
    x = plant.rest_state(p.trajectory.offset)
    s = plant.slow_model(x, p.nominal, p.K_c)
    _, _, R21, R22, _, _, _, _ = s.blocks
    qs, F = RNG.normal(size=14), RNG.normal(size=3)
    delta, e, ddelta, de = qs[:4], qs[4:7], qs[7:11], qs[11:]
    dde = -np.array(p.a) * de - np.array(p.b) * e + F  # eq. 73 with G = 0
    ddq = -dde
    dddelta = np.linalg.solve(R22, -R21 @ ddq - s.K_delta * delta)  # eq. 25 at rest
    np.testing.assert_allclose(A @ qs + B @ F, np.concatenate([ddelta, de, dddelta, dde]), rtol=1e-10, atol=1e-12)


def test_lqr_gains_solve_the_riccati_equations():
    p = SlowParams()
    A, B = virtual_force_model(p)
    ctl = SlowController(p)
    Q = np.diag(np.repeat([p.Qs_delta, p.Qs_e, p.Qs_ddelta, p.Qs_de], [4, 3, 4, 3]))
    P = scipy.linalg.solve_continuous_are(A, B, Q, p.Rs * np.eye(3))
    np.testing.assert_allclose(ctl.K_s, B.T @ P / p.Rs, rtol=1e-9)
    assert np.linalg.eigvals(A - B @ ctl.K_s).real.max() < 0
    fp = FastParams()
    Af, Bf = plant.fast_model(plant.rest_state(fp.design_pose), fp.nominal, fp.K_c)
    Kf = fast_gain(fp)
    assert np.linalg.eigvals(Af - Bf @ Kf).real.max() < 0
    # the LQR optimum: no perturbation of the gain lowers the cost trace(P)
    Qf = np.diag([fp.Qf_base, fp.Qf_dbase, fp.Qf_joint, fp.Qf_joint, fp.Qf_djoint, fp.Qf_djoint])
    def cost(K):
        Acl = Af - Bf @ K
        return np.trace(scipy.linalg.solve_continuous_lyapunov(Acl.T, -(Qf + fp.Rf * K.T @ K)))
    for dK in RNG.normal(0, 1e-3, size=(5, 2, 6)):
        assert cost(Kf + dK * np.abs(Kf).max()) >= cost(Kf) - 1e-9 * abs(cost(Kf))


def test_fast_controller_compensation_eq13():
    x = plant.INITIAL_STATE.copy()
    x[[0, 8, 9, 10, 18, 19]] = [0.002, 0.75, 0.46, 0.01, 0.3, -0.2]
    tau_ns = np.array([3.0, -2.0])
    fp = FastParams()
    tau_m, tau_nf = FastController(fp).output(x, 1.0, tau_ns)
    tau = fp.nominal.K_m * (x[8:10] - x[2:4])
    K_c = np.array(fp.K_c)
    np.testing.assert_allclose(tau_m, (1 + K_c) * (tau_ns + tau_nf) - K_c * tau, rtol=1e-13)
    assert np.all(tau_nf != 0)
    tau_m, tau_nf = FastController(fp.replace(enable_fast=False, enable_compensation=False)).output(x, 1.0, tau_ns)
    np.testing.assert_array_equal(tau_nf, 0)
    np.testing.assert_array_equal(tau_m, tau_ns)


def test_fast_state_is_zero_on_the_slow_manifold():
    """On the slow manifold (eqs. 18-19), at rest, tau_nf = 0."""
    fp = FastParams()
    x = plant.rest_state(fp.design_pose)
    tau_0, tau_ns = 2.0, np.array([1.0, -0.5])
    q_b_bar, sigma_bar = plant.slow_manifold(x, tau_0, tau_ns, np.zeros(2), fp.nominal, fp.K_c)
    x[0], x[8:10] = q_b_bar, x[2:4] + sigma_bar
    _, tau_nf = FastController(fp).output(x, tau_0, tau_ns)
    np.testing.assert_allclose(tau_nf, 0, atol=1e-12)


def test_units_reject_bad_parameters_and_inputs():
    with pytest.raises(ParameterError, match="no variable 'K9_0'"):
        SlowUnit(K9_0=1.0)
    unit = SlowUnit(K0_1=-5.0)
    with pytest.raises(ParameterError, match="K_0"):
        unit.initialize(0.0)
    unit = FastUnit(nominal_k_b=0.0)
    with pytest.raises(ParameterError, match="k_b = 0.0"):
        unit.initialize(0.0)
    unit = SlowUnit()
    unit.initialize(0.0)
    unit["dq_1"] = float("nan")
    with pytest.raises(StepError, match="dq_1"):
        unit.do_step(0.0, 1e-3)


def test_slow_unit_state_round_trip_is_bitwise():
    unit = SlowUnit(qd_amplitude_1=0.2, period=2.0)
    unit.initialize(0.0)
    inputs = dict(zip(["q_0", "q_1", "q_2", "dq_1"], [1.9, 0.7, 0.5, 0.1]))
    for k in range(20):
        for n, v in inputs.items():
            unit[n] = v + 0.01 * k
        unit.do_step(k * 1e-3, 1e-3)
    saved = unit.get_state()
    def run():
        out = []
        for k in range(20, 40):
            unit.do_step(k * 1e-3, 1e-3)
            out.append([unit[n] for n in ("tau_0", "tau_ns1", "tau_ns2", "u_rc_1")])
        return out
    first = run()
    unit.set_state(saved)
    assert run() == first


# ---------------------------------------------------------------------------------------------
# ours, not the paper's: design for the sample rate (design_step) and host delay (input_delay)


def test_discrete_fast_lqr_solves_the_discrete_riccati_equation_and_tends_to_eq86():
    from flexrobot.controllers.fast import sampled_fast_model

    fp = FastParams()
    h = 0.01
    fd = fp.replace(design_step=h)
    Phi, Gam = sampled_fast_model(fd, h)
    Q = np.diag([fp.Qf_base, fp.Qf_dbase, fp.Qf_joint, fp.Qf_joint, fp.Qf_djoint, fp.Qf_djoint])
    R = fp.Rf * np.eye(2)
    P = scipy.linalg.solve_discrete_are(Phi, Gam, Q, R)
    K = fast_gain(fd)
    np.testing.assert_allclose(K, np.linalg.solve(R + Gam.T @ P @ Gam, Gam.T @ P @ Phi), rtol=1e-9)
    assert np.abs(np.linalg.eigvals(Phi - Gam @ K)).max() < 1
    # the sampled compensation is a held feedback: for h -> 0 the model is I + h A_f, h B_f of
    # eq. 29 with the compensation, and the discrete LQR (Q, R per step) tends to eq. 86
    A, B = plant.fast_model(plant.rest_state(fp.design_pose), fp.nominal, fp.K_c)
    hf = 1e-6 / np.sqrt(fp.nominal.mu)
    Phi0, Gam0 = sampled_fast_model(fp, 1e-6)
    np.testing.assert_allclose((Phi0 - np.eye(6)) / hf, A, rtol=1e-3, atol=1e-5 * np.abs(A).max())
    np.testing.assert_allclose(Gam0 / hf, B, rtol=1e-3, atol=1e-5 * np.abs(B).max())
    K_small = fast_gain(fp.replace(design_step=1e-6))
    np.testing.assert_allclose(K_small, fast_gain(fp), rtol=2e-3, atol=2e-3 * np.abs(fast_gain(fp)).max())


def test_discrete_virtual_force_gain_tends_to_eq79():
    p = SlowParams()
    K = SlowController(p).K_s
    h = 1e-5
    K_small = SlowController(p.replace(design_step=h)).K_s
    np.testing.assert_allclose(K_small, K, rtol=1e-2, atol=1e-2 * np.abs(K).max())
    assert not np.allclose(SlowController(p.replace(design_step=0.01)).K_s, K, rtol=0.05)


def test_predictor_equals_the_linear_model_integrated_with_the_inputs_held():
    from scipy.integrate import solve_ivp

    from flexrobot.controllers.sampled import Predictor, plant_linear_model

    A, B = plant_linear_model((1.0, 0.8, 1.2), plant.DEFAULT_PARAMS)
    x0 = plant.rest_state((1.0, 0.8, 1.2)) + RNG.normal(0, 1e-3, 20)
    u = RNG.normal(0, 1.0, (3, 3))
    h = 2e-3
    x = x0
    for uj in u:
        x = solve_ivp(lambda t, y: A @ y + B @ uj, (0, h), x, rtol=1e-12, atol=1e-14).y[:, -1]
    np.testing.assert_allclose(Predictor(A, B, 3)(x0, u, h), x, rtol=1e-8, atol=1e-12)
    np.testing.assert_array_equal(Predictor(A, B, 0)(x0, np.zeros((0, 3)), h), x0)
    # the linear model is the plant's: one step of the nonlinear plant from near rest agrees
    x_nl = plant.Integrator(method="rk4").advance(x0, u[0], h)
    err = np.abs(Predictor(A, B, 1)(x0, u[:1], h) - x_nl)
    assert err.max() < 0.05 * np.abs(x_nl - x0)[10:].max()  # second order in the deviation from rest


def test_without_the_new_parameters_the_units_compute_what_they_did():
    """input_delay = 0: sample() is output(); the units' outputs at a step are the memoryless law."""
    fast = FastController(FastParams())
    x = plant.INITIAL_STATE + RNG.normal(0, 1e-2, 20)
    assert fast.history.shape == (0, 3)
    y = np.empty(4)
    fast.sample(np.concatenate([[1.0, 2.0, -1.0], x]), 1e-3, y)
    np.testing.assert_array_equal(y, np.concatenate(fast.output(x, 1.0, np.array([2.0, -1.0]))))
    slow = SlowController(SlowParams())
    inp = random_slow_inputs()
    y = np.empty(15)
    assert slow.sample(0.3, 1e-3, np.concatenate(inp), y) == -1
    np.testing.assert_array_equal(y[:3], SlowController(SlowParams()).output(0.3, *inp)[0])


def test_fast_unit_with_input_delay_predicts_with_its_own_last_output():
    from flexrobot.controllers.sampled import Predictor, plant_linear_model

    unit = FastUnit(input_delay=1)
    x = plant.INITIAL_STATE.copy()
    x[[0, 8, 9]] = [0.001, 0.72, 0.49]
    names = ["tau_0", "tau_ns1", "tau_ns2", *plant.STATE_NAMES]
    values = [3.0, 2.0, -1.0, *x]
    for n, v in zip(names, values):
        unit[n] = v
    unit.initialize(0.0)
    first = np.array([unit["tau_m1"], unit["tau_m2"]])
    np.testing.assert_array_equal(unit.delay_history, [[3.0, *first]])  # applied over [t_0, t_1)
    h = 1e-3
    unit.do_step(0.0, h)
    ctl = unit.controller
    x_pred = Predictor(*plant_linear_model(ctl.params.design_pose, ctl.params.nominal), 1)(x, [[3.0, *first]], h)
    expected, _ = FastController(FastParams()).output(x_pred, 3.0, np.array([2.0, -1.0]))
    np.testing.assert_allclose([unit["tau_m1"], unit["tau_m2"]], expected, rtol=1e-12)
    np.testing.assert_allclose(unit.delay_history[0, 1:], expected, rtol=1e-12)
    saved = unit.get_state()
    unit.do_step(h, h)
    after = [unit["tau_m1"], unit["tau_m2"]]
    unit.set_state(saved)
    unit.do_step(h, h)
    assert [unit["tau_m1"], unit["tau_m2"]] == after  # the history is part of the state


def test_slow_unit_with_input_delay_reports_q_d_at_its_own_time_and_keeps_its_history():
    unit = SlowUnit(input_delay=2, qd_amplitude_1=0.2, period=2.0)
    unit.initialize(0.0)
    for k in range(5):
        unit["dq_1"] = 0.1 * k
        unit.do_step(k * 1e-3, 1e-3)
    assert unit["qd_1"] == pytest.approx(0.8 + 0.2 * np.sin(2 * np.pi * 4e-3 / 2.0), abs=1e-15)
    assert unit.delay_history.shape == (2, 3)
    np.testing.assert_array_equal(unit.delay_history[-1], [unit["tau_0"], unit["tau_ns1"], unit["tau_ns2"]])
    with pytest.raises(ValueError, match="input_delay"):
        SlowParams(input_delay=-1)
    with pytest.raises(ParameterError, match="design_step"):
        FastUnit(design_step=-1.0).initialize(0.0)
