"""Integrator: y' = gain u, exact over each step for the input u held constant."""
import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToyIntegrator(FlexrobotToyBase):
    """State component: output y depends on the state only."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.gain, self.y0, self.u = 1.0, 0.0, 0.0
        self.y = self.y0
        self._param("gain", "y' = gain u")
        self._param("y0", "initial value")
        self._input("u", "input, held over the step")
        self._output("y", "integral")

    def exit_initialization_mode(self):
        self.y = float(self.y0)

    def do_step(self, current_time, step_size):
        self.y += self.gain * self.u * step_size
        return True
