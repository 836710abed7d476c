"""The singular-perturbation decomposition (section 2) against the full model."""

import numpy as np
import pytest

import flexrobot.plant as plant
from flexrobot.plant import PlantParams

K_C = np.array([104.0, 88.0])


def moving_state(seed=3):
    rng = np.random.default_rng(seed)
    x = plant.INITIAL_STATE.copy()
    x[4:8] = rng.normal(0, [0.01, 0.002, 0.01, 0.002])
    x[11:18] = rng.normal(0, 0.3, 7)
    return x


def test_rigid_model_eq26_is_eq24_with_eq25_eliminated():
    """For any ddq, the ddelta of eq. 25 put in eq. 24 gives M ddq + C dq + kappa (eq. 26)."""
    x = moving_state()
    s = plant.slow_model(x, K_c=K_C)
    R11, R12, R21, R22, S11, S12, S21, S22 = s.blocks
    dq, ddelta, delta = x[11:14], x[14:18], x[4:8]
    for ddq in np.random.default_rng(1).normal(size=(5, 3)):
        dddelta = np.linalg.solve(R22, -R21 @ ddq - S21 @ dq - S22 @ ddelta - s.K_delta * delta)
        tau = R11 @ ddq + R12 @ dddelta + S11 @ dq + S12 @ ddelta
        np.testing.assert_allclose(s.M @ ddq + s.C @ dq + s.kappa, tau, rtol=1e-10, atol=1e-10)
    assert np.linalg.eigvalsh(s.M).min() > 0
    np.testing.assert_allclose(s.M, s.M.T, atol=1e-13)


def test_slow_model_is_the_limit_of_stiff_base_and_joints():
    """With k_b, k_m -> infinity and the state on the slow manifold (eqs. 18-19), the full model's
    slow accelerations equal those of the slow model (eq. 22), K_c = 0."""
    stiff = PlantParams(k_b=1e9, k_m1=1e9, k_m2=1e9)
    x = moving_state()
    tau_oj = np.array([5.0, 2.0, -1.0])
    s = plant.slow_model(x, stiff)
    rhs = np.concatenate([tau_oj, -s.K_delta * x[4:8]]) - s.S @ x[11:18]
    dd_slow = np.linalg.solve(s.R, rhs)
    q_b_bar, sigma_bar = plant.slow_manifold(x, tau_oj[0], tau_oj[1:], dd_slow[1:3], stiff)
    y = x.copy()
    y[0] = q_b_bar
    y[8:10] = y[2:4] + sigma_bar
    y[18:20] = y[12:14]  # dsigma = 0 on the manifold
    dx = plant.state_derivative(0, y, np.concatenate([[tau_oj[0]], tau_oj[1:]]), stiff)
    np.testing.assert_allclose(dx[11:18], dd_slow, rtol=1e-6, atol=1e-6)
    assert abs(dx[10]) < 1e-5  # base deformation does not accelerate on the manifold


def test_fast_model_joint_frequencies_match_the_compensated_plant():
    """The fast joints of eq. 29 oscillate at sqrt((1 + k_c) k_m / J_m), close to the full
    linear model's compensated joint modes (209.5 and 229.4 rad/s, docs/paper-corrections.md)."""
    P = plant.DEFAULT_PARAMS
    A, B = plant.fast_model(plant.INITIAL_STATE, K_c=K_C)
    w_fast = np.sort(np.abs(np.linalg.eigvals(A[2:, 2:]).imag))[::2] / np.sqrt(P.mu)
    np.testing.assert_allclose(w_fast, np.sqrt((1 + K_C) * P.K_m / P.J_m)[::-1], rtol=1e-12)
    w_full = plant.natural_frequencies(plant.INITIAL_STATE, K_c=K_C)[[7, 9]]
    np.testing.assert_allclose(w_fast, w_full, rtol=0.01)
    np.testing.assert_array_equal(B[:4], 0)
    np.testing.assert_allclose(np.diag(B[4:]), (1 + K_C) / P.J_m)


def test_fast_model_base_row_from_inverse_mass_matrix():
    x = plant.INITIAL_STATE
    P = plant.DEFAULT_PARAMS
    N = np.linalg.inv(plant.mass_matrix(x))
    A, _ = plant.fast_model(x, K_c=K_C)
    assert A[1, 0] == pytest.approx(-N[0, 0] * P.mu * P.k_b)
    np.testing.assert_allclose(A[1, 2:4], N[0, 2:4] * P.mu * P.K_m)
