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
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..contract import IntegrationError, ParameterError
from ..contract.lazy import compiled
from .declaration import check_integrator
from ..contract.views import matrix_view
from .model import N_P, N_X, WS_SIZE, derivative_into, outputs_into, rhs_inlined, work_views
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


# The work array of an integrator: one float array for everything its kernels use besides the state
# and the input, so that a step allocates nothing and a call from Python passes few arguments
# (numba types every argument at every call). Its layout: the plant's constants p (PlantParams.packed)
# and G (8x8), the settings, the stages K (7 x 20), the state y being advanced, two scratch states
# and the right-hand side's work array (model.work_views).
W_P = 0
W_G = W_P + N_P
W_SET = W_G + 64  #: settings, in this order (S_OUTPUTS: nonzero for derived outputs by each step):
S_SUBSTEP, S_RTOL, S_ATOL, S_DT, S_MAX_STEPS, S_EVALUATIONS, S_OUTPUTS = range(7)
W_K = W_SET + 7
W_Y = W_K + 7 * N_X
W_TMP = W_Y + N_X
W_NEW = W_TMP + N_X
W_RHS = W_NEW + N_X
W_SIZE = W_RHS + WS_SIZE


@njit(cache=True, inline="always")
def _split(w):
    """The views of the work array w: (p, G, settings, K, y, tmp, ynew, the right-hand side's
    work arrays)."""
    return (w[W_P:W_G], matrix_view(w[W_G:W_SET], 8, 8), w[W_SET:W_K], matrix_view(w[W_K:W_Y], 7, N_X),
            w[W_Y:W_TMP], w[W_TMP:W_NEW], w[W_NEW:W_RHS], work_views(w[W_RHS:W_SIZE]))


@njit(cache=True)
def substeps(h, max_substep):
    """The number of equal substeps no longer than max_substep that make up a step of h."""
    return max(1, math.ceil(h / max_substep * (1 - 1e-12)))


@njit(cache=True, inline="always")
def _finish(x, y, p, G, settings, ws):
    """x[:N_X] = y if y is finite (the step succeeded), then, where x has room for them and the
    outputs setting asks for them, the derived outputs at the new state into x[N_X:]; the status."""
    for i in range(N_X):
        if not math.isfinite(y[i]):
            return STATUS_NONFINITE
    x[:N_X] = y
    if settings[S_OUTPUTS] != 0.0 and x.size > N_X:
        outputs_into(x, p, G, x[N_X:], ws)
    return STATUS_OK


@njit(cache=True)
def derived_outputs(y, w):
    """y[N_X:] = [sigma_1, sigma_2, x_e, y_e, E_total] at the state y[:N_X] (model.outputs), with
    the constants and work arrays of the integrator's work array w."""
    p, G, _, _, _, _, _, ws = _split(w)
    outputs_into(y, p, G, y[N_X:], ws)


# The kernels advance the state x[:N_X] in place over h with the input u held: x is written only
# when the new state is finite. They return the status; w is the integrator's work array. An
# Integrator calls its method's compiled for this signature (model.compiled).
_KERNEL = "int64(float64[::1], float64[::1], float64, float64[::1])"


