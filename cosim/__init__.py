"""The co-simulation master and what runs one scenario.

Rooms: :mod:`.master` (the algorithm, the order and delays of connections, observers),
:mod:`.components` (FMUs on fmpy, built-in units in-process), :mod:`.scenario` (files, schema,
validation, SSP), :mod:`.results` (metrics, checks, files), :mod:`.run` (:func:`run_scenario`),
:mod:`.build` (the FMUs) and :mod:`.check` (one FMU on its own).

The public API is imported from here; names load on first use, so that reading and validating a
scenario imports neither fmpy nor the compiled physics.
"""

from ..contract.lazy import lazy_exports

_EXPORTS = {
    "run": ("run_scenario",),
    "scenario": ("Scenario", "load_scenario", "shipped_scenarios"),
    "master": ("Connection", "Master", "Observer", "RunResult", "coupling_report"),
    "components": ("FMUComponent", "UnitComponent", "make_components"),
    "results": ("default_results_dir",),
    "build": ("build_fmus", "ensure_fmus"),
    "check": ("check_fmu",),
    "paper": ("closed_loop",),
}
_ERRORS = ("BuildError", "ComponentError", "CosimError", "FMUError", "FlexrobotError",
           "ParameterError", "ScenarioError", "StepError", "UserError")
__getattr__, __dir__, __all__ = lazy_exports(__name__, {**_EXPORTS, "..contract": _ERRORS})
