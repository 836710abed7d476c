"""Checking one FMI 2.0 Co-Simulation FMU on its own (``flexrobot check FMU``).

The checks any FMU gets: fmpy's validation problems, the capability flags, instantiation, and a
standalone run with default inputs over the default experiment (at most 1 s). :func:`run_alone`
runs an FMU alone with given inputs, for checks of a particular FMU's behaviour (a layer above
adds those for its own FMUs).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from .components.fmu import FMUComponent, load_description
from .master import Master


@dataclass
class Check:
    name: str
    passed: bool
    detail: str = ""

    def __str__(self):
        return f"{'PASS' if self.passed else 'FAIL'}  {self.name}{': ' + self.detail if self.detail else ''}"


def run_alone(path, start=None, t_end=None, h=None, inputs=None, record=()):
    """(RunResult, FMUComponent) of the FMU run alone from the start values ``start`` to
    ``t_end`` at step ``h`` (default: its default experiment, at most 1 s), recording ``record``
    (its variable names); ``inputs(k)`` -> the input values to set before step k."""
    comp = FMUComponent("unit", path)
    md = comp.md
    ex = md.defaultExperiment
    h = h or float(ex.stepSize if ex and ex.stepSize else 1e-3)
    t_end = t_end or min(1.0, float(ex.stopTime if ex and ex.stopTime else 1.0))
    events = []
    if inputs is not None:
        for k in range(int(round(t_end / h))):
            events += [(k, "unit", n, v) for n, v in inputs(k).items()]
    master = Master({"unit": comp}, [], record=[f"unit.{r}" for r in record], events=events)
    return master.run(0.0, t_end, h, {"unit": start or {}}), comp


def check_fmu(path: Path | str) -> list[Check]:
    """Every generic check, in order; a failed early check skips those that need it (the last
    one, the standalone run, passed means the FMU runs). FMUError (a user's mistake) when the
    file is not an FMI 2.0 Co-Simulation FMU at all."""
    path = Path(path)
    out = []
    md = load_description(path)
    from fmpy.validation import validate_fmu

    problems = validate_fmu(str(path))
    out.append(Check("model description valid (fmpy.validation)", not problems,
                     "; ".join(problems[:5]) + (f" (+{len(problems) - 5} more)" if len(problems) > 5 else "")))
    cs = md.coSimulation
    flags = {f: bool(getattr(cs, f, False)) for f in ("canGetAndSetFMUstate", "canSerializeFMUstate",
                                                    "canHandleVariableCommunicationStepSize",
                                                    "canBeInstantiatedOnlyOncePerProcess", "needsExecutionTool")}
    out.append(Check("capability flags", True, ", ".join(f"{k}={'true' if v else 'false'}" for k, v in flags.items())))
    r, comp = run_alone(path)
    inst_failed = r.failed_component and "instantiate" in r.stop_reason
    out.append(Check("instantiate", not inst_failed, r.stop_reason if inst_failed else md.coSimulation.modelIdentifier))
    if inst_failed:
        return out
    out.append(Check(f"standalone run with default inputs ({r.steps} steps to t = {r.t_end:g} s)",
                     r.completed, "" if r.completed else r.stop_reason))
    return out
