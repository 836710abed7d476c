"""Integration of the plant over one communication step with the input held (zero-order hold).

Two methods, both compiled, one call per communication step:

``"dopri5"`` (default, accurate)
    Dormand-Prince 5(4) with adaptive steps, error per component against
    ``atol + rtol * max(|x|, |x_new|)``; the last accepted step size is carried to the next
    communication step (it is part of the integrator's state).
``"rk4"`` (fast)
    Classical fixed-step Runge-Kutta, the communication step split into
    ``ceil(h / max_substep)`` equal substeps. The stiffest plant modes are near 225 rad/s; one
    RK4 step per 10 ms damps them numerically, so the substep is bounded (default 0.25 ms).

Measured errors against a tight reference (``bench/bench_plant.py`` and the tests) are listed in
``docs/plant.md``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from .model import N_X, _derivative, _workspace
from .params import DEFAULT_PARAMS, PlantParams

METHODS = ("dopri5", "rk4")

# Dormand-Prince 5(4) tableau.
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0, 1.0])
_A = np.array([
    [0, 0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656, 0],
    [35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84],
])
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84, 0])
_E = _B - np.array([5179 / 57600, 0, 7571 / 16695, 393 / 640, -92097 / 339200, 187 / 2100, 1 / 40])

STATUS_OK, STATUS_NONFINITE, STATUS_STEP_LIMIT = 0, 1, 2


@njit(cache=True)
def _rk4(x, u, p, G, h, n):
    """n classical RK4 steps of size h/n from x with u held; returns (x_new, status)."""
    dt = h / n
    k1, k2, k3, k4 = np.empty(N_X), np.empty(N_X), np.empty(N_X), np.empty(N_X)
    y = x.copy()
    tmp = np.empty(N_X)
    ws = _workspace()
    for _ in range(n):
        _derivative(y, u, p, G, k1, ws)
        for i in range(N_X):
            tmp[i] = y[i] + 0.5 * dt * k1[i]
        _derivative(tmp, u, p, G, k2, ws)
        for i in range(N_X):
            tmp[i] = y[i] + 0.5 * dt * k2[i]
        _derivative(tmp, u, p, G, k3, ws)
        for i in range(N_X):
            tmp[i] = y[i] + dt * k3[i]
        _derivative(tmp, u, p, G, k4, ws)
        for i in range(N_X):
            y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        for i in range(N_X):
            if not math.isfinite(y[i]):
                return y, STATUS_NONFINITE
    return y, STATUS_OK


@njit(cache=True)
def _dopri5(x, u, p, G, h, rtol, atol, dt, max_steps, A, B, E):
    """Adaptive Dormand-Prince 5(4) over [0, h] from x with u held, first trial step dt.

    Returns (x_new, dt_next, accepted steps, status).
    """
    K = np.empty((7, N_X))
    y = x.copy()
    tmp = np.empty(N_X)
    ynew = np.empty(N_X)
    ws = _workspace()
    t = 0.0
    steps = 0
    dt = min(dt, h)
    _derivative(y, u, p, G, K[0], ws)
    for _ in range(max_steps):
        last = t + dt >= h * (1.0 - 1e-12)
        if last:
            dt = h - t
        for s in range(1, 7):
            for i in range(N_X):
                acc = y[i]
                for j in range(s):
                    acc += dt * A[s, j] * K[j, i]
                tmp[i] = acc
            _derivative(tmp, u, p, G, K[s], ws)
        err = 0.0
        for i in range(N_X):
            acc = y[i]
            e = 0.0
            for j in range(7):
                acc += dt * B[j] * K[j, i]
                e += dt * E[j] * K[j, i]
            ynew[i] = acc
            sc = atol + rtol * max(abs(y[i]), abs(acc))
            err += (e / sc) ** 2
        err = math.sqrt(err / N_X)
        if not math.isfinite(err):
            return y, dt, steps, STATUS_NONFINITE
        if err <= 1.0:
            t = h if last else t + dt
            y[:] = ynew
            K[0] = K[6]  # first same as last
            steps += 1
            factor = 5.0 if err == 0.0 else min(5.0, 0.9 * err ** -0.2)
            dt_next = dt * factor
            if last:
                return y, max(dt_next, dt), steps, STATUS_OK
            dt = dt_next
        else:
            dt *= max(0.2, 0.9 * err ** -0.2)
    return y, dt, steps, STATUS_STEP_LIMIT


class IntegrationError(ArithmeticError):
    """The plant's integration failed over a communication step (non-finite state or step limit)."""


@dataclass
class Integrator:
    """Advances the plant state over communication steps with the input held.

    ``dt`` is the trial step size of ``"dopri5"`` carried between calls; it is state: save and
    restore it with the plant state for a bitwise reproducible rollback.
    """

    params: PlantParams = DEFAULT_PARAMS
    method: str = "dopri5"
    rtol: float = 1e-9
    atol: float = 1e-12
    max_substep: float = 2.5e-4
    max_steps: int = 100_000
    dt: float = 1e-4

    def __post_init__(self):
        if self.method not in METHODS:
            raise ValueError(f"integrator method must be one of {METHODS}, got {self.method!r}")
        for name in ("rtol", "atol", "max_substep", "dt"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"integrator {name} = {value!r} must be a finite positive number")

    def advance(self, x, u, h: float) -> np.ndarray:
        """x(t + h) from x(t) with u = [tau_0, tau_m1, tau_m2] held over the step of h seconds."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        P = self.params
        if self.method == "rk4":
            n = max(1, math.ceil(h / self.max_substep * (1 - 1e-12)))
            y, status = _rk4(x, u, P.packed, P.gram, h, n)
        else:
            y, self.dt, _, status = _dopri5(x, u, P.packed, P.gram, h, self.rtol, self.atol,
                                            self.dt, self.max_steps, _A, _B, _E)
        if status == STATUS_NONFINITE:
            raise IntegrationError("the plant state became non-finite (the simulation diverged)")
        if status == STATUS_STEP_LIMIT:
            raise IntegrationError(
                f"the integrator needed more than {self.max_steps} steps for one communication step")
        return y


def simulate(x0, u, t_end: float, h: float, integrator: Integrator | None = None) -> np.ndarray:
    """Open-loop trajectory with a constant input u: the states at t = 0, h, 2h, ..., t_end."""
    integ = Integrator() if integrator is None else integrator
    n = int(round(t_end / h))
    out = np.empty((n + 1, N_X))
    out[0] = x0
    for k in range(n):
        out[k + 1] = integ.advance(out[k], u, h)
    return out
