"""Sampled-data design and host-delay compensation for the controllers (ours, not the paper's).

The paper designs both controllers in continuous time (eqs. 78, 86) and runs them at 10 ms.
These helpers let a unit be designed for the step it runs at and for the delay of the host it
runs in (docs/reproduction.md, "Designed for the sample rate" and "Under a Jacobi master"):

* :func:`zoh` and :func:`dlqr`: the zero-order-hold model over one step and the discrete LQR;
* :func:`plant_linear_model`: the plant of eqs. 9-12 linearized about rest at a pose, the model
  the fast unit predicts with;
* :class:`Predictor`: x(t_k + d h) from x(t_k) and the inputs held over the d steps in between,
  on a linear model (d = 0: no prediction);
* :func:`one_thread`: the controllers' design runs with BLAS / LAPACK on one thread.

Everything here is ours. Each use is switched by a parameter of the unit that is off by default,
so that the paper's settings stay reproducible.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg
from threadpoolctl import ThreadpoolController

from ..plant import PlantParams, linearized_system, rest_state
from ..plant.model import N_Q, N_X


#: the BLAS / LAPACK / OpenMP libraries loaded with numpy and scipy (found once: about 2 ms)
_POOLS = ThreadpoolController()


def one_thread(func):
    """func, run with every BLAS, LAPACK and OpenMP thread pool of the process limited to one
    thread (the previous limits restored after).

    A controller's constants are computed once per run but must be the same bits in every
    process, and OpenBLAS (or MKL) shares the work of a routine differently, and so rounds
    differently, with more threads: scipy's Riccati solver gives the virtual force gain K_s
    (eq. 79) one ulp apart with 2 threads and with 1. How many threads a process has depends on
    OMP_NUM_THREADS, OPENBLAS_NUM_THREADS, MKL_NUM_THREADS and its cores (a Dask worker has 1, a
    plain Python process or an FMU host one per core). The matrices are small (at most 33 x 33
    with the default N = 3), so threads only cost time here.
    """
    return _POOLS.wrap(limits=1)(func)


@one_thread
def zoh(A, B, h: float):
    """Exact discretization over h of dx/dt = A x + B u with u held: (Phi, Gamma).

    Phi = exp(A h) (n x n), Gamma = int_0^h exp(A s) ds B (n x m).
    """
    n, m = B.shape
    E = np.zeros((n + m, n + m))
    E[:n, :n], E[:n, n:] = A, B
    Phi = scipy.linalg.expm(E * h)
    return Phi[:n, :n], Phi[:n, n:]


@one_thread
def dlqr(Phi, Gamma, Q, R):
    """K with u_k = -K x_k minimizing sum_k x_k^T Q x_k + u_k^T R u_k for x_{k+1} = Phi x_k +
    Gamma u_k: K = (R + Gamma^T P Gamma)^-1 Gamma^T P Phi, P the stabilizing solution of the
    discrete Riccati equation (scipy.linalg.solve_discrete_are)."""
    P = scipy.linalg.solve_discrete_are(Phi, Gamma, Q, R)
    return np.linalg.solve(R + Gamma.T @ P @ Gamma, Gamma.T @ P @ Phi)


def plant_linear_model(pose, params: PlantParams):
    """(A, B) of the plant (eqs. 9-12) linearized about rest at ``pose`` = [q_0, q_1, q_2]:
    dx/dt = A x + B u, x (20,) in the plant's order, u = [tau_0, tau_m1, tau_m2].

    At rest the Coriolis terms vanish to first order, so M ddq + K q = E u with M, K of
    :func:`flexrobot.plant.linearized_system` (no compensation: the rotors are J_m) and E putting
    tau_0 on q_0 and tau_m on q_m. K acts on q_b, delta and sigma = q_m - q_j only, so the model
    holds at any base attitude and at any joint angles where sigma is small.
    """
    M, K = linearized_system(rest_state(pose), params)
    E = np.zeros((N_Q, 3))
    E[1, 0], E[8, 1], E[9, 2] = 1.0, 1.0, 1.0
    A = np.zeros((N_X, N_X))
    A[:N_Q, N_Q:] = np.eye(N_Q)
    A[N_Q:, :N_Q] = -np.linalg.solve(M, K)
    B = np.zeros((N_X, 3))
    B[N_Q:] = np.linalg.solve(M, E)
    return A, B


class Predictor:
    """d-step-ahead prediction on the linear model dx/dt = A x + B u with u held over each step::

        x(t_k + d h) = Phi^d x(t_k) + sum_{j=0}^{d-1} Phi^(d-1-j) Gamma u_j

    where u_j is the input held over [t_k + j h, t_k + (j+1) h), oldest first. The matrices are
    computed at the first call for a step h and kept (a unit learns h at its first step).
    """

    def __init__(self, A, B, delay: int):
        self.A, self.B, self.delay = np.asarray(A, float), np.asarray(B, float), int(delay)
        self._h = None

    @one_thread
    def _build(self, h):
        Phi, Gam = zoh(self.A, self.B, h)
        d = self.delay
        powers = [np.eye(len(Phi))]
        for _ in range(d):
            powers.append(powers[-1] @ Phi)
        self.Phi_d = powers[d]
        #: (n, d m): the input matrices of u_0 .. u_{d-1}, side by side
        self.G = np.hstack([powers[d - 1 - j] @ Gam for j in range(d)]) if d else np.zeros((len(Phi), 0))
        self._h = h

    def __call__(self, x, u_history, h):
        """x (n,) at t_k, u_history (d, m) oldest first: x(t_k + d h) (n,)."""
        if self._h != h:
            self._build(h)
        return self.Phi_d @ x + self.G @ np.ravel(u_history)
