"""Spring: F = -k x, direct feedthrough (computed from the input whenever it is read)."""
import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToySpring(FlexrobotToyBase):
    """Sampler: output F depends on input x within the step."""

    FEEDTHROUGH = {"F": ("x",)}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.k, self.x = 1.0, 0.0
        self._param("k", "stiffness")
        self._input("x", "position")
        self._output("F", getter=lambda: -self.k * self.x, description="force")

    def do_step(self, current_time, step_size):
        return True
