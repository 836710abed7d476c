"""The sampled closed loop of the three units (plant, SlowRLC, FastLQR) as a one-step map, and
its linearization about rest at the target: the analysis behind docs/reproduction.md.

One step of the loop takes X_k = [x (20), the controllers' evolving states and the outputs in
transit] to X_k+1 the way a fixed-step master does (cosim/master/execution.py and
cosim/master/algorithms/ state the same contract):

* ``delay = 0`` (Gauss-Seidel): slow reads x_k, fast reads x_k and the slow torques just
  computed, the plant integrates over [t_k, t_k+1) the torques computed from x_k;
* ``delay = d >= 1``: every controller output reaches its destinations d steps after it was
  computed (d = 1 is a Jacobi master such as libcosim's or ecos': every unit steps on the
  previous step's outputs; slow -> fast -> plant then takes 2 d steps, plant -> fast -> plant d).

The plant is integrated by rk4 with 0.25 ms substeps (a smooth map; it agrees with dopri5 to
1e-6 rad in closed loop, tests/test_claims.py). The **growth rate** is max Re(ln lambda) / h
over the eigenvalues lambda of the Jacobian (central differences): < 0 means the sampled loop is
locally exponentially stable about the target. The literal sgn(s) has no linearization and is
left out (K_2 -> 0); with a boundary layer it enters as K_2 / phi. With the RC off, its states
(which then neither move nor act) are left out.

Analysis code, not a control law: it is not on any hot path.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..plant.plantunit import PlantUnit
from .units import FastUnit, SlowUnit

SLOW_OUT = ("tau_0", "tau_ns1", "tau_ns2")
FAST_OUT = ("tau_m1", "tau_m2")


@dataclass
class Growth:
    """The slowest-decaying (or fastest-growing) mode of the one-step map."""

    rate: float  #: max Re(ln lambda) / h (1/s); < 0: locally exponentially stable
    frequency: float  #: |Im ln lambda| / h of that mode (rad/s)
    radius: float  #: spectral radius max |lambda| of the one-step map

    @property
    def stable(self) -> bool:
        return self.radius < 1.0


class LoopMap:
    """The one-step map of the sampled loop at step ``h`` with start values ``slow`` and ``fast``
    for the controller units, every controller output delayed by ``delay`` steps."""

    def __init__(self, h: float, slow: dict | None = None, fast: dict | None = None, *,
                 delay: int = 0, pose=None):
        slow = dict(slow or {})
        if not slow.get("boundary_layer"):
            slow.update({"K2_0": 0.0, "K2_1": 0.0, "K2_2": 0.0})
        self.h, self.delay, self.slow_values = float(h), int(delay), slow
        self.s, self.f, self.p = SlowUnit(**slow), FastUnit(**dict(fast or {})), PlantUnit(integrator="rk4")
        for u in (self.s, self.f, self.p):
            u.initialize(0.0)
        pose = np.asarray(self.s.controller.params.trajectory.offset if pose is None else pose, float)
        x0 = np.zeros(20)
        x0[1:4], x0[8:10] = pose, pose[1:]
        d = self.delay
        #: outputs in transit, oldest first: what the destinations read over the next d steps
        self.slow_fifo, self.fast_fifo = np.zeros((d, 3)), np.zeros((d, 2))
        self.p.x = x0
        self.X0 = np.zeros(self.pack().size)
        self.X0[:20] = x0
        n_rc = 3 + 6 * int(self.s.controller.params.N)
        self.rc_slice = slice(20, 20 + n_rc)  # the RC states come first in the slow unit's state

    # ---- state vector ----------------------------------------------------------------------
    def _arrays(self):
        out = [("p", "x")]
        out += [("s", n) for n in self.s.STATE] + [("self", "slow_fifo")]
        out += [("f", n) for n in self.f.STATE] + [("self", "fast_fifo")]
        return out

    def _owner(self, who):
        return self if who == "self" else getattr(self, who)

    def pack(self) -> np.ndarray:
        return np.concatenate([np.ravel(getattr(self._owner(w), n)) for w, n in self._arrays()])

    def unpack(self, X) -> None:
        i = 0
        for w, n in self._arrays():
            owner = self._owner(w)
            shape = np.shape(getattr(owner, n))
            k = int(np.prod(shape))
            setattr(owner, n, np.array(X[i:i + k]).reshape(shape))
            i += k

    # ---- one step --------------------------------------------------------------------------
    def step(self, X, t: float = 0.0) -> np.ndarray:
        self.unpack(X)
        s, f, p, h = self.s, self.f, self.p, self.h
        for n in SlowUnit.INPUTS:
            s[n] = p[n]
        s.do_step(t, h)
        slow_now = np.array([s[o] for o in SLOW_OUT])
        slow_seen = self.slow_fifo[0].copy() if self.delay else slow_now
        for n in _PLANT_TO_FAST:
            f[n] = p[n]
        f["tau_0"], f["tau_ns1"], f["tau_ns2"] = slow_seen
        f.do_step(t, h)
        fast_now = np.array([f[o] for o in FAST_OUT])
        fast_seen = self.fast_fifo[0].copy() if self.delay else fast_now
        p["tau_0"] = slow_seen[0]
        p["tau_m1"], p["tau_m2"] = fast_seen
        p.do_step(t, h)
        if self.delay:
            self.slow_fifo = np.vstack([self.slow_fifo[1:], slow_now])
            self.fast_fifo = np.vstack([self.fast_fifo[1:], fast_now])
        return self.pack()

    def jacobian(self, eps: float = 1e-7) -> np.ndarray:
        n = self.X0.size
        J = np.empty((n, n))
        for i in range(n):
            d = np.zeros(n)
            d[i] = eps
            J[:, i] = (self.step(self.X0 + d) - self.step(self.X0 - d)) / (2 * eps)
        if self.slow_values.get("enable_rc") is False:
            keep = np.setdiff1d(np.arange(n), np.arange(n)[self.rc_slice])
            J = J[np.ix_(keep, keep)]
        return J

    def growth(self) -> Growth:
        lam = np.linalg.eigvals(self.jacobian()).astype(complex)
        radius = float(np.abs(lam).max())
        lam = lam[np.abs(lam) > 1e-12 * max(radius, 1e-300)]  # exact zeros: outputs recomputed every step
        s = np.log(lam) / self.h
        i = int(np.argmax(s.real))
        return Growth(float(s[i].real), float(abs(s[i].imag)), radius)


_PLANT_TO_FAST = tuple(n for n in FastUnit.INPUTS if n not in SLOW_OUT)


def loop_growth(h: float, slow: dict | None = None, fast: dict | None = None, *, delay: int = 0,
                pose=None) -> Growth:
    """Growth of the linearized sampled loop (see the module docstring)."""
    return LoopMap(h, slow, fast, delay=delay, pose=pose).growth()
