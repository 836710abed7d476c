"""A generic fixed-step co-simulation master for FMI 2.0 Co-Simulation FMUs and in-process units,
driven by scenario files. It knows no robot: the units it runs in-process are those registered
(:func:`flexrobot.contract.units`), and what is about a particular system (its metrics, its
conventions) lives in a layer above it (:mod:`flexrobot.robot`).

Rooms: :mod:`.master` (the execution, the algorithms, the order and delays of connections,
observers), :mod:`.components` (FMUs on fmpy, registered units in-process), :mod:`.scenario`
(files, schema, validation, SSP), :mod:`.results` (checks, files), :mod:`.build` (the FMUs of the
registered units) and :mod:`.check` (one FMU on its own).

The public API is imported from here; names load on first use, so that reading and validating a
scenario imports neither fmpy nor the compiled physics.
"""

from ..contract.lazy import lazy_exports

_EXPORTS = {
    "scenario": ("Scenario", "load_scenario", "shipped_scenarios"),
    "master": ("ALGORITHMS", "Algorithm", "Connection", "Master", "Observer", "RunResult", "coupling_report"),
    "components": ("FMUComponent", "UnitComponent", "make_components"),
    "results": ("default_results_dir",),
    "build": ("build_fmus", "ensure_fmus"),
    "check": ("check_fmu",),
}
_ERRORS = ("BuildError", "ComponentError", "CosimError", "FMUError", "FlexrobotError",
           "ParameterError", "ScenarioError", "StepError", "UserError")
__getattr__, __dir__, __all__ = lazy_exports(__name__, {**_EXPORTS, "..contract": _ERRORS})
