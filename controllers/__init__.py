"""The paper's controllers (sections 2.1 and 3), as plain numpy sampled-data laws."""

from .fast import FastController, FastParams, fast_gain
from .slow import (PAPER_GAINS, SlowController, SlowParams, desired_torque, gamma_eq42, lqr,
                   virtual_force_gain, virtual_force_model)
from .trajectory import PAPER_TARGET, Trajectory

__all__ = ["FastController", "FastParams", "PAPER_GAINS", "PAPER_TARGET", "SlowController",
           "SlowParams", "Trajectory", "desired_torque", "fast_gain", "gamma_eq42", "lqr",
           "virtual_force_gain", "virtual_force_model"]
