"""Integration of the plant over one communication step with the input held (zero-order hold).

Three methods, all compiled, one call per communication step:

``"rk6"`` (default)
    A sixth-order explicit Runge-Kutta formula with fixed steps, the communication step split into
    ``ceil(h / rk6_max_substep)`` equal substeps (default: one step per millisecond). Over a
    communication step the plant is not stiff: its fastest mode, near 225 rad/s, gives
    omega h = 0.23 at 1 ms, inside the formula's stability interval on the imaginary axis
    (omega h <= 1.76, so substeps up to 7.8 ms are stable for the paper's plant), where it damps
    that mode by only 1.6e-10 per step. The step is thus set by accuracy alone, and a high order
    buys it with few right-hand sides: 7 per step. There is no error estimate and no step
    control: the error is fixed by the step and was measured instead (docs/plant.md: 1.3e-9 over
    the 5 s reference at 1 ms; ``bench/integrators.py`` compares the candidates at equal error
    and computes their stability).
``"dopri5"`` (accurate)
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

import functools
import math
from dataclasses import dataclass, field

import numpy as np
from numba import njit

from ..contract import IntegrationError, ParameterError
from .declaration import METHODS, check_integrator
from .model import N_X, _derivative, _workspace
from .params import DEFAULT_PARAMS, PlantParams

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

# The sixth-order formula of the embedded pair NEW6(4) of Ch. Tsitouras and S. N. Papakostas,
# "Cheap error estimation for Runge-Kutta methods", SIAM J. Sci. Comput. 20(6), 2067-2088 (1999):
# 7 stages, the fewest a sixth-order explicit formula can have (the pair's fourth-order
# companion, its error estimate, is not used). Nodes c = [0, 4/27, 2/9, 3/7, 11/16, 10/13, 1].
# tests/test_plant.py checks the 37 order conditions up to order 6.
_RK6_A = np.array([
    [0, 0, 0, 0, 0, 0, 0],
    [4 / 27, 0, 0, 0, 0, 0, 0],
    [1 / 18, 1 / 6, 0, 0, 0, 0, 0],
    [66 / 343, -729 / 1372, 1053 / 1372, 0, 0, 0, 0],
    [13339 / 49152, -4617 / 16384, 5427 / 53248, 95207 / 159744, 0, 0, 0],
    [-6935 / 57122, 23085 / 48334, 33363360 / 273642941, 972160 / 118442467,
     172687360 / 610434253, 0, 0],
    [611 / 1891, -4617 / 7564, 6041007 / 13176488, 12708836 / 22100117, -35840000 / 62461621,
     6597591 / 7972456, 0],
])
_RK6_B = np.array([131 / 1800, 0, 1121931 / 3902080, 319333 / 1682928, 262144 / 2477325,
                   4084223 / 15177600, 1891 / 25200])

STATUS_OK, STATUS_NONFINITE, STATUS_STEP_LIMIT = 0, 1, 2


@functools.cache
def rooted_trees(order: int) -> list:
    """The rooted trees with ``order`` nodes, each a sorted tuple of its (size, subtree) children:
    the order conditions of a Runge-Kutta formula up to order p are one per tree with p nodes or
    fewer (Butcher)."""
    if order == 1:
        return [()]
    found = set()

    def grow(remaining, smallest, children):
        if remaining == 0:
            found.add(tuple(sorted(children)))
            return
        for k in range(1, remaining + 1):
            for t in rooted_trees(k):
                if (k, t) >= smallest:
                    grow(remaining - k, (k, t), children + [(k, t)])

    grow(order - 1, (0, ()), [])
    return sorted(found)


def order_condition(A, b, tree) -> float:
    """gamma(t) b . Phi(t) - 1 for the tableau (A, b): zero when the order condition of the rooted
    tree t holds (Phi(t): its elementary weights, gamma(t): its density)."""
    def weights(t):
        w = np.ones(len(b))
        for _, child in t:
            w = w * (A @ weights(child))
        return w

    def gamma(t):
        g = 1 + sum(k for k, _ in t)
        for _, child in t:
            g *= gamma(child)
        return g

    return gamma(tree) * (b @ weights(tree)) - 1.0


@njit(cache=True)
def _rk4(x, u, p, G, h, n, out):
    """n classical RK4 steps of size h/n from x with u held into out (which may be x: it is
    written only when the state stays finite); returns the status."""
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
                return STATUS_NONFINITE
    out[:] = y
    return STATUS_OK


@njit(cache=True)
def _rk6(x, u, p, G, h, n, out):
    """n steps of the sixth-order formula (_RK6_A, _RK6_B) of size h/n from x with u held into
    out (which may be x: it is written only when the state stays finite); returns the status."""
    dt = h / n
    K = np.empty((7, N_X))
    y = x.copy()
    tmp = np.empty(N_X)
    ws = _workspace()
    for _ in range(n):
        _derivative(y, u, p, G, K[0], ws)
        for s in range(1, 7):
            for i in range(N_X):
                acc = 0.0
                for j in range(s):
                    acc += _RK6_A[s, j] * K[j, i]
                tmp[i] = y[i] + dt * acc
            _derivative(tmp, u, p, G, K[s], ws)
        for i in range(N_X):
            acc = 0.0
            for j in range(7):
                acc += _RK6_B[j] * K[j, i]
            y[i] += dt * acc
        for i in range(N_X):
            if not math.isfinite(y[i]):
                return STATUS_NONFINITE
    out[:] = y
    return STATUS_OK


@njit(cache=True)
def _dopri5(x, u, p, G, h, rtol, atol, dt, max_steps, A, B, E):
    """Adaptive Dormand-Prince 5(4) over [0, h] from x with u held, first trial step dt.

    Returns (x_new, dt_next, right-hand-side evaluations, status).
    """
    K = np.empty((7, N_X))
    y = x.copy()
    tmp = np.empty(N_X)
    ynew = np.empty(N_X)
    ws = _workspace()
    t = 0.0
    evaluations = 1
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
        evaluations += 6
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
            return y, dt, evaluations, STATUS_NONFINITE
        if err <= 1.0:
            t = h if last else t + dt
            y[:] = ynew
            K[0] = K[6]  # first same as last
            factor = 5.0 if err == 0.0 else min(5.0, 0.9 * err ** -0.2)
            dt_next = dt * factor
            if last:
                return y, max(dt_next, dt), evaluations, STATUS_OK
            dt = dt_next
        else:
            dt *= max(0.2, 0.9 * err ** -0.2)
    return y, dt, evaluations, STATUS_STEP_LIMIT


@dataclass
class Integrator:
    """Advances the plant state over communication steps with the input held.

    ``method`` is one of METHODS; ``rtol`` and ``atol`` are the tolerances of ``"dopri5"``,
    ``max_substep`` (s) the largest substep of ``"rk4"``, ``rk6_max_substep`` (s) that of
    ``"rk6"``. ``dt`` is the trial step size of ``"dopri5"`` carried between calls; it is state:
    save and restore it with the plant state for a bitwise reproducible rollback.
    """

    params: PlantParams = DEFAULT_PARAMS
    method: str = "rk6"
    rtol: float = 1e-9
    atol: float = 1e-12
    max_substep: float = 2.5e-4
    rk6_max_substep: float = 1e-3
    max_steps: int = 100_000
    dt: float = 1e-4
    _h: float = field(default=0.0, init=False, repr=False, compare=False)
    _n: int = field(default=1, init=False, repr=False, compare=False)

    def __post_init__(self):
        check_integrator(self.method, self.rtol, self.atol, self.max_substep, self.rk6_max_substep)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ParameterError(f"dt = {self.dt!r} must be a finite positive number", "dt")

    def advance(self, x, u, h: float, out=None) -> np.ndarray:
        """x(t + h) from x(t) with u = [tau_0, tau_m1, tau_m2] held over the step of h seconds,
        into out if given (which may be x itself: it is written only when the step succeeds)."""
        x = np.asarray(x, dtype=float)
        u = np.asarray(u, dtype=float)
        if out is None:
            out = np.empty(N_X)
        P = self.params
        if self.method == "rk6":
            if h != self._h:  # the substeps of the last step size, kept: the hot path
                self._h, self._n = h, _substeps(h, self.rk6_max_substep)
            status = _rk6(x, u, P.packed, P.gram, h, self._n, out)
        elif self.method == "rk4":
            status = _rk4(x, u, P.packed, P.gram, h, _substeps(h, self.max_substep), out)
        else:
            y, dt, _, status = _dopri5(x, u, P.packed, P.gram, h, self.rtol, self.atol,
                                       self.dt, self.max_steps, _A, _B, _E)
            if status == STATUS_OK:
                out[:], self.dt = y, dt
        if status == STATUS_NONFINITE:
            raise IntegrationError("the plant state became non-finite (the simulation diverged)")
        if status == STATUS_STEP_LIMIT:
            raise IntegrationError(
                f"the integrator needed more than {self.max_steps} steps for one communication step")
        return out


def _substeps(h: float, max_substep: float) -> int:
    """The number of equal substeps no longer than max_substep that make up a step of h."""
    return max(1, math.ceil(h / max_substep * (1 - 1e-12)))


def simulate(x0, u, t_end: float, h: float, integrator: Integrator | None = None) -> np.ndarray:
    """Open-loop trajectory with a constant input u: the states at t = 0, h, 2h, ..., t_end."""
    integ = Integrator() if integrator is None else integrator
    n = int(round(t_end / h))
    out = np.empty((n + 1, N_X))
    out[0] = x0
    for k in range(n):
        integ.advance(out[k], u, h, out=out[k + 1])
    return out
