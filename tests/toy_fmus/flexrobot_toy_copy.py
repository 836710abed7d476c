"""Copy: y = u, direct feedthrough (computed from the input whenever it is read)."""
import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToyCopy(FlexrobotToyBase):
    """Sampler: output y depends on input u within the step."""

    FEEDTHROUGH = {"y": ("u",)}

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self._input("u")
        self._output("y", getter=lambda: self.u)

    def do_step(self, current_time, step_size):
        return True
