"""Fast-subsystem controller: LQR on base and joint deformation (eqs. 27-29, 84-86) and the
joint-flexibility compensation (eq. 13).

    q_f = [(q_b - q_b_bar) / mu, dq_b / sqrt(mu), (sigma - sigma_bar) / mu, dsigma / sqrt(mu)]
    tau_nf = -R_f^-1 B_f^T P_f q_f                                             (eq. 85)
    tau_n = tau_ns + tau_nf                                                    (eq. 14)
    tau_m = (I + K_c) tau_n - K_c tau,   tau = K_m sigma                       (eq. 13)

q_b_bar and sigma_bar are the slow-manifold values of eqs. 18-19 at the measured slow state, with
ddq_j taken as 0 in eq. 18 (a documented choice: its weight (I + K_c)^-1 J_m is 1e-3 kg.m2 with
the paper's K_c). A_f, B_f come from the nominal model at the target pose, at rest, and are held
fixed; tau uses the nominal joint stiffness. With compensation off, K_c = 0 in the design and in
eq. 13 (tau_m = tau_n). Q_f = diag(Qf_base, Qf_dbase, Qf_joint I_2, Qf_djoint I_2), R_f = Rf I_2
(the paper gives none). Memoryless: tau_m at t_k depends only on the inputs at t_k.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..plant.decomposition import _base_manifold, fast_model
from ..plant.model import N_Q, P_KB, rest_state
from .params import FastParams
from .slow import lqr


def fast_gain(params: FastParams) -> np.ndarray:
    """K_f (2x6) with tau_nf = -K_f q_f (eqs. 84-86)."""
    A, B = fast_model(rest_state(params.design_pose), params.nominal, params.effective_K_c)
    Q = np.diag([params.Qf_base, params.Qf_dbase, params.Qf_joint, params.Qf_joint,
                 params.Qf_djoint, params.Qf_djoint])
    return lqr(A, B, Q, params.Rf * np.eye(2))


class FastController:
    """The memoryless fast controller: ``output(x, tau_0, tau_ns) -> (tau_m, tau_nf)``."""

    def __init__(self, params: FastParams | None = None):
        p = FastParams() if params is None else params
        self.params = p
        self.K_c = p.effective_K_c
        self.K_f = fast_gain(p) if p.enable_fast else np.zeros((2, 6))
        mu = p.nominal.mu
        self._scale = np.array([1 / mu, 1 / np.sqrt(mu), 1 / mu, 1 / mu, 1 / np.sqrt(mu), 1 / np.sqrt(mu)])

    def output(self, x, tau_0: float, tau_ns):
        """tau_m (2,) and tau_nf (2,) from the plant state x (20,) and the slow torques."""
        P = self.params.nominal
        return _fast_output(x, float(tau_0), tau_ns, P.packed, P.gram, self.K_f, self._scale,
                            self.K_c, P.K_m, self.params.enable_fast)


@njit(cache=True)
def _fast_output(x, tau_0, tau_ns, p, G, K_f, scale, K_c, K_m, enable_fast):
    """Eqs. 18-19 (ddq_j = 0), 85, 14 and 13 at one sample: (tau_m, tau_nf)."""
    sigma = x[8:10] - x[2:4]
    tau_nf = np.zeros(2)
    if enable_fast:
        xb = x.copy()
        xb[0] = 0.0
        xb[N_Q] = 0.0
        q_b_bar = _base_manifold(xb, p, G, tau_0, tau_ns) / p[P_KB]
        dev = np.empty(6)
        dev[0] = x[0] - q_b_bar
        dev[1] = x[N_Q]
        dev[2:4] = sigma - tau_ns / K_m
        dev[4:6] = x[18:20] - x[12:14]
        tau_nf = -(K_f @ (dev * scale))
    tau_n = tau_ns + tau_nf
    tau_m = (1.0 + K_c) * tau_n - K_c * (K_m * sigma)
    return tau_m, tau_nf
