"""``flexrobot check FMU``: check one FMI 2.0 Co-Simulation FMU on its own.

Generic checks for any FMU: fmpy's validation problems, the capability flags, instantiation, and
a standalone run with default inputs over the default experiment (at most 1 s). For our three
FMUs also a physical check: the plant conserves energy with zero torque from a deformed state;
SlowRLC's torques stay within eq. 49 under random inputs; FastLQR's motor torques satisfy eq. 13.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..contract import BUILTINS
from .components.fmu import FMUComponent, load_description
from .master import Master


@dataclass
class Check:
    name: str
    passed: bool
    detail: str = ""

    def __str__(self):
        return f"{'PASS' if self.passed else 'FAIL'}  {self.name}{': ' + self.detail if self.detail else ''}"


def _standalone(path, start=None, t_end=None, h=None, inputs=None, record=()):
    """Run one FMU alone; inputs(k) -> dict of input values before step k."""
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


def _physics(mid: str, path: Path) -> Check:
    if mid == "FlexibleSpaceRobot":
        start = {"q_b_start": 0.01, "delta_11_start": 0.01, "delta_21_start": 0.005,
                 "q_m1_start": 0.75, "dq_1_start": 0.1}
        r, _ = _standalone(path, start, 1.0, 1e-3, record=("E_total",))
        if not r.completed:
            return Check("energy conserved with zero torque", False, r.stop_reason)
        E = r.column("unit.E_total")
        drift = float(np.abs(E - E[0]).max() / E[0])
        return Check("energy conserved with zero torque", drift < 1e-6,
                     f"relative drift {drift:.2e} over 1 s (bound 1e-6)")
    rng = np.random.default_rng(1)
    if mid == "SlowRLC":
        from ..controllers import SlowController
        from ..controllers.units import SlowUnit
        names = list(SlowUnit.INPUTS)
        scale = {n: (0.5 if n.startswith("q") else 2.0 if n.startswith("dq") else 0.02) for n in names}
        draws = [{n: float(rng.normal(0, scale[n])) for n in names} for _ in range(500)]
        r, _ = _standalone(path, {}, 0.5, 1e-3, inputs=lambda k: draws[k],
                           record=("tau_0", "tau_ns1", "tau_ns2"))
        if not r.completed:
            return Check("|tau_oj| <= k0 + k1 + k2 + gamma (eq. 49)", False, r.stop_reason)
        ctl = SlowController(SlowUnit().slow_params())
        bound = np.add(np.add(ctl.params.K_0, ctl.params.K_1), ctl.params.K_2) + ctl.gamma
        peak = np.abs(r.array()).max(axis=0)
        return Check("|tau_oj| <= k0 + k1 + k2 + gamma (eq. 49)", bool(np.all(peak <= bound + 1e-9)),
                     f"peak {np.round(peak, 3).tolist()} N.m, bound {np.round(bound, 3).tolist()} N.m")
    if mid == "FastLQR":
        from ..controllers.units import FastUnit
        unit = FastUnit()
        K_c = np.array([unit["Kc_1"], unit["Kc_2"]])
        K_m = np.array([unit["nominal_k_m1"], unit["nominal_k_m2"]])
        draws = [{"tau_ns1": float(rng.normal(0, 10)), "tau_ns2": float(rng.normal(0, 10)),
                  "q_m1": 0.8 + float(rng.normal(0, 0.01)), "q_m2": 1.2 + float(rng.normal(0, 0.01))}
                 for _ in range(100)]
        start = {"tau_ns1": 0.0}
        r, _ = _standalone(path, start, 0.1, 1e-3, inputs=lambda k: {**draws[k], "q_1": 0.8, "q_2": 1.2},
                           record=("tau_m1", "tau_m2", "tau_nf1", "tau_nf2"))
        if not r.completed:
            return Check("tau_m = (I + K_c) tau_n - K_c tau (eq. 13)", False, r.stop_reason)
        a = r.array()[1:]
        ins = np.array([[d["tau_ns1"], d["tau_ns2"], d["q_m1"] - 0.8, d["q_m2"] - 1.2] for d in draws])
        expected = (1 + K_c) * (ins[:, :2] + a[:, 2:4]) - K_c * K_m * ins[:, 2:4]
        err = float(np.abs(expected - a[:, :2]).max())
        return Check("tau_m = (I + K_c) tau_n - K_c tau (eq. 13)", err < 1e-9, f"max deviation {err:.1e} N.m")
    return Check("physical check", True, "not one of ours: none")


def check_fmu(path: Path | str) -> list[Check]:
    """Every check, in order; a failed early check skips those that need it. FMUError (a user's
    mistake) when the file is not an FMI 2.0 Co-Simulation FMU at all."""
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
    r, comp = _standalone(path)
    inst_failed = r.failed_component and "instantiate" in r.stop_reason
    out.append(Check("instantiate", not inst_failed, r.stop_reason if inst_failed else md.coSimulation.modelIdentifier))
    if inst_failed:
        return out
    out.append(Check(f"standalone run with default inputs ({r.steps} steps to t = {r.t_end:g} s)",
                     r.completed, "" if r.completed else r.stop_reason))
    mid = md.coSimulation.modelIdentifier
    if mid in BUILTINS and r.completed:
        out.append(_physics(mid, path))
    return out
