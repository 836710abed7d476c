"""Typed: Integer, Boolean and String inputs latched at each step and echoed as outputs of the same
types (n = steps taken, i_seen, b_seen, s_seen) and as Reals (i_real, b_real, s_len); no feedthrough."""
import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToyTyped(FlexrobotToyBase):
    STATE = ("n", "i", "b", "s", "i_seen", "b_seen", "s_seen")

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n, self.i, self.b, self.s = 0, 0, False, ""
        self.i_seen, self.b_seen, self.s_seen = 0, False, ""
        self._typed("Integer", "i", "input")
        self._typed("Boolean", "b", "input")
        self._typed("String", "s", "input")
        self._typed("Integer", "n", "output")
        self._typed("Integer", "i_seen", "output")
        self._typed("Boolean", "b_seen", "output")
        self._typed("String", "s_seen", "output")
        self._output("i_real", getter=lambda: float(self.i_seen))
        self._output("b_real", getter=lambda: float(self.b_seen))
        self._output("s_len", getter=lambda: float(len(self.s_seen)))

    def do_step(self, current_time, step_size):
        self.i_seen, self.b_seen, self.s_seen = self.i, self.b, f"{self.s}|{self.n}"
        self.n += 1
        return True
