"""Mass: x' = v, v' = F/m, integrated exactly over each step for the input F held constant."""
import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToyMass(FlexrobotToyBase):
    """State component: outputs x, v depend on the state only."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.x0, self.v0 = 1.0, 1.0, 0.0
        self.F = 0.0
        self.x, self.v = self.x0, self.v0
        self._param("m", "mass")
        self._param("x0", "initial position")
        self._param("v0", "initial velocity")
        self._input("F", "force, held over the step")
        self._output("x", "position")
        self._output("v", "velocity")

    def exit_initialization_mode(self):
        self.x, self.v = float(self.x0), float(self.v0)

    def do_step(self, current_time, step_size):
        a = self.F / self.m
        self.x += self.v * step_size + 0.5 * a * step_size * step_size
        self.v += a * step_size
        return True
