"""This robot on the generic master: what is about the flexible space robot of Fu & Chen (2020),
above :mod:`flexrobot.cosim` (which knows no robot) and :mod:`flexrobot.visuals`.

Rooms: :mod:`.scenario` (scenarios as this robot's runs read them: the derived tracking errors
for checks, the controllers told their host's delay), :mod:`.metrics` (tracking errors, the eq.
49 bound, torques, deformations), :mod:`.record` (the plant parameters a run used), :mod:`.run`
(:func:`run_scenario`: a run, its summary and its files, figures, report and animation),
:mod:`.animation` (the robot moving, from a results folder), :mod:`.physics` (``flexrobot check``
on our FMUs) and :mod:`.paper` (the paper's closed loop in code, :func:`closed_loop`).

The public API is imported from here; names load on first use.
"""

from ..contract.lazy import lazy_exports

_EXPORTS = {
    "run": ("run_scenario",),
    "scenario": ("export_ssp", "load_scenario"),
    "paper": ("closed_loop", "paper_system"),
    "physics": ("check_fmu",),
    "animation": ("animate_results",),
    "metrics": ("metrics",),
}
__getattr__, __dir__, __all__ = lazy_exports(__name__, _EXPORTS)
