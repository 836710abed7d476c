"""Plant: y' = g u, exact over a step with u held (y += g u h); no output dependencies declared."""
import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToyPlant(FlexrobotToyBase):
    FEEDTHROUGH = None
    STATE = ("y", "u")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.g, self.y0, self.u = 1.0, 0.0, 0.0
        self.y = self.y0
        self._param("g")
        self._param("y0")
        self._input("u")
        self._output("y")

    def exit_initialization_mode(self):
        self.y = float(self.y0)

    def do_step(self, current_time, step_size):
        self.y += self.g * self.u * step_size
        return True
