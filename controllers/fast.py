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

Ours, not the paper's, each off by default (docs/reproduction.md):

``design_step`` h_d > 0 (s)
    K_f from the discrete LQR on the zero-order-hold model of the fast subsystem over h_d, with
    the compensation of eq. 13 applied as what it is in a sampled controller, a feedback held over
    the step: with A_f0, B_f0 the fast model of eq. 29 without compensation (K_c = 0; its input
    is the deviation v of the motor torque from its slow-manifold value) and (Phi_0, Gamma_0) its
    ZOH model over h_d / sqrt(mu) in fast time, eq. 13 gives
    v_k = (I + K_c) tau_nf,k - K_c K_mf q_f3,k, so::

        q_f,k+1 = (Phi_0 - Gamma_0 K_c K_mf C_3) q_f,k + Gamma_0 (I + K_c) tau_nf,k
        tau_nf,k = -K_f q_f,k,  K_f = dlqr(Phi_c, Gamma_c, Q_f, R_f)

    (Q_f, R_f as in eq. 84; the discrete cost sum_k is the continuous one over steps of h_d up to a
    common factor, which does not change K_f.) design_step = 0 is the continuous eq. 86.
``input_delay`` d (steps)
    the host applies tau_m computed at t_k over [t_k + d h, t_k + (d + 1) h) (d = 1 under a Jacobi
    master, 0 under Gauss-Seidel). With d > 0 the unit predicts the plant state d steps ahead on
    the nominal plant linearized about rest at ``design_pose`` (:func:`plant_linear_model`), with
    the motor torques it output over the last d steps and the base torque it reads now, and
    evaluates eqs. 18-19, 85, 14 and 13 on that prediction. Its past outputs are its state.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..plant.decomposition import base_manifold_into, fast_model
from ..plant.model import N_Q, N_X, P_KB, WS_SIZE, rest_state, work_views
from ..contract import StepError
from ..contract.lazy import compiled
from .kernels import matrix, matvec, pack, vector
from .params import FastParams
from .sampled import Predictor, dlqr, one_thread, plant_linear_model, zoh
from .slow import lqr


def _weights(params: FastParams):
    Q = np.diag([params.Qf_base, params.Qf_dbase, params.Qf_joint, params.Qf_joint,
                 params.Qf_djoint, params.Qf_djoint])
    return Q, params.Rf * np.eye(2)


def fast_gain(params: FastParams) -> np.ndarray:
    """K_f (2x6) with tau_nf = -K_f q_f: eqs. 84-86 (continuous), or with ``design_step`` > 0 the
    discrete LQR on the sampled fast subsystem (ours, see the module docstring)."""
    if params.design_step > 0:
        Phi, Gamma = sampled_fast_model(params, params.design_step)
        return dlqr(Phi, Gamma, *_weights(params))
    A, B = fast_model(rest_state(params.design_pose), params.nominal, params.effective_K_c)
    return lqr(A, B, *_weights(params))


def sampled_fast_model(params: FastParams, h: float):
    """(Phi_c, Gamma_c) (6x6, 6x2): the fast subsystem of eq. 29 over one step h with tau_nf and
    the compensation of eq. 13 held over the step (ours; the module docstring)."""
    P = params.nominal
    A0, B0 = fast_model(rest_state(params.design_pose), P, np.zeros(2))
    Phi0, Gamma0 = zoh(A0, B0, h / np.sqrt(P.mu))
    K_c = params.effective_K_c
    C3 = np.zeros((2, 6))
    C3[:, 2:4] = np.eye(2)
    return Phi0 - Gamma0 @ np.diag(K_c * P.mu * P.K_m) @ C3, Gamma0 @ np.diag(1.0 + K_c)


