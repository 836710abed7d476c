"""The plant as a sampled-data unit (the FlexibleSpaceRobot FMU adapts this class).

Its variables are declared in :mod:`flexrobot.plant.declaration`. Outputs: the 20 state entries
(``y[:20]``, in the order of STATE_NAMES) and the derived sigma_1, sigma_2, x_e, y_e, E_total.
"""

from __future__ import annotations

import numpy as np

from ..contract import IntegrationError, StepError, Unit
from .declaration import PLANT_VARIABLES, STATE_NAMES, plant_unit_params
from .integrate import Integrator
from .model import N_X, _outputs


class PlantUnit(Unit):
    """The 10-DOF plant; inputs held over each communication step, integrated by Integrator."""

    VARIABLES = PLANT_VARIABLES
    STATE = ("x", "integrator")

    def setup(self) -> None:
        v = self.values
        self.params = plant_unit_params(v)
        self.integrator = Integrator(self.params, v["integrator"], v["rtol"], v["atol"],
                                     v["max_substep"])
        self.x = np.array([v[n + "_start"] for n in STATE_NAMES], dtype=float)
        self._publish()

    def compute_initial_outputs(self) -> None:
        pass

    def _publish(self) -> None:
        y = self.y
        y[:N_X] = self.x
        _outputs(self.x, self.params.packed, self.params.gram, y[N_X:])

    def step(self, t: float, h: float) -> None:
        self.check_inputs()
        try:
            self.x = self.integrator.advance(self.x, self.u, h)
        except IntegrationError as exc:
            raise StepError(f"plant at t = {t:.6g} s: {exc}") from exc
        self._publish()


__all__ = ["PlantUnit"]
