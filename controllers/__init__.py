"""The paper's controllers (sections 2.1 and 3), as plain numpy sampled-data laws.

The names below are imported on first use, so that ``flexrobot.controllers.params`` and
``flexrobot.controllers.declaration`` (plain numpy) load without compiling the control laws.
"""

from ..contract.lazy import lazy_exports

_EXPORTS = {
    "fast": ("FastController", "fast_gain"),
    "params": ("FastParams", "PAPER_GAINS", "PAPER_K_C", "SlowParams"),
    "slow": ("SlowController", "desired_torque", "gamma_eq42", "input_bound", "lqr", "saturation_bounds",
             "virtual_force_gain", "virtual_force_model"),
    "trajectory": ("PAPER_TARGET", "Trajectory"),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS)
