"""The slow and fast controllers as sampled-data units (the SlowRLC and FastLQR FMUs adapt these).

The variables are declared in :mod:`flexrobot.controllers.declaration`; the units map them onto
SlowParams / FastParams and call the control laws with their input and output arrays.
"""

from __future__ import annotations

import numpy as np

from ..contract import STEP_ERRORS, StepError, Unit
from .declaration import FAST_VARIABLES, SLOW_VARIABLES, fast_params, slow_params
from .fast import FastController
from .slow import SlowController


class _DelayHistory:
    """The ``delay_history`` state of a unit whose controller keeps its last outputs (input_delay)."""

    @property
    def delay_history(self) -> np.ndarray:
        """The torques of the last input_delay samples, oldest first."""
        return self.controller.history

    @delay_history.setter
    def delay_history(self, hist) -> None:
        self.controller.history = np.array(hist, dtype=float).reshape(-1, 3)


class SlowUnit(_DelayHistory, Unit):
    """SlowRLC: the ILRC / ILRCI of eqs. 45-48 and 69-79 as a sampled-data unit.

    u = [q (3), dq (3), delta (4), ddelta (4)]; y = [tau_oj (3), q_d (3), q_h (3), F (3),
    u_rc (3)].
    """

    VARIABLES = SLOW_VARIABLES
    STATE = ("rc_state", "delay_history")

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

    def compute_initial_outputs(self) -> None:
        if self.controller.start(self.time, self.u, self.y) >= 0:
            self.check_inputs()  # names the input

    def step(self, t: float, h: float) -> None:
        if self.controller.step(t, h, self.u, self.y) >= 0:
            self.check_inputs()  # names the input (a prediction from finite inputs stays finite)

    def stepper(self, failed):
        """Without input_delay, the kernel's call itself at the step it is discretized for."""
        c = self.controller
        if c.predictor is not None:
            return super().stepper(failed)
        unit, kernel, data, m, y = self, c.kernel, c.data, self.u, self.y

        def run(t: float, h: float) -> None:
            try:
                if (kernel(t, m, y, data) if h == c.step_size else c.step(t, h, m, y)) >= 0:
                    unit.check_inputs()
            except STEP_ERRORS as exc:
                failed(t, exc)
            unit.time = t + h

        return run


class FastUnit(_DelayHistory, Unit):
    """FastLQR: the fast LQR (eqs. 84-86) and the compensation of eq. 13; memoryless but for
    the delay prediction.

    u = [tau_0, tau_ns1, tau_ns2, the plant state (20)]; y = [tau_m (2), tau_nf (2)].
    """

    VARIABLES = FAST_VARIABLES
    STATE = ("delay_history",)

    def fast_params(self):
        return fast_params(self.values)

    def setup(self) -> None:
        self.controller = FastController(self.fast_params())

    def compute_initial_outputs(self) -> None:
        try:
            self.controller.start(self.u, self.y)
        except StepError:
            self.check_inputs()  # names the input
            raise

    def step(self, t: float, h: float) -> None:
        try:
            self.controller.sample(self.u, h, self.y)
        except StepError:
            self.check_inputs()  # names the input
            raise

    def stepper(self, failed):
        """Without input_delay, the kernel's call itself."""
        c = self.controller
        if c.predictor is not None:
            return super().stepper(failed)
        unit, kernel, data, u, y = self, c.kernel, c.data, self.u, self.y

        def run(t: float, h: float) -> None:
            try:
                if not kernel(u, y, data):
                    unit.step(t, h)  # names the input (the kernel left y as it was)
            except STEP_ERRORS as exc:
                failed(t, exc)
            unit.time = t + h

        return run