@njit(cache=True)
def _rk4(x, u, h, w):
    """Classical RK4 steps of at most the substep setting."""
    p, G, settings, K, y, tmp, _, ws = _split(w)
    n = substeps(h, settings[S_SUBSTEP])
    dt = h / n
    k1, k2, k3, k4 = K[0], K[1], K[2], K[3]
    y[:] = x[:N_X]
    for _ in range(n):
        derivative_into(y, u, p, G, k1, ws)
        for i in range(N_X):
            tmp[i] = y[i] + 0.5 * dt * k1[i]
        derivative_into(tmp, u, p, G, k2, ws)
        for i in range(N_X):
            tmp[i] = y[i] + 0.5 * dt * k2[i]
        derivative_into(tmp, u, p, G, k3, ws)
        for i in range(N_X):
            tmp[i] = y[i] + dt * k3[i]
        derivative_into(tmp, u, p, G, k4, ws)
        for i in range(N_X):
            y[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        for i in range(N_X):
            if not math.isfinite(y[i]):
                return STATUS_NONFINITE
    return _finish(x, y, p, G, settings, ws)


@njit(cache=True)
def _rk6(x, u, h, w):
    """Steps of the sixth-order formula (_RK6_A, _RK6_B) of at most the substep setting."""
    p, G, settings, K, y, tmp, _, ws = _split(w)
    n = substeps(h, settings[S_SUBSTEP])
    dt = h / n
    y[:] = x[:N_X]
    for _ in range(n):
        tmp[:] = y
        for s in range(7):  # (one call of the right-hand side, which is inlined here)
            for i in range(N_X if s > 0 else 0):
                acc = 0.0
                for j in range(s):
                    acc += _RK6_A[s, j] * K[j, i]
                tmp[i] = y[i] + dt * acc
            rhs_inlined(tmp, u, p, G, K[s], ws)
        for i in range(N_X):
            acc = 0.0
            for j in range(7):
                acc += _RK6_B[j] * K[j, i]
            y[i] += dt * acc
        for i in range(N_X):
            if not math.isfinite(y[i]):
                return STATUS_NONFINITE
    return _finish(x, y, p, G, settings, ws)


@njit(cache=True)
def _dopri5(x, u, h, w):
    """Adaptive Dormand-Prince 5(4) over [0, h], first trial step the dt setting, which receives
    the next one; the evaluations setting receives the number of right-hand sides."""
    p, G, settings, K, y, tmp, ynew, ws = _split(w)
    rtol, atol, dt = settings[S_RTOL], settings[S_ATOL], settings[S_DT]
    y[:] = x[:N_X]
    t = 0.0
    evaluations = 1
    dt = min(dt, h)
    derivative_into(y, u, p, G, K[0], ws)
    for _ in range(int(settings[S_MAX_STEPS])):
        last = t + dt >= h * (1.0 - 1e-12)
        if last:
            dt = h - t
        for s in range(1, 7):
            for i in range(N_X):
                acc = y[i]
                for j in range(s):
                    acc += dt * _A[s, j] * K[j, i]
                tmp[i] = acc
            derivative_into(tmp, u, p, G, K[s], ws)
        evaluations += 6
        err = 0.0
        for i in range(N_X):
            acc = y[i]
            e = 0.0
            for j in range(7):
                acc += dt * _B[j] * K[j, i]
                e += dt * _E[j] * K[j, i]
            ynew[i] = acc
            sc = atol + rtol * max(abs(y[i]), abs(acc))
            err += (e / sc) ** 2
        err = math.sqrt(err / N_X)
        if not math.isfinite(err):
            return STATUS_NONFINITE
        if err <= 1.0:
            t = h if last else t + dt
            y[:] = ynew
            K[0] = K[6]  # first same as last
            factor = 5.0 if err == 0.0 else min(5.0, 0.9 * err ** -0.2)
            dt_next = dt * factor
            if last:
                settings[S_DT] = max(dt_next, dt)
                settings[S_EVALUATIONS] = evaluations
                return _finish(x, y, p, G, settings, ws)
            dt = dt_next
        else:
            dt *= max(0.2, 0.9 * err ** -0.2)
    return STATUS_STEP_LIMIT


#: method -> its step kernel (a numba dispatcher): kernel(x, u, h, work) -> status
KERNELS = {"rk6": _rk6, "rk4": _rk4, "dopri5": _dopri5}



@dataclass
class Integrator:
    """Advances the plant state over communication steps with the input held.

    ``method`` is one of METHODS; ``rtol`` and ``atol`` are the tolerances of ``"dopri5"``,
    ``max_substep`` (s) the largest substep of ``"rk4"``, ``rk6_max_substep`` (s) that of
    ``"rk6"``. ``dt`` is the first trial step size of ``"dopri5"``; the trial step it carries
    from one call to the next is state, kept in the work array ``work`` with the settings (save
    and restore the integrator with the plant state for a bitwise reproducible rollback).
    """

    params: PlantParams = DEFAULT_PARAMS
    method: str = "rk6"
    rtol: float = 1e-9
    atol: float = 1e-12
    max_substep: float = 2.5e-4
    rk6_max_substep: float = 1e-3
    max_steps: int = 100_000
    dt: float = 1e-4

    def __post_init__(self):
        check_integrator(self.method, self.rtol, self.atol, self.max_substep, self.rk6_max_substep)
        if not (math.isfinite(self.dt) and self.dt > 0):
            raise ParameterError(f"dt = {self.dt!r} must be a finite positive number", "dt")
        P = self.params
        #: the work array of the kernel (the layout above; zeros where the kernels rely on them)
        self.work = w = np.zeros(W_SIZE)
        w[W_P:W_G], w[W_G:W_SET] = P.packed, P.gram.ravel()
        substep = self.rk6_max_substep if self.method == "rk6" else self.max_substep
        w[W_SET:W_SET + 5] = substep, self.rtol, self.atol, self.dt, self.max_steps
        compiled(KERNELS[self.method], _KERNEL)  # now, not at the first step

    def derive_outputs(self, on: bool) -> None:
        """Whether each step also writes the derived outputs at the new state after it, where the
        array it advances has room for them (the plant unit's y)."""
        self.work[W_SET + S_OUTPUTS] = float(on)

    @property
    def kernel(self):
        """kernel(x, u, h, work) -> status: the compiled step, x advanced in place (_KERNEL)."""
        return compiled(KERNELS[self.method], _KERNEL)

    def advance(self, x, u, h: float, out=None) -> np.ndarray:
        """x(t + h) from x(t) with u = [tau_0, tau_m1, tau_m2] held over the step of h seconds,
        into out if given (which may be x itself: it is written only when the step succeeds)."""
        y = np.array(x, dtype=float)
        if y.shape != (N_X,):
            raise ValueError(f"state must have {N_X} entries, got shape {y.shape}")
        self.check(self.kernel(y, np.ascontiguousarray(u, dtype=float), float(h), self.work))
        if out is None:
            return y
        out[:] = y
        return out

    def check(self, status: int) -> None:
        """IntegrationError for a kernel's status other than STATUS_OK."""
        if status == STATUS_NONFINITE:
            raise IntegrationError("the plant state became non-finite (the simulation diverged)")
        if status == STATUS_STEP_LIMIT:
            raise IntegrationError(
                f"the integrator needed more than {self.max_steps} steps for one communication step")


def simulate(x0, u, t_end: float, h: float, integrator: Integrator | None = None) -> np.ndarray:
    """Open-loop trajectory with a constant input u: the states at t = 0, h, 2h, ..., t_end."""
    integ = Integrator() if integrator is None else integrator
    n = int(round(t_end / h))
    out = np.empty((n + 1, N_X))
    out[0] = x0
    for k in range(n):
        integ.advance(out[k], u, h, out=out[k + 1])
    return out
