"""A scenario as this robot's runs read it: the generic scenario (:func:`flexrobot.cosim.load_scenario`)
with the robot's derived signals for [[checks]] (``tracking_error_<i>``), and every controller
told its host's delay.

A controller with an ``input_delay`` parameter (SlowRLC, FastLQR) predicts its state that many
steps ahead on its nominal model and acts on the prediction. Where the scenario leaves it unset,
it gets the steps its outputs take to reach the plant under the scenario's algorithm
(:func:`flexrobot.cosim.master.host_delays`: 0 under Gauss-Seidel, 2 for the slow controller and
1 for the fast one under Jacobi), so that a run under Jacobi tracks as one under Gauss-Seidel.
"""

from __future__ import annotations

from types import SimpleNamespace

from ..cosim.master import host_delays
from ..cosim.scenario import Scenario
from ..cosim.scenario import load_scenario as load_generic
from .metrics import DERIVED

DELAY_PARAMETER = "input_delay"


def told_delays(scenario: Scenario) -> dict:
    """instance -> the host delay, in steps, of every component with an ``input_delay``
    parameter that the scenario (its file and overrides) leaves unset."""
    written = scenario.data.get("components", {})
    told = [n for n, vs in scenario.variables.items()
            if getattr(vs.get(DELAY_PARAMETER), "causality", "") == "parameter"
            and DELAY_PARAMETER not in written.get(n, {}).get("parameters", {})]
    if not told:
        return {}
    kinds = {n: SimpleNamespace(is_sampler=any(v.depends_on_inputs for v in vs.values() if v.causality == "output"))
             for n, vs in scenario.variables.items()}
    delays = host_delays(kinds, scenario.connections, scenario.algorithm, scenario.order)
    return {n: delays[n] for n in told if n in delays}


def load_scenario(source, overrides: dict | None = None) -> Scenario:
    """The scenario (as :func:`flexrobot.cosim.load_scenario` reads it, with this robot's derived
    signals), every controller with an unset ``input_delay`` given its host delay."""
    scenario = load_generic(source, overrides, derived=DERIVED)
    for name, delay in told_delays(scenario).items():
        if delay:  # 0 is the declared default: the scenario stays as written
            scenario.components[name].parameters[DELAY_PARAMETER] = delay
    return scenario


def export_ssp(source, out_path, **options) -> list[str]:
    """:func:`flexrobot.cosim.scenario.ssp.export_ssp` of a scenario read by this robot's loader,
    so that the controllers are told the delay of the Jacobi masters that run SSPs."""
    from ..cosim.scenario.ssp import export_ssp as export

    return export(source, out_path, load=load_scenario, **options)
