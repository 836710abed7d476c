"""Slow-subsystem controller: ILRC (eqs. 45-48) and ILRCI with virtual force (eqs. 69-79).

Per axis i of q = [q_0, q_1, q_2] (base attitude, joint 1, joint 2)::

    e_h = q_d - q_h,  de_h'' + a de_h' + b e_h = F                       (eq. 69, command generator)
    e_r = q_h - q,    s_r = de_r + tanh(e_r)                             (hybrid error, eq. 45)
    tau_oj = K_0 tanh(s_r) + K_1 tanh(e_r) + K_2 sgn(s_r)
             + sat_gamma(Q_0 z_0 + sum_k Q_k dz_k)                          (eqs. 46, 70)
    z_0' = Q_0 s_r,   z_k'' + (k w)^2 z_k = Q_k s_r,  k = 1..N            (eqs. 47, 71, errata)
    F = -R_s^-1 B_s^T P_s q_s,  q_s = [delta, e, ddelta, de],  e = q_d - q  (eqs. 73-79)

With the virtual force off, q_h = q_d and this is the ILRC of eqs. 45-48. tau_oj = [tau_0,
tau_ns1, tau_ns2] (N.m). |tau_oj,i| <= k_0,i + k_1,i + k_2,i + gamma_i always (eq. 49).

As a sampled-data unit it reads q, dq, delta, ddelta at t_k, holds tau_oj over [t_k, t_k+1) and
advances its linear states (z_0, z_k, dz_k, e_h, de_h) exactly over the step (zero-order hold of
s_r and F).

Not in the paper, off by default, for robustness studies: ``rc_leakage`` (z_0' = Q_0 s - lambda z_0),
``rc_damping`` (z_k'' + 2 zeta k w z_k' + (k w)^2 z_k = Q_k s), ``anti_windup`` (the RC states
stop integrating on an axis while its RC sum is saturated and s_r pushes it further), and
``boundary_layer`` phi > 0 replacing sgn(s) by sat(s / phi).

Ours, off by default, for a slow sample rate: ``design_step`` h_d > 0 (s) computes the virtual
force gain by the discrete LQR on the zero-order-hold model of eq. 75 over h_d (F is held over
the step, as the unit holds it: q_s,k+1 = Phi_s q_s,k + Gamma_s F_k, F_k = -K_s q_s,k, with the
weights of eq. 77), instead of the continuous eq. 78-79.

Ours, off by default, for a host with a delay (docs/reproduction.md): ``input_delay`` d > 0
(steps) says that the joint torques computed at t_k act on the plant over [t_k + d h,
t_k + (d + 1) h) (d = 2 under a Jacobi master: slow -> fast -> plant). The unit then evaluates
the law at t_k + d h on the slow state predicted that far on its nominal slow model (eq. 22 at
the target offset, at rest, linearized: R ddq_ojd + [0; K_delta delta] = [tau_oj; 0]) driven by
its own last d outputs (the base torque, which arrives one step earlier under Jacobi, is taken
with the same delay). Its past outputs are its state.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from numba import njit

from ..plant.decomposition import slow_model
from ..plant.model import rest_state
from ..contract import StepError
from ..contract.lazy import compiled
from .kernels import matrix, matvec, pack, vector
from .params import PAPER_GAINS, SlowParams  # noqa: F401 - PAPER_GAINS: part of this module's API
from .sampled import Predictor, dlqr, one_thread, zoh


def desired_torque(params: SlowParams, t) -> np.ndarray:
    """tau_d(t) of eq. 40 on the nominal model at delta = 0: M(q_d) ddq_d + C(q_d, dq_d) dq_d."""
    out = []
    for ti in np.atleast_1d(t):
        qd, dqd, ddqd = params.trajectory(ti)
        s = slow_model(rest_state(qd, dqd), params.nominal, params.K_c)
        out.append(s.M @ ddqd + s.C @ dqd + s.kappa)
    return np.array(out)


def gamma_eq42(params: SlowParams, samples: int = 200) -> np.ndarray:
    """The saturation bounds of eq. 42 (see SlowParams)."""
    T = params.trajectory.period
    times = [0.0] if params.trajectory.is_constant else np.linspace(0.0, T, samples, endpoint=False)
    tau_d = desired_torque(params, times)
    k_sum = np.add(np.add(params.K_0, params.K_1), params.K_2)
    return params.gamma_margin * np.abs(tau_d).max(axis=0) + params.gamma_floor * k_sum


def saturation_bounds(params: SlowParams) -> np.ndarray:
    """gamma (3,), N.m: as given, or from eq. 42 (gamma_eq42) when the parameters leave it unset."""
    return gamma_eq42(params) if params.gamma is None else np.array(params.gamma, dtype=float)


def input_bound(params: SlowParams) -> np.ndarray:
    """k_0,i + k_1,i + k_2,i + gamma_i (3,), N.m: the bound of abs(tau_oj,i) (eq. 49)."""
    return np.add(np.add(params.K_0, params.K_1), params.K_2) + saturation_bounds(params)


def virtual_force_model(params: SlowParams):
    """(A_s, B_s) of eq. 75 (14x14, 14x3) at the target offset, at rest, nominal model.

    q_s = [delta (4), e (3), ddelta (4), de (3)]. From eqs. 73-74 (errata: K_s is K_delta and B_s
    follows from eq. 74): the third block row of B_s is +R22^-1 R21 (F enters ddq = ... - F and
    ddelta = -R22^-1 R21 ddq - ...), the fourth is I.
    """
    s = slow_model(rest_state(params.trajectory.offset), params.nominal, params.K_c)
    _, _, R21, R22, _, _, _, S22 = s.blocks
    a, b = np.diag(params.a), np.diag(params.b)
    R22_inv = np.linalg.inv(R22)
    A = np.zeros((14, 14))
    A[0:4, 7:11] = np.eye(4)
    A[4:7, 11:14] = np.eye(3)
    A[7:11, 0:4] = -R22_inv * s.K_delta  # -R22^-1 K_delta
    A[7:11, 4:7] = -R22_inv @ R21 @ b
    A[7:11, 7:11] = -R22_inv @ S22
    A[7:11, 11:14] = -R22_inv @ R21 @ a
    A[11:14, 4:7] = -b
    A[11:14, 11:14] = -a
    B = np.zeros((14, 3))
    B[7:11] = R22_inv @ R21
    B[11:14] = np.eye(3)
    return A, B


@one_thread
def lqr(A, B, Q, R):
    """K = R^-1 B^T P with P the stabilizing solution of P A + A^T P - P B R^-1 B^T P + Q = 0."""
    P = scipy.linalg.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ P)


def virtual_force_gain(params: SlowParams) -> np.ndarray:
    """K_s (3x14) with F = -K_s q_s (eq. 79); with ``design_step`` > 0 the discrete LQR on the
    ZOH model of eq. 75 over that step (ours)."""
    A, B = virtual_force_model(params)
    Q = np.diag(np.repeat([params.Qs_delta, params.Qs_e, params.Qs_ddelta, params.Qs_de],
                          [4, 3, 4, 3]))
    if params.design_step > 0:
        return dlqr(*zoh(A, B, params.design_step), Q, params.Rs * np.eye(3))
    return lqr(A, B, Q, params.Rs * np.eye(3))


def slow_linear_model(params: SlowParams):
    """(A, B) (14x14, 14x3) of the slow model (eq. 22) linearized about rest at the target offset,
    nominal model: state [q (3), delta (4), dq (3), ddelta (4)], input tau_oj (ours, for the
    delay prediction)."""
    s = slow_model(rest_state(params.trajectory.offset), params.nominal, params.K_c)
    K = np.zeros((7, 7))
    K[3:, 3:] = np.diag(s.K_delta)
    E = np.zeros((7, 3))
    E[:3] = np.eye(3)
    A = np.zeros((14, 14))
    A[:7, 7:] = np.eye(7)
    A[7:, :7] = -np.linalg.solve(s.R, K)
    B = np.zeros((14, 3))
    B[7:] = np.linalg.solve(s.R, E)
    return A, B


# The arrays of the per-step kernels, packed in one (controllers.kernels), in this order: the
# trajectory (offset, cos, sin, kw), K_s, C, gains = [K_0, K_1, K_2, gamma] (4, 3), the ZOH
# model (Ad, Bd) of the linear states for the step, the settings, the linear states w, last =
# [s_r, F] (what they integrate over the step) and scratch space.
_OFFSET, _COS, _SIN, _KW, _KS, _C, _GAINS, _AD, _BD, _SETTINGS, _W, _LAST, _SCRATCH = range(13)
_PHI, _EH, _ENABLE_RC, _ANTI_WINDUP = range(4)  #: the settings; phi: the boundary layer


@njit(cache=True)
def _trajectory_into(t, data, qd, dqd):
    """(q_d, dq_d) at t into qd, dqd: offset + sum_k [a_k cos(k w t) + b_k sin(k w t)]
    (Trajectory)."""
    offset, cos, sin, kw = vector(data, _OFFSET), matrix(data, _COS), matrix(data, _SIN), vector(data, _KW)
    if kw.size == 0:
        qd[:] = offset
        dqd[:] = 0.0
        return
    qd[:] = 0.0
    dqd[:] = 0.0
    for k in range(kw.size):
        c, s = np.cos(kw[k] * t), np.sin(kw[k] * t)
        for i in range(3):
            qd[i] += cos[k, i] * c + sin[k, i] * s
            dqd[i] += kw[k] * (sin[k, i] * c - cos[k, i] * s)
    for i in range(3):
        qd[i] = offset[i] + qd[i]


@njit(cache=True)
def _first_nonfinite(u) -> int:
    for i in range(u.size):
        if not np.isfinite(u[i]):
            return i
    return -1


@njit(cache=True)
def _slow_sample(t, t_law, m, y, data):
    """Eqs. 45-48, 69-70 and 79 at one sample, in place: from the slow state m = [q (3), dq (3),
    delta (4), ddelta (4)] the law at t_law into y = [tau_oj, q_d (at t), q_h, F, sat(RC)] (15,)
    and last = [s_r, F] (6,), what the linear states integrate over the step. Returns the index
    of the first non-finite entry of m, or -1."""
    bad = _first_nonfinite(m)
    if bad >= 0:
        return bad
    K_s, C, gains, settings = matrix(data, _KS), matrix(data, _C), matrix(data, _GAINS), vector(data, _SETTINGS)
    w, last, scratch = vector(data, _W), vector(data, _LAST), vector(data, _SCRATCH)
    qs, F, rc, qd, dqd, qd_out = (scratch[0:14], scratch[14:17], scratch[17:20], scratch[20:23],
                                  scratch[23:26], scratch[26:29])
    phi, eh, enable_rc = settings[_PHI], int(settings[_EH]), settings[_ENABLE_RC] != 0
    _trajectory_into(t_law, data, qd, dqd)
    for i in range(4):  # qs = [delta, qd - q, ddelta, dqd - dq]
        qs[i], qs[7 + i] = m[6 + i], m[10 + i]
    for i in range(3):
        qs[4 + i], qs[11 + i] = qd[i] - m[i], dqd[i] - m[3 + i]
    matvec(K_s, qs, F)
    if enable_rc:
        matvec(C, w, rc)
    else:
        rc[:] = 0.0
    if t_law == t:
        qd_out[:] = qd
    else:
        _trajectory_into(t, data, qd_out, scratch[29:32])
    for i in range(3):  # per axis, scalar: no temporaries
        qh = qd[i] - w[eh + i]
        e_r = qh - m[i]
        s = ((dqd[i] - w[eh + 3 + i]) - m[3 + i]) + np.tanh(e_r)
        sgn = min(max(s / phi, -1.0), 1.0) if phi > 0 else np.sign(s)
        gamma = gains[3, i]
        u_rc = min(max(rc[i], -gamma), gamma)
        y[i] = gains[0, i] * np.tanh(s) + gains[1, i] * np.tanh(e_r) + gains[2, i] * sgn + u_rc
        y[3 + i], y[6 + i], y[9 + i], y[12 + i] = qd_out[i], qh, -F[i], u_rc
        last[i] = s if enable_rc else 0.0
        last[3 + i] = -F[i]
        if settings[_ANTI_WINDUP] != 0 and abs(rc[i]) > gamma and last[i] * rc[i] > 0:
            last[i] = 0.0
    return -1


@njit(cache=True)
def _slow_advance(data):
    """w <- Ad w + Bd last: the linear states over one step with s_r and F held (ZOH). Per axis i
    the states are z_0 and blocks of two, (z_k, dz_k) for each harmonic and (e_h, de_h), which
    move on their own (A is block diagonal, so is Ad), driven by the axis's s_r (last[i]) or, for
    e_h, its F (last[3 + i]): the products skip the zeros of Ad and Bd."""
    w, scratch = vector(data, _W), vector(data, _SCRATCH)
    Ad, Bd, last = matrix(data, _AD), matrix(data, _BD), vector(data, _LAST)
    eh = int(vector(data, _SETTINGS)[_EH])
    w_new = scratch[32:32 + w.size]
    for i in range(3):
        w_new[i] = Ad[i, i] * w[i] + Bd[i, i] * last[i]
        for b in range(3, eh + 1, 6):
            z, dz, u = b + i, b + 3 + i, i if b < eh else 3 + i
            w_new[z] = (Ad[z, z] * w[z] + Ad[z, dz] * w[dz]) + Bd[z, u] * last[u]
            w_new[dz] = (Ad[dz, z] * w[z] + Ad[dz, dz] * w[dz]) + Bd[dz, u] * last[u]
    w[:] = w_new


@njit(cache=True)
def _slow_step(t, m, y, data):
    """_slow_sample at t, then _slow_advance over the step: one sampled-data step in one call
    (compiled for _STEP)."""
    bad = _slow_sample(t, t, m, y, data)
    if bad < 0:
        _slow_advance(data)
    return bad


_STEP = "int64(float64, float64[::1], float64[::1], float64[::1])"  #: of _slow_step (plant.model.compiled)


class SlowController:
    """The sampled-data ILRC / ILRCI. ``output(t, q, dq, delta, ddelta)`` computes the torques at
    t_k; ``advance(h)`` then moves the internal states to t_k + h."""

    @one_thread  # the gains, bit for bit whatever the threads (sampled.one_thread)
    def __init__(self, params: SlowParams | None = None):
        p = SlowParams() if params is None else params
        self.params = p
        self.gains = np.array([p.K_0, p.K_1, p.K_2, saturation_bounds(p)], dtype=float)  # (4, 3) for the kernel
        self.K_0, self.K_1, self.K_2, self.gamma = self.gains
        self.K_s = virtual_force_gain(p) if p.enable_virtual_force else np.zeros((3, 14))
        tr = p.trajectory
        traj = (tr.offset, tr.cos, tr.sin, tr._k.ravel()) if not tr.is_constant else (
            tr.offset, np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0))
        self._build_linear_states()
        n = self._n
        settings = [p.boundary_layer, self._eh, p.enable_rc, p.anti_windup]
        # (Ad, Bd: those of the step, set by _discretize)
        #: everything the kernel works with besides its inputs and outputs (packed: its arrays
        #: are views of it, kept for the controller's life)
        self.data, views = pack(*traj, self.K_s, self._C, self.gains, np.zeros((n, n)),
                                np.zeros((n, 6)), settings, np.zeros(n), np.zeros(6),
                                np.zeros(32 + n))
        self._Ad, self._Bd, self._w = views[_AD], views[_BD], views[_W]
        #: kernel(t, m, y, data) -> -1 or the index of a non-finite entry of m: one step of
        #: step_size (the step the linear states are discretized for: None before the first)
        #: without input_delay, compiled for _STEP
        self.kernel = compiled(_slow_step, _STEP)
        self.step_size = None
        d = p.input_delay
        self.predictor = Predictor(*slow_linear_model(p), d) if d else None
        #: (d, 3) the torques tau_oj of the last d samples, oldest first (what acts over the next d steps)
        self.history = np.zeros((d, 3))

    @property
    def w(self) -> np.ndarray:
        """The linear states [z_0 (3), (z_k, dz_k) per k (6N), e_h (3), de_h (3)] (a view of the
        kernels' packed array; assigning copies into it)."""
        return self._w

    @w.setter
    def w(self, w) -> None:
        self._w[:] = w

    def _build_linear_states(self):
        """Continuous A and the inputs of s_r (B_s) and F (B_F) of all linear states (block diagonal)."""
        p, N = self.params, int(self.params.N)
        n = 3 + 6 * N + 6
        A, Bs, BF, C = np.zeros((n, n)), np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((3, n))
        Q0, Qk = np.array(p.Q_0), np.array(p.Q_k)
        for i in range(3):
            A[i, i] = -p.rc_leakage
            Bs[i, i] = Q0[i]
            C[i, i] = Q0[i]
        w = p.trajectory.omega
        for k in range(1, N + 1):
            base = 3 + 6 * (k - 1)
            for i in range(3):
                z, dz = base + i, base + 3 + i
                A[z, dz] = 1.0
                A[dz, z] = -(k * w) ** 2
                A[dz, dz] = -2.0 * p.rc_damping * k * w
                Bs[dz, i] = Qk[i]
                C[i, dz] = Qk[i]
        eh = 3 + 6 * N
        for i in range(3):
            A[eh + i, eh + 3 + i] = 1.0
            A[eh + 3 + i, eh + i] = -p.b[i]
            A[eh + 3 + i, eh + 3 + i] = -p.a[i]
            BF[eh + 3 + i, i] = 1.0
        self._n, self._A, self._B, self._C, self._eh = n, A, np.hstack([Bs, BF]), C, eh

    def _discretize(self, h):
        """The ZOH model of the linear states for steps of h, into the kernels' packed array."""
        if self.step_size != h:
            self._Ad[:], self._Bd[:] = zoh(self._A, self._B, h)
            self.step_size = h

    def sample_into(self, t, m, y, t_law=None) -> int:
        """The sample at t from the slow state m = [q, dq, delta, ddelta] (14,) into y (15,), the
        law evaluated at t_law (default t); -1, or the index of a non-finite entry of m."""
        return _slow_sample(float(t), float(t if t_law is None else t_law), m, y, self.data)

    def output(self, t, q, dq, delta, ddelta):
        """tau_oj (3,) at t_k and the inspection signals (dict) from the measured slow state."""
        y = np.empty(15)
        bad = self.sample_into(t, np.concatenate((q, dq, delta, ddelta), dtype=float), y)
        if bad >= 0:
            raise StepError(f"slow state entry {bad} is not finite")
        return y[0:3], {"qd": y[3:6], "qh": y[6:9], "F": y[9:12], "u_rc": y[12:15]}

    def start(self, t, m, y) -> int:
        """sample_into() at t_0; it fills the history (a host with a delay applies it first)."""
        bad = self.sample_into(t, m, y)
        self.history[:] = y[0:3]
        return bad

    def step(self, t, h, m, y) -> int:
        """sample() at t_k, then advance(h): one step of the sampled controller (-1, or the
        index of a non-finite entry of m); m and y: the unit's arrays (float64, contiguous)."""
        if self.predictor is None and self.step_size == h:
            return self.kernel(t, m, y, self.data)
        bad = self.sample(t, h, m, y)
        if bad < 0:
            self.advance(h)
        return bad

    def sample(self, t, h, m, y) -> int:
        """sample_into() for the sample at t_k with step h: with input_delay d > 0, the law at
        t_k + d h on the slow state predicted that far (see the module docstring)."""
        if self.predictor is None:
            return self.sample_into(t, m, y)
        d = self.params.input_delay
        q, dq, delta, ddelta = m[0:3], m[3:6], m[6:10], m[10:14]
        xs = self.predictor(np.concatenate((q, delta, dq, ddelta)), self.history, h)
        bad = self.sample_into(t, np.concatenate((xs[0:3], xs[7:10], xs[3:7], xs[10:14])), y, t + d * h)
        self.history[:-1] = self.history[1:]
        self.history[-1] = y[0:3]
        return bad

    def advance(self, h):
        """Move z_0, z_k, dz_k, e_h, de_h from t_k to t_k + h with s_r and F of output() held."""
        self._discretize(h)
        _slow_advance(self.data)
