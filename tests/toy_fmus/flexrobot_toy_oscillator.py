"""Oscillator: one body of a two-body spring, m x'' = -k (x - x_other), integrated exactly over a
step with x_other held: with w = sqrt(k / m) and c = x_other,
x(t + h) = c + (x - c) cos(w h) + v / w sin(w h), v(t + h) = -(x - c) w sin(w h) + v cos(w h).
It declares no output dependencies (FEEDTHROUGH = None), as many third-party FMUs do.
"""
import math

import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToyOscillator(FlexrobotToyBase):
    FEEDTHROUGH = None
    STATE = ("x", "v", "x_other")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.m, self.k, self.x0, self.v0 = 1.0, 1.0, 0.0, 0.0
        self.x_other = 0.0
        self.x, self.v = self.x0, self.v0
        for name in ("m", "k", "x0", "v0"):
            self._param(name)
        self._input("x_other", "position of the other body, held over the step")
        self._output("x", "position")
        self._output("v", "velocity")

    def exit_initialization_mode(self):
        self.x, self.v = float(self.x0), float(self.v0)

    def do_step(self, current_time, step_size):
        w = math.sqrt(self.k / self.m)
        c, d = self.x_other, self.x - self.x_other
        cw, sw = math.cos(w * step_size), math.sin(w * step_size)
        self.x, self.v = c + d * cw + self.v / w * sw, -d * w * sw + self.v * cw
        return True
