"""Singular-perturbation decomposition of the plant (paper, section 2) and its linear modes.

With the compensation tau_m = (I + K_c) tau_n - K_c tau (eq. 13) and mu = 1 / min(k_b, k_m1,
k_m2), the slow variables are q_ojd = [q_0, q_1, q_2, delta_11, ..., delta_22] and the fast ones
q_b and sigma = q_m - q_j. "Bar" quantities are evaluated at mu = 0, i.e. on q_b = dq_b = 0.

Everything here is plain numpy on top of :mod:`flexrobot.plant.model`; it serves the controllers'
design (with the controller's own nominal parameters) and the analysis of the plant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg

from numba import njit

from .model import (N_Q, P_KD, as_state, coriolis_matrix, ldl_solve_into, mass_and_h_at, mass_matrix,
                    workspace)
from .params import DEFAULT_PARAMS, PlantParams


def _K_c(K_c) -> np.ndarray:
    """K_c as its diagonal (2,); K_c = None means no compensation (zeros)."""
    if K_c is None:
        return np.zeros(2)
    K_c = np.asarray(K_c, dtype=float)
    return np.diag(K_c).copy() if K_c.ndim == 2 else K_c


def _bar(x) -> np.ndarray:
    """The state on mu = 0: q_b = dq_b = 0."""
    x = as_state(x).copy()
    x[0] = 0.0
    x[N_Q] = 0.0
    return x


@dataclass(frozen=True)
class SlowModel:
    """The slow subsystem (eqs. 22-26) at one state.

    R ddq_ojd + S dq_ojd + [0; K_delta delta] = [tau_oj; 0]            (eq. 22, 7 coordinates)
    M ddq + C dq + kappa = tau_oj                                      (eq. 26, q = [q_0, q_1, q_2])
    """

    R: np.ndarray  #: (7, 7) R = D_aa + blockdiag(0, (I + K_c)^-1 J_m, 0_4)
    S: np.ndarray  #: (7, 7) S = H_aa
    M: np.ndarray  #: (3, 3) M = R11 - R12 R22^-1 R21
    C: np.ndarray  #: (3, 3) C = S11 - R12 R22^-1 S21
    kappa: np.ndarray  #: (3,) kappa = (S12 - R12 R22^-1 S22) ddelta - R12 R22^-1 K_delta delta
    K_delta: np.ndarray  #: (4,) modal stiffness

    @property
    def blocks(self):
        """(R11, R12, R21, R22, S11, S12, S21, S22): the partition of eq. 23 (3 + 4)."""
        R, S = self.R, self.S
        return R[:3, :3], R[:3, 3:], R[3:, :3], R[3:, 3:], S[:3, :3], S[:3, 3:], S[3:, :3], S[3:, 3:]


def slow_model(x, params: PlantParams | None = None, K_c=None) -> SlowModel:
    """The slow model R, S, M, C, kappa (eqs. 22-26) at state x (20,), K_c diagonal (2,)."""
    P = DEFAULT_PARAMS if params is None else params
    xb = _bar(x)
    R = mass_matrix(xb, P)[1:, 1:].copy()
    S = coriolis_matrix(xb, P)[1:, 1:]
    R[1:3, 1:3] += np.diag(P.J_m / (1.0 + _K_c(K_c)))
    R11, R12, R21, R22 = R[:3, :3], R[:3, 3:], R[3:, :3], R[3:, 3:]
    S11, S12, S21, S22 = S[:3, :3], S[:3, 3:], S[3:, :3], S[3:, 3:]
    Z = np.linalg.solve(R22, np.column_stack([R21, S21, S22]))
    R22_inv_R21, R22_inv_S21, R22_inv_S22 = Z[:, :3], Z[:, 3:6], Z[:, 6:]
    M = R11 - R12 @ R22_inv_R21
    C = S11 - R12 @ R22_inv_S21
    delta, ddelta = xb[4:8], xb[N_Q + 4:N_Q + 8]
    kappa = (S12 - R12 @ R22_inv_S22) @ ddelta - R12 @ np.linalg.solve(R22, P.k_delta * delta)
    return SlowModel(R=R, S=S, M=M, C=C, kappa=kappa, K_delta=P.k_delta.copy())


def _inverse_blocks(xb, P: PlantParams):
    """N = D^-1 (eq. 17) on mu = 0: N11 (scalar) and N12 (7,)."""
    N = np.linalg.inv(mass_matrix(xb, P))
    return N[0, 0], N[0, 1:]


@njit(cache=True)
def base_manifold(x, p, G, tau_0, joint_torque):
    """base_manifold_into with a work array of its own."""
    return base_manifold_into(x, p, G, tau_0, joint_torque[0], joint_torque[1], workspace())


@njit(cache=True, inline="always")
def base_manifold_into(x, p, G, tau_0, joint_torque_1, joint_torque_2, ws):
    """k_b q_b_bar of eq. 19 at the state x (20,) already put on mu = 0 (q_b = dq_b = 0); ws: the
    right-hand side's work arrays.

    With dq_b = 0, H dq = h, so H_ba dq = h_b and H_aa dq = h_a; N12 / N11 is the first row of
    D^-1 divided by its first entry.
    """
    mass_and_h_at(x, p, G, ws)
    D, h, n = ws[4], ws[5], ws[6]
    n[:] = 0.0  # e_0, then the first column of D^-1
    n[0] = 1.0
    ldl_solve_into(D, n)
    acc = 0.0  # N12 (g - h_a), g = [tau_0, joint torques, -K_delta delta]
    acc += n[1] * (tau_0 - h[1])
    acc += n[2] * (joint_torque_1 - h[2])
    acc += n[3] * (joint_torque_2 - h[3])
    for j in range(4):
        acc += n[4 + j] * (-p[P_KD + j] * x[4 + j] - h[4 + j])
    return -h[0] + acc / n[0]


def slow_manifold(x, tau_0: float, tau_ns, ddq_j, params: PlantParams | None = None, K_c=None):
    """Quasi-steady base and joint deformation (q_b_bar, sigma_bar) on the slow manifold.

    Eq. 18: K_m sigma_bar = tau_ns - (I + K_c)^-1 J_m ddq_j.
    Eq. 19: k_b q_b_bar = -H_ba dq_ojd - N11^-1 N12 H_aa dq_ojd
                          + N11^-1 N12 [tau_0; K_m sigma_bar; -K_delta delta].
    x: the state (20,) (its slow part is used), tau_0 (N.m), tau_ns (2,) (N.m), ddq_j (2,)
    (rad/s^2), K_c diagonal (2,). Returns q_b_bar (m) and sigma_bar (2,) (rad).
    """
    P = DEFAULT_PARAMS if params is None else params
    xb = _bar(x)
    joint_torque = np.asarray(tau_ns, float) - P.J_m / (1.0 + _K_c(K_c)) * np.asarray(ddq_j, float)
    sigma_bar = joint_torque / P.K_m
    q_b_bar = base_manifold(xb, P.packed, P.gram, float(tau_0), joint_torque) / P.k_b
    return q_b_bar, sigma_bar


def fast_model(x, params: PlantParams | None = None, K_c=None):
    """The fast subsystem dq_f/dt_f = A_f q_f + B_f tau_nf (eqs. 27-29) at state x.

    Fast time t_f = t / sqrt(mu); q_f = [q_f1, q_f2, q_f3 (2), q_f4 (2)] with
    q_f1 = (q_b - q_b_bar) / mu, q_f2 = dq_b / sqrt(mu), q_f3 = (sigma - sigma_bar) / mu,
    q_f4 = dsigma / sqrt(mu). A_f (6x6), B_f (6x2), with k_bf = mu k_b, K_mf = mu K_m and
    N12* the entries of N12 at q_1, q_2 (eq. 27).
    """
    P = DEFAULT_PARAMS if params is None else params
    N11, N12 = _inverse_blocks(_bar(x), P)
    mu = P.mu
    gain = (1.0 + _K_c(K_c)) / P.J_m  # J_m^-1 (I + K_c)
    A = np.zeros((6, 6))
    A[0, 1] = 1.0
    A[1, 0] = -N11 * mu * P.k_b
    A[1, 2:4] = N12[1:3] * mu * P.K_m
    A[2:4, 4:6] = np.eye(2)
    A[4:6, 2:4] = -np.diag(gain * mu * P.K_m)
    B = np.zeros((6, 2))
    B[4:6] = np.diag(gain)
    return A, B


def linearized_system(x, params: PlantParams | None = None, K_c=None):
    """Mass and stiffness matrices (10x10) of the plant linearized about rest at pose x.

    Any pose with q_b = 0, delta = 0 and q_m = q_j is an equilibrium with no input. With K_c the
    rotor inertia is J_m (I + K_c)^-1, the compensated joints of eq. 13 (tau_n = 0).
    """
    P = DEFAULT_PARAMS if params is None else params
    x = as_state(x)
    M = np.zeros((N_Q, N_Q))
    M[:8, :8] = mass_matrix(x, P)
    M[8:, 8:] = np.diag(P.J_m / (1.0 + _K_c(K_c)))
    K = np.zeros((N_Q, N_Q))
    K[0, 0] = P.k_b
    K[4:8, 4:8] = np.diag(P.k_delta)
    for i, k in enumerate(P.K_m):
        j, m = 2 + i, 8 + i
        K[j, j] += k
        K[m, m] += k
        K[j, m] -= k
        K[m, j] -= k
    return M, K


def natural_frequencies(x, params: PlantParams | None = None, K_c=None) -> np.ndarray:
    """The 10 natural frequencies (rad/s, ascending; three are zero) about rest at pose x."""
    M, K = linearized_system(x, params, K_c)
    w2 = scipy.linalg.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(w2, 0.0, None))