class FastController:
    """The memoryless fast controller: ``output(x, tau_0, tau_ns) -> (tau_m, tau_nf)``.

    The sampling methods take ``u = [tau_0, tau_ns1, tau_ns2, x (20)]``, the inputs of the
    FastLQR unit in its order, and write ``y = [tau_m (2), tau_nf (2)]``.
    """

    @one_thread  # the gain, bit for bit whatever the threads (sampled.one_thread)
    def __init__(self, params: FastParams | None = None):
        p = FastParams() if params is None else params
        self.params = p
        self.K_c = p.effective_K_c
        self.K_f = fast_gain(p) if p.enable_fast else np.zeros((2, 6))
        mu = p.nominal.mu
        self._scale = np.array([1 / mu, 1 / np.sqrt(mu), 1 / mu, 1 / mu, 1 / np.sqrt(mu), 1 / np.sqrt(mu)])
        P = p.nominal
        #: kernel(u, y, data) -> False when an input is not finite: the outputs without
        #: input_delay (_fast_output); data: everything it works with besides u and y (packed)
        self.kernel = compiled(_fast_output, "boolean(float64[::1], float64[::1], float64[::1])")
        self.data = pack(P.packed, P.gram, self.K_f, self._scale, np.concatenate([self.K_c, P.K_m]),
                         [p.enable_fast], np.zeros(N_X), np.zeros(8), np.zeros(WS_SIZE))[0]
        d = p.input_delay
        self.predictor = Predictor(*plant_linear_model(p.design_pose, p.nominal), d) if d else None
        #: (d, 3) the inputs [tau_0, tau_m1, tau_m2] the plant gets over the next d steps, oldest first
        self.history = np.zeros((d, 3))
        self._predicted = np.empty(3 + 20)  #: u with the predicted state

    def output_into(self, u, y) -> None:
        """y from u (the class docstring); StepError when an input is not finite."""
        _finite(_fast_output(u, y, self.data))

    def output(self, x, tau_0: float, tau_ns):
        """tau_m (2,) and tau_nf (2,) from the plant state x (20,) and the slow torques."""
        y = np.empty(4)
        self.output_into(np.concatenate([[tau_0], np.ravel(tau_ns), np.ravel(x)], dtype=float), y)
        return y[0:2], y[2:4]

    def start(self, u, y) -> None:
        """The outputs at t_0 (no prediction: nothing was applied before); they fill the history
        (a host with a delay applies them over the first d steps)."""
        self.output_into(u, y)
        self.history[:, 0] = u[0]
        self.history[:, 1:] = y[0:2]

    def sample(self, u, h: float, y) -> None:
        """The outputs at t_k for a step h: with input_delay d > 0, on the state predicted for
        t_k + d h (the base torque read now taken as held over the d steps); u and y: the unit's
        arrays (float64, contiguous)."""
        if self.predictor is None:
            return _finite(self.kernel(u, y, self.data))
        hist, predicted = self.history, self._predicted
        hist[:, 0] = u[0]
        predicted[:3] = u[:3]
        predicted[3:] = self.predictor(u[3:], hist, h)
        self.output_into(predicted, y)
        hist[:-1] = hist[1:]
        hist[-1, 1:] = y[0:2]


def _finite(ok: bool) -> None:
    """StepError unless _fast_output found its inputs finite."""
    if not ok:
        raise StepError("an input of the fast controller is not finite")


# The arrays of _fast_output, packed in one (controllers.kernels), in this order: the nominal
# plant's p and G, K_f, scale, gains = [K_c (2), K_m (2)], [enable_fast], and scratch space: the
# state put on mu = 0 (20), [dev * scale (6), K_f (dev * scale) (2)] and the right-hand side's work
# arrays (model.work_views: zeros when packed).
_P, _G, _KF, _SCALE, _GAINS, _ENABLE, _XB, _DEV, _WS = range(9)


@njit(cache=True)
def _fast_output(u, y, data):
    """Eqs. 18-19 (ddq_j = 0), 85, 14 and 13 at one sample from u = [tau_0, tau_ns (2), x (20)]
    into y = [tau_m (2), tau_nf (2)]; False (y unchanged) when an input is not finite."""
    for i in range(u.size):
        if not np.isfinite(u[i]):
            return False
    p, G, K_f, scale = vector(data, _P), matrix(data, _G), matrix(data, _KF), vector(data, _SCALE)
    K_c1, K_c2, K_m1, K_m2 = vector(data, _GAINS)
    tau_0, tau_ns1, tau_ns2, x = u[0], u[1], u[2], u[3:]
    sigma1 = x[8] - x[2]
    sigma2 = x[9] - x[3]
    tau_nf1 = tau_nf2 = 0.0
    if vector(data, _ENABLE)[0] != 0:
        xb = vector(data, _XB)
        xb[:] = x
        xb[0] = 0.0
        xb[N_Q] = 0.0
        q_b_bar = base_manifold_into(xb, p, G, tau_0, tau_ns1, tau_ns2,
                                      work_views(vector(data, _WS))) / p[P_KB]
        dev = vector(data, _DEV)
        dev[0] = (x[0] - q_b_bar) * scale[0]
        dev[1] = x[N_Q] * scale[1]
        dev[2] = (sigma1 - tau_ns1 / K_m1) * scale[2]
        dev[3] = (sigma2 - tau_ns2 / K_m2) * scale[3]
        dev[4] = (x[18] - x[12]) * scale[4]
        dev[5] = (x[19] - x[13]) * scale[5]
        matvec(K_f, dev[0:6], dev[6:8])
        tau_nf1, tau_nf2 = -dev[6], -dev[7]
    tau_n1 = tau_ns1 + tau_nf1
    tau_n2 = tau_ns2 + tau_nf2
    y[0] = (1.0 + K_c1) * tau_n1 - K_c1 * (K_m1 * sigma1)
    y[1] = (1.0 + K_c2) * tau_n2 - K_c2 * (K_m2 * sigma2)
    y[2], y[3] = tau_nf1, tau_nf2
    return True
