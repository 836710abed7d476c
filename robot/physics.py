"""``flexrobot check`` on this robot's FMUs: the generic checks of any FMU
(:func:`flexrobot.cosim.check.check_fmu`) and, for ours, one physical check each, on the FMU run
alone (:func:`flexrobot.cosim.check.run_alone`):

* FlexibleSpaceRobot conserves its energy with zero torque from a deformed state;
* SlowRLC's torques stay within k0 + k1 + k2 + gamma (eq. 49) under random inputs;
* FastLQR's motor torques are tau_m = (I + K_c) tau_n - K_c tau (eq. 13).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..cosim.check import Check, check_fmu as generic_checks, run_alone
from ..cosim.components.fmu import load_description


def plant_energy(path: Path) -> Check:
    name = "energy conserved with zero torque"
    start = {"q_b_start": 0.01, "delta_11_start": 0.01, "delta_21_start": 0.005,
             "q_m1_start": 0.75, "dq_1_start": 0.1}
    r, _ = run_alone(path, start, 1.0, 1e-3, record=("E_total",))
    if not r.completed:
        return Check(name, False, r.stop_reason)
    E = r.column("unit.E_total")
    drift = float(np.abs(E - E[0]).max() / E[0])
    return Check(name, drift < 1e-6, f"relative drift {drift:.2e} over 1 s (bound 1e-6)")


def slow_bound(path: Path) -> Check:
    from ..controllers import input_bound
    from ..controllers.units import SlowUnit

    name = "|tau_oj| <= k0 + k1 + k2 + gamma (eq. 49)"
    rng = np.random.default_rng(1)
    names = list(SlowUnit.INPUTS)
    scale = {n: (0.5 if n.startswith("q") else 2.0 if n.startswith("dq") else 0.02) for n in names}
    draws = [{n: float(rng.normal(0, scale[n])) for n in names} for _ in range(500)]
    r, _ = run_alone(path, {}, 0.5, 1e-3, inputs=lambda k: draws[k], record=("tau_0", "tau_ns1", "tau_ns2"))
    if not r.completed:
        return Check(name, False, r.stop_reason)
    bound = input_bound(SlowUnit().slow_params())
    peak = np.abs(r.array()).max(axis=0)
    return Check(name, bool(np.all(peak <= bound + 1e-9)),
                 f"peak {np.round(peak, 3).tolist()} N.m, bound {np.round(bound, 3).tolist()} N.m")


def fast_compensation(path: Path) -> Check:
    from ..controllers.units import FastUnit

    name = "tau_m = (I + K_c) tau_n - K_c tau (eq. 13)"
    rng = np.random.default_rng(1)
    unit = FastUnit()
    K_c = np.array([unit["Kc_1"], unit["Kc_2"]])
    K_m = np.array([unit["nominal_k_m1"], unit["nominal_k_m2"]])
    draws = [{"tau_ns1": float(rng.normal(0, 10)), "tau_ns2": float(rng.normal(0, 10)),
              "q_m1": 0.8 + float(rng.normal(0, 0.01)), "q_m2": 1.2 + float(rng.normal(0, 0.01))}
             for _ in range(100)]
    r, _ = run_alone(path, {"tau_ns1": 0.0}, 0.1, 1e-3, inputs=lambda k: {**draws[k], "q_1": 0.8, "q_2": 1.2},
                     record=("tau_m1", "tau_m2", "tau_nf1", "tau_nf2"))
    if not r.completed:
        return Check(name, False, r.stop_reason)
    a = r.array()[1:]
    ins = np.array([[d["tau_ns1"], d["tau_ns2"], d["q_m1"] - 0.8, d["q_m2"] - 1.2] for d in draws])
    expected = (1 + K_c) * (ins[:, :2] + a[:, 2:4]) - K_c * K_m * ins[:, 2:4]
    err = float(np.abs(expected - a[:, :2]).max())
    return Check(name, err < 1e-9, f"max deviation {err:.1e} N.m")


#: model identifier -> the physical check of that FMU
PHYSICS = {"FlexibleSpaceRobot": plant_energy, "SlowRLC": slow_bound, "FastLQR": fast_compensation}


def check_fmu(path: Path | str) -> list[Check]:
    """The generic checks of the FMU, then, for one of ours that ran, its physical check."""
    path = Path(path)
    out = generic_checks(path)
    physics = PHYSICS.get(load_description(path).coSimulation.modelIdentifier)
    if physics is not None and out[-1].passed:  # the last generic check: it ran
        out.append(physics(path))
    return out
