"""Stepper: counts its steps, latches the inputs it stepped on and the times it was given, and
returns Discard (do_step False) in the step that starts at t_fail."""
import ctypes as _ctypes

from flexrobot_toy_base import FlexrobotToyBase
from pythonfmu.enums import Fmi2Status

# pythonfmu 0.7.0 releases a borrowed reference to this module's globals at every instantiation
# (see _SCRIPT in cosim/build.py); findClass re-runs this file, so each instantiation pins them again.
for _ in range(4096):
    _ctypes.pythonapi.Py_IncRef(_ctypes.py_object(globals()))


class FlexrobotToyStepper(FlexrobotToyBase):
    """State component: every output changes only in do_step."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.n0, self.t_fail = 0.0, 1e300
        self.u = self.v = 0.0
        self.n, self.held_u, self.held_v, self.t_last, self.h_last = 0.0, -1.0, -1.0, -1.0, -1.0
        self._param("n0", "count at the start time")
        self._param("t_fail", "the step starting at this time is discarded")
        self._input("u")
        self._input("v")
        self._output("n", description="n0 + number of steps done")
        self._output("held_u", description="u in the last step")
        self._output("held_v", description="v in the last step")
        self._output("t_last", description="currentCommunicationPoint of the last step")
        self._output("h_last", description="communicationStepSize of the last step")

    def exit_initialization_mode(self):
        self.n = float(self.n0)

    def do_step(self, current_time, step_size):
        if current_time >= self.t_fail - 0.5 * step_size:
            self.log(f"discard requested at t = {current_time!r}", Fmi2Status.discard)
            return False
        self.n += 1.0
        self.held_u, self.held_v = self.u, self.v
        self.t_last, self.h_last = current_time, step_size
        return True
