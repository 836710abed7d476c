"""Affine: y = a u + b, direct feedthrough, with no output dependencies declared."""
import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToyAffine(FlexrobotToyBase):
    FEEDTHROUGH = None
    STATE = ("u",)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.a, self.b, self.u = 1.0, 0.0, 0.0
        self._param("a")
        self._param("b")
        self._input("u")
        self._output("y", getter=lambda: self.a * self.u + self.b)

    def do_step(self, current_time, step_size):
        return True
