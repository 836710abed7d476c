"""The plant as a sampled-data unit (the FlexibleSpaceRobot FMU adapts this class).

Its variables are declared in :mod:`flexrobot.plant.declaration`. Outputs: the 20 state entries
(``y[:20]``, in the order of STATE_NAMES) and the derived sigma_1, sigma_2, x_e, y_e, E_total.
"""

from __future__ import annotations

import numpy as np

from ..contract import STEP_ERRORS, IntegrationError, StepError, Unit
from ..contract.lazy import compiled
from .declaration import CONTINUOUS_STATES, OUTPUT_ARRAYS, PLANT_VARIABLES, STATE_NAMES, plant_unit_params
from .integrate import Integrator, derived_outputs
from .model import N_X, state_derivative


class PlantUnit(Unit):
    """The 10-DOF plant; inputs held over each communication step, integrated by Integrator.
    The state is the outputs y[:N_X] (it is advanced in place); the derived outputs (sigma, end
    effector, total energy) are computed when read."""

    VARIABLES = PLANT_VARIABLES
    STATE = ("integrator",)  # and the state x, saved as part of y
    CONTINUOUS_STATES = CONTINUOUS_STATES
    ARRAYS = OUTPUT_ARRAYS
    LAZY_FROM = N_X
    _derived = True  #: y[N_X:] is current (before setup: the declared starts)
    _eager = False  #: each step writes y[N_X:] (eager_outputs)

    def setup(self) -> None:
        v = self.values
        self.params = plant_unit_params(v)
        self.integrator = Integrator(self.params, v["integrator"], v["rtol"], v["atol"],
                                     v["max_substep"], v["rk6_max_substep"])
        self._bind()
        self.x = [v[n + "_start"] for n in STATE_NAMES]

    def _bind(self) -> None:
        """The integrator's kernel and work array, for step (one compiled call, 4 arguments)."""
        self.integrator.derive_outputs(self._eager)
        self._kernel, self._work = self.integrator.kernel, self.integrator.work
        self._outputs_kernel = compiled(derived_outputs, "void(float64[::1], float64[::1])")

    @property
    def x(self) -> np.ndarray:
        """The plant state (20,) in the order of STATE_NAMES: a view of y[:N_X]."""
        return self.y[:N_X]

    @x.setter
    def x(self, x) -> None:
        self.y[:N_X] = x
        self._moved()

    def _moved(self) -> None:
        """The state was set: y[N_X:] is out of date (brought up to date now if eager)."""
        self._derived = False
        if self._eager:
            self.refresh_outputs()

    def compute_initial_outputs(self) -> None:
        pass

    def refresh_outputs(self) -> None:
        if not self._derived:
            self._outputs_kernel(self.y, self._work)
            self._derived = True

    def eager_outputs(self) -> bool:
        """The derived outputs computed by the step's kernel at its end (no call of its own) and
        when the state is set."""
        self._eager = True
        if hasattr(self, "integrator"):  # (else setup binds it)
            self._bind()
            self.refresh_outputs()
        return True

    def set_state(self, state) -> None:
        super().set_state(state)
        self._bind()  # the integrator restored is another object
        self._moved()

    # ---- continuous-time form (Model Exchange): x' = f(x, u), eqs. 9-12 -------------------------
    def continuous_states(self) -> np.ndarray:
        return self.x

    def set_continuous_states(self, x) -> None:
        self.x = x

    def derivatives(self) -> np.ndarray:
        """dx/dt at the state and the inputs of now; StepError naming a non-finite input."""
        self.check_inputs()
        return state_derivative(self.time, self.x, self.u, self.params)

    def step(self, t: float, h: float) -> None:
        status = self._kernel(self.y, self.u, h, self._work)  # y[:N_X] advanced in place
        self._derived = self._eager and not status
        if status:
            self._failed(t, status)

    def _failed(self, t: float, status: int) -> None:
        """StepError for a step from t that ended with the kernel's status (not STATUS_OK)."""
        self._derived = False
        self.check_inputs()  # a non-finite input is named as such
        try:
            self.integrator.check(status)
        except IntegrationError as exc:
            raise StepError(f"plant at t = {t:.6g} s: {exc}") from exc

    def stepper(self, failed):
        """With eager outputs (which each step's kernel writes), the kernel's call itself; else
        Unit.stepper. (The work array is looked up at each step: set_state replaces it.)"""
        if not self._eager:
            return super().stepper(failed)
        unit, kernel, y, u = self, self._kernel, self.y, self.u

        def run(t: float, h: float) -> None:
            try:
                status = kernel(y, u, h, unit._work)
                if status:
                    unit._failed(t, status)
            except STEP_ERRORS as exc:
                failed(t, exc)
            unit.time = t + h

        return run


__all__ = ["PlantUnit"]
