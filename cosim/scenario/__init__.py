"""Scenario files (TOML): the schema, the validators, the shipped scenarios, and SSP 1.0.

The skeleton is fixed (docs/scenarios.md: name, description, [experiment], [components.<name>] with
``fmu`` and ``parameters``, [[connections]] with ``from`` / ``to``, [output]). Added here:

* connections by pattern: ``from = "plant.*"``, ``to = ["slow.*", "fast.*"]`` connects every
  output of ``plant`` to the same-named input of ``slow`` and of ``fast`` (``*`` and ``?`` match
  as in shell patterns; every output matched must find at least one input);
* [[events]]: ``time``, ``variable = "<instance>.<variable>"``, ``value``: set an unconnected input
  or a tunable parameter at that time (applied before the step that starts there);
* [[checks]]: ``variable`` (a recorded variable, or a derived signal that the layer loading the
  scenario names: the robot's ``tracking_error_<i>`` = qd_i - q_i),
  ``stat`` ("final", "max_abs", "rms", "max", "min", "mean"), optional ``window = [t0, t1]``,
  and ``max`` and/or ``min``; or ``diverges_before = t`` (the run must stop with a failure before
  t). A check whose window the run does not cover is skipped, with the reason;
* ``experiment``: ``initialization`` (``"sequential"``, default, or ``"simultaneous"``, as libcosim
  and ecos initialize), ``order`` (the Gauss-Seidel order, every instance once), ``iterations``
  and ``tolerance`` (repeat each macro step until the coupled inputs change by less);
* ``output.animation = true``: write the robot's animation with the results;
* a path ending in ``.ssp`` is read as an SSP 1.0 package (:mod:`.ssp`); a bare name such as
  ``paper-ilrci`` is a shipped scenario.

Validation collects every problem of the schema, the types, the wiring, the outputs, the checks,
the events and the overrides in one pass and raises one ScenarioError whose lines each name the
file, the key (an override as ``--set KEY=VALUE``) and the reason.
"""

from ...contract import ScenarioError
from .load import apply_overrides, load_scenario, read_toml, scenario_path, shipped_scenarios
from .schema import SCHEMA, STATS
from .spec import Check, ComponentSpec, Scenario

__all__ = ["SCHEMA", "STATS", "Check", "ComponentSpec", "Scenario", "ScenarioError",
           "apply_overrides", "load_scenario", "read_toml", "scenario_path", "shipped_scenarios"]
