"""The slow and fast controllers as sampled-data units (the SlowRLC and FastLQR FMUs adapt these).

The variables are declared in :mod:`flexrobot.controllers.declaration`; the units map them onto
SlowParams / FastParams and call the control laws with their input and output arrays.
"""

from __future__ import annotations

import numpy as np

from ..contract import Unit
from .declaration import FAST_VARIABLES, SLOW_VARIABLES, fast_params, slow_params
from .fast import FastController
from .slow import SlowController


class SlowUnit(Unit):
    """SlowRLC: the ILRC / ILRCI of eqs. 45-48 and 69-79 as a sampled-data unit.

    u = [q (3), dq (3), delta (4), ddelta (4)]; y = [tau_oj (3), q_d (3), q_h (3), F (3),
    u_rc (3)].
    """

    VARIABLES = SLOW_VARIABLES
    STATE = ("rc_state",)

    @property
    def rc_state(self) -> np.ndarray:
        """The evolving linear states [z_0, z_k, dz_k, e_h, de_h] of the controller."""
        return self.controller.w

    @rc_state.setter
    def rc_state(self, w) -> None:
        self.controller.w = np.array(w, dtype=float)

    def slow_params(self):
        return slow_params(self.values)

    def setup(self) -> None:
        self.controller = SlowController(self.slow_params())

    def _compute(self, t):
        self.check_inputs()
        u, y = self.u, self.y
        tau, info = self.controller.output(t, u[0:3], u[3:6], u[6:10], u[10:14])
        y[0:3] = tau
        y[3:6], y[6:9], y[9:12], y[12:15] = info["qd"], info["qh"], info["F"], info["u_rc"]

    def compute_initial_outputs(self) -> None:
        self._compute(self.time)

    def step(self, t: float, h: float) -> None:
        self._compute(t)
        self.controller.advance(h)


class FastUnit(Unit):
    """FastLQR: the fast LQR (eqs. 84-86) and the compensation of eq. 13, memoryless.

    u = [tau_0, tau_ns1, tau_ns2, the plant state (20)]; y = [tau_m (2), tau_nf (2)].
    """

    VARIABLES = FAST_VARIABLES
    STATE = ()

    def fast_params(self):
        return fast_params(self.values)

    def setup(self) -> None:
        self.controller = FastController(self.fast_params())

    def _compute(self):
        self.check_inputs()
        u, y = self.u, self.y
        tau_m, tau_nf = self.controller.output(u[3:], u[0], u[1:3])
        y[0:2], y[2:4] = tau_m, tau_nf

    def compute_initial_outputs(self) -> None:
        self._compute()

    def step(self, t: float, h: float) -> None:
        self._compute()
