"""The summary metrics of a closed-loop run of this robot: tracking errors, the slow controller's
torques against their eq. 49 bound, the motor torques, deformation peaks, from the recorded
signals, which are found by name in whichever component has them as outputs (our units, or FMUs
with the same variable names). docs/results.md lists them.
"""

from __future__ import annotations

import numpy as np

from ..cosim.results import stat

AXES = ("0", "1", "2")
#: the variables the metrics read, found by name in whichever component has them as outputs
SIGNALS = (("q_b", "sigma_1", "sigma_2", "delta_11", "delta_12", "delta_21", "delta_22",
            "tau_0", "tau_ns1", "tau_ns2", "tau_m1", "tau_m2")
           + tuple(f"q_{i}" for i in AXES) + tuple(f"qd_{i}" for i in AXES))
DEFORMATIONS = ("q_b", "sigma_1", "sigma_2", "delta_11", "delta_12", "delta_21", "delta_22")


def metric_signals(scenario) -> dict:
    """metric name -> "<instance>.<variable>": the first component with that output."""
    out = {}
    for name in SIGNALS:
        for inst, variables in scenario.variables.items():
            v = variables.get(name)
            if v is not None and v.causality == "output":
                out[name] = f"{inst}.{name}"
                break
    return out


def _slow_unit(scenario):
    """The first SlowRLC unit of the scenario (its component spec), or None."""
    return next((s for s in scenario.components.values() if s.builtin and s.fmu == "SlowRLC"), None)


def torque_bound(scenario) -> list | None:
    """k0 + k1 + k2 + gamma (eq. 49), one per axis, of the first SlowRLC unit of the scenario, or
    None."""
    spec = _slow_unit(scenario)
    if spec is None:
        return None
    from ..controllers import input_bound
    from ..controllers.units import SlowUnit

    return input_bound(SlowUnit(**spec.parameters).slow_params()).tolist()


def has_torque_bound(scenario) -> bool:
    """Whether torque_bound(scenario) is not None, without computing it (which loads the plant's
    compiled kernels)."""
    return _slow_unit(scenario) is not None


#: the signals derived from the recorded ones, which a scenario's [[checks]] may name
DERIVED = {f"tracking_error_{i}": f"qd_{i} - q_{i}, the tracking error of axis {i} (rad)" for i in AXES}


def signals(columns: dict, refs: dict) -> dict:
    """Recorded arrays by metric name, plus the DERIVED tracking_error_i = qd_i - q_i."""
    out = {n: columns[ref] for n, ref in refs.items() if ref in columns}
    for i in AXES:
        if f"qd_{i}" in out and f"q_{i}" in out:
            out[f"tracking_error_{i}"] = out[f"qd_{i}"] - out[f"q_{i}"]
    return out


def metrics(times: np.ndarray, s: dict, bound) -> dict:
    """The summary metrics (docs/results.md) from the signals (absent signals are skipped)."""
    m = {}
    err = [s.get(f"tracking_error_{i}") for i in AXES]
    if all(e is not None for e in err) and len(times):
        m["final_error"] = [abs(float(e[-1])) for e in err]
        m["rms_error"] = [stat(e, "rms") for e in err]
        half = times >= times[0] + 0.5 * (times[-1] - times[0])
        m["rms_error_second_half"] = [stat(e[half], "rms") for e in err]
    tau = [s.get(n) for n in ("tau_0", "tau_ns1", "tau_ns2")]
    if all(t is not None for t in tau):
        m["peak_tau_oj"] = [stat(t, "max_abs") for t in tau]
        if bound is not None:
            m["tau_oj_bound"] = bound
            m["tau_oj_within_bound"] = bool(all(p <= b + 1e-9 for p, b in zip(m["peak_tau_oj"], bound)))
    tm = [s.get(n) for n in ("tau_m1", "tau_m2")]
    if all(t is not None for t in tm):
        m["peak_tau_m"] = [stat(t, "max_abs") for t in tm]
    deform = {n: s[n] for n in DEFORMATIONS if n in s}
    if deform:
        m["peak_deformation"] = {n: stat(v, "max_abs") for n, v in deform.items()}
        m["rms_deformation"] = {n: stat(v, "rms") for n, v in deform.items()}
    return m


def metric_unit(column: str) -> str:
    """The SI unit of a metric or of its runs.csv column (``final_error_0``,
    ``rms_deformation_q_b``), or "" for one without (a count, a flag)."""
    for prefix, unit in (("final_error", "rad"), ("rms_error", "rad"), ("peak_tau", "N.m"), ("tau_oj_bound", "N.m")):
        if column.startswith(prefix):
            return unit
    for prefix in ("peak_deformation_", "rms_deformation_"):
        if column.startswith(prefix):
            return "rad" if column[len(prefix):].startswith("sigma") else "m"
    return ""
