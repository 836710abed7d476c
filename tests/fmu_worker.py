"""Runs FMUs in a fresh process for the tests (the FMUs are black boxes here).

    python tests/fmu_worker.py PROBE FMU_DIR OUT.json

The process imports no flexrobot code before loading the FMUs, so they run the copy they bundle;
each probe writes its measurements as JSON. faulthandler reports a crash with its Python stack
(the FMUs' pythonfmu 0.7.0 binaries have shown heap corruption in this workplace); after the
results are written the process leaves with os._exit, so that a fault in the binaries' teardown
at interpreter exit is told apart from one during the probe (the marker line on stderr).
"""

import faulthandler
import json
import os
import sys
from pathlib import Path

import numpy as np

H = 1e-3


def _closed_loop(fmu_dir, n_steps, algorithm="gauss-seidel", fast=None):
    from flexrobot.cosim.master import Master, connect_by_name
    from flexrobot.robot.paper import PAPER_COMPONENTS, PAPER_WIRING
    from flexrobot.cosim import FMUComponent

    comps = {n: FMUComponent(n, Path(fmu_dir) / f"{mid}.fmu") for n, mid in PAPER_COMPONENTS.items()}
    record = ["plant.q_0", "plant.q_1", "plant.q_2", "plant.delta_11", "plant.sigma_1", "slow.tau_0",
              "slow.tau_ns1", "fast.tau_m1", "fast.tau_m2"]
    master = Master(comps, connect_by_name(comps, PAPER_WIRING), algorithm=algorithm, record=record)
    r = master.run(0.0, n_steps * H, H, {"fast": fast or {"Rf": 1000.0}})
    return {"completed": r.completed, "reason": r.stop_reason, "columns": r.columns, "data": r.array().tolist()}


def probe_closed_loop(fmu_dir):
    out = {"gs": _closed_loop(fmu_dir, 300), "jacobi": _closed_loop(fmu_dir, 300, "jacobi")}
    out["bundled_from"] = sys.modules["flexrobot.plant"].__file__
    return out


def _slave(fmu_dir, mid, name):
    from fmpy import extract, read_model_description
    from fmpy.fmi2 import FMU2Slave

    path = str(Path(fmu_dir) / f"{mid}.fmu")
    md = read_model_description(path)
    unzip = _slave.dirs.setdefault(path, extract(path))
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=unzip, modelIdentifier=mid, instanceName=name)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    return fmu, vr


_slave.dirs = {}


_LOG: dict[str, list] = {}  #: instance name -> its log messages


def _logger(env, instance, status, category, message):
    _LOG.setdefault(instance.decode(), []).append(message.decode())


def _callbacks():
    from fmpy import fmi2

    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(_logger)
    callbacks.allocateMemory = fmi2.defaultCallbacks.allocateMemory
    callbacks.freeMemory = fmi2.defaultCallbacks.freeMemory
    _callbacks.keep.append(callbacks)
    return callbacks


_callbacks.keep = []


def _start(fmu, reals=None, strings=None, vr=None):
    fmu.instantiate(callbacks=_callbacks(), loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    for n, v in (reals or {}).items():
        fmu.setReal([vr[n]], [v])
    for n, v in (strings or {}).items():
        fmu.setString([vr[n]], [v])
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()


def probe_fmpy(fmu_dir):
    """State round trips, robustness, two instances: fmpy's FMU2Slave directly."""
    from fmpy.fmi1 import FMICallException

    out = {}
    # state: save, step, restore, step -> bitwise equal; also through serialization
    for mid, reals in (("FlexibleSpaceRobot", {"delta_11_start": 0.01, "q_m1_start": 0.75}),
                       ("SlowRLC", {"qd_amplitude_1": 0.2, "period": 2.0})):
        fmu, vr = _slave(fmu_dir, mid, "state")
        _start(fmu, reals, vr=vr)
        outs = [vr[n] for n in (["q_1", "delta_11", "dq_m1", "E_total"] if mid == "FlexibleSpaceRobot"
                                else ["tau_0", "tau_ns1", "u_rc_1", "qh_1"])]
        ins = [vr[n] for n in (["tau_m1"] if mid == "FlexibleSpaceRobot" else ["q_1", "dq_1"])]

        def run(k0, n):
            vals = []
            for k in range(k0, k0 + n):
                fmu.setReal(ins, [0.3 * np.sin(0.05 * k)] * len(ins))
                fmu.doStep(k * H, H)
                vals.append(list(fmu.getReal(outs)))
            return vals

        run(0, 50)
        state = fmu.getFMUstate()
        blob = fmu.serializeFMUstate(state)
        first = run(50, 50)
        fmu.setFMUstate(state)
        again = run(50, 50)
        fmu.setFMUstate(fmu.deSerializeFMUstate(blob))
        serial = run(50, 50)
        fmu.freeFMUstate(state)
        out[f"state_{mid}"] = {"first": first, "again": again, "serial": serial,
                               "moved": first[0] != first[-1]}
        fmu.terminate()
        fmu.freeInstance()

    # robustness: a refused parameter ends initialization with fmi2Error and its reason; a NaN
    # input or a diverging integration makes the step a Discard; then a clean shutdown
    cases = {
        "nan_input": ("FlexibleSpaceRobot", {}, {}, ("tau_m1", float("nan"))),
        "bad_parameter": ("FlexibleSpaceRobot", {"k_b": -500.0}, {}, None),
        "percent_in_message": ("FlexibleSpaceRobot", {}, {"integrator": "100% fast"}, None),
        # one RK4 step per ms on a 7e4 rad/s rotor mode: grows by ~1e6 per step until it overflows
        "diverging": ("FlexibleSpaceRobot", {"J_m1": 1e-8, "max_substep": 1e-3, "q_m1_start": 0.8},
                      {"integrator": "rk4"}, None),
        "slow_bad_gain": ("SlowRLC", {"K0_1": -1.0}, {}, None),
        "fast_inf_input": ("FastLQR", {}, {}, ("tau_ns1", float("inf"))),
    }
    for case, (mid, reals, strings, bad) in cases.items():
        fmu, vr = _slave(fmu_dir, mid, case)
        messages = _LOG.setdefault(case, [])
        status, step = "ok", None
        try:
            _start(fmu, reals, strings, vr)
        except FMICallException as exc:
            status = "init " + {2: "discard", 3: "error", 4: "fatal"}.get(exc.status, str(exc.status))
        if status == "ok":
            if bad:
                fmu.setReal([vr[bad[0]]], [bad[1]])
            for step in range(200):
                try:
                    fmu.doStep(step * H, H)
                except FMICallException as exc:
                    status = {2: "discard", 3: "error", 4: "fatal"}.get(exc.status, str(exc.status))
                    break
        terminated = True
        try:
            fmu.terminate()
        except FMICallException:
            terminated = False
        fmu.freeInstance()
        out[case] = {"status": status, "terminated": terminated, "step": step, "log": list(messages)}

    # two instances of one FMU, interleaved, against each alone
    def trajectory(instances, starts, n=100):
        fmus = []
        for i, s in enumerate(starts):
            fmu, vr = _slave(fmu_dir, "FlexibleSpaceRobot", f"twin{i}{instances}")
            _start(fmu, {"delta_11_start": s}, vr=vr)
            fmus.append(fmu)
        res = [[] for _ in fmus]
        for k in range(n):
            for f, r in zip(fmus, res):
                f.doStep(k * H, H)
                r.append(f.getReal([vr["delta_11"], vr["q_0"]]))
        for f in fmus:
            f.terminate()
            f.freeInstance()
        return res

    together = trajectory("both", [0.01, 0.02])
    alone = [trajectory("a", [0.01])[0], trajectory("b", [0.02])[0]]
    out["twins"] = {"together": together, "alone": alone}
    return out


def _step_calls(unzip, name):
    """The plant FMU through one call sequence of the hot path and around it: each call's status,
    values and the log messages it caused."""
    from fmpy import read_model_description
    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import FMU2Slave, fmi2LastSuccessfulTime

    md = read_model_description(str(Path(unzip) / "modelDescription.xml"))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    fmu = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip), modelIdentifier="FlexibleSpaceRobot",
                    instanceName=name)
    log = _LOG.setdefault(name, [])
    calls = []

    def call(what, fn, *args):
        before = len(log)
        try:
            value, status = fn(*args), "ok"
        except FMICallException as exc:
            value, status = None, exc.status
        if isinstance(value, (list, tuple)):
            value = [float(v) for v in value]
        calls.append([what, status, value, log[before:]])

    ins = [vr["tau_0"], vr["tau_m1"], vr["tau_m2"]]
    outs = [vr[n] for n in ("q_0", "delta_11", "dq_m1", "sigma_1", "E_total")]
    state = [vr[n] for n in ("q_m2", "q_0", "delta_22", "dq_1")]

    def run(k0, n):
        for k in range(k0, k0 + n):
            call("setReal", fmu.setReal, ins, [0.2, 0.3 * np.sin(0.1 * k), -0.1])
            call("doStep", fmu.doStep, k * H, H)
            call("getReal", fmu.getReal, outs)  # sigma_1 and E_total are computed when read
            call("getReal state", fmu.getReal, state)  # computed at every step
            call("lastSuccessfulTime", fmu.getRealStatus, fmi2LastSuccessfulTime)

    fmu.instantiate(callbacks=_callbacks(), loggingOn=True)
    fmu.setupExperiment(startTime=0.0)
    call("setReal start", fmu.setReal, [vr["delta_11_start"]], [0.01])
    fmu.enterInitializationMode()
    call("getReal in initialization", fmu.getReal, [vr["delta_11"], vr["E_total"]])
    fmu.exitInitializationMode()
    call("getReal mixed", fmu.getReal, [vr["tau_m1"], vr["q_0"], vr["k_b"]])
    run(0, 5)
    call("setReal nan", fmu.setReal, [vr["tau_m1"]], [float("nan")])
    call("doStep nan", fmu.doStep, 5 * H, H)
    call("lastSuccessfulTime after discard", fmu.getRealStatus, fmi2LastSuccessfulTime)
    call("setReal unknown", fmu.setReal, [9999], [1.0])
    call("getReal unknown", fmu.getReal, [9999])
    call("doStep refused", fmu.doStep, 5 * H, H)
    fmu.reset()
    fmu.setupExperiment(startTime=0.0)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    run(0, 3)
    fmu.terminate()
    fmu.freeInstance()
    return calls


def probe_step_calls(fmu_dir):
    """The plant FMU with its binary (the loader, whose fast path makes the calls of a step) and
    with pythonfmu's binary alone in its place, through the same calls (_step_calls)."""
    import shutil
    from fmpy import extract

    ours = Path(extract(str(Path(fmu_dir) / "FlexibleSpaceRobot.fmu")))
    binaries = ours / "binaries" / "linux64"
    out = {"loader": (binaries / "FlexibleSpaceRobot.pythonfmu.so").exists()}
    out["ours"] = _step_calls(ours, "ours")
    if out["loader"]:
        plain = Path(str(ours) + "-pythonfmu")
        shutil.copytree(ours, plain)
        shutil.copy(binaries / "FlexibleSpaceRobot.pythonfmu.so", plain / "binaries" / "linux64" / "FlexibleSpaceRobot.so")
        out["pythonfmu"] = _step_calls(plain, "pythonfmu")
    return out


def probe_refused(fmu_dir):
    """A value the plant refuses, in fmpy's simulate_fmu."""
    from fmpy import simulate_fmu

    log = []
    try:
        simulate_fmu(str(Path(fmu_dir) / "FlexibleSpaceRobot.fmu"), stop_time=0.01, start_values={"k_b": -500.0},
                     debug_logging=True, logger=lambda *args: log.append(args[-1].decode() if isinstance(args[-1], bytes) else str(args[-1])))
        return {"fmpy": {"raised": None, "message": "", "log": log}}
    except Exception as exc:  # what fmpy raises is the point
        return {"fmpy": {"raised": type(exc).__name__, "message": str(exc), "log": log}}


def probe_refused_libcosim(fmu_dir):
    """A value the plant refuses, in libcosim: it reports the FMU's message (and libcosimpy then
    ends the process: its error escapes a worker thread)."""
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimSlave import CosimLocalSlave

    path = str(Path(fmu_dir) / "FlexibleSpaceRobot.fmu")
    vr = {v.name: v.valueReference for v in read_model_description(path).modelVariables}
    ex = CosimExecution.from_step_size(step_size=int(1e6))
    idx = ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name="plant"))
    ex.real_initial_value(idx, vr["k_b"], -500.0)
    return {"stepped": bool(ex.step(1))}


def probe_libcosim(fmu_dir):
    from fmpy import read_model_description
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver
    from libcosimpy.CosimSlave import CosimLocalSlave

    out = {}
    for mid in ("FlexibleSpaceRobot", "SlowRLC", "FastLQR"):
        path = str(Path(fmu_dir) / f"{mid}.fmu")
        vr = {v.name: v.valueReference for v in read_model_description(path).modelVariables}
        ex = CosimExecution.from_step_size(step_size=int(1e6))  # 1 ms, in ns
        idx = ex.add_local_slave(CosimLocalSlave(fmu_path=path, instance_name="unit"))
        obs = CosimObserver.create_last_value()
        ex.add_observer(obs)
        name = {"FlexibleSpaceRobot": "q_0", "SlowRLC": "tau_0", "FastLQR": "tau_m1"}[mid]
        ok = ex.step(100)
        out[mid] = {"ok": bool(ok), "value": obs.last_real_values(idx, [vr[name]])[0]}
    return out


def probe_ecos(fmu_dir):
    from ecospy import EcosSimulation, EcosSimulationStructure

    out = {}
    for mid, name in (("FlexibleSpaceRobot", "q_0"), ("SlowRLC", "tau_0"), ("FastLQR", "tau_m1")):
        ss = EcosSimulationStructure()
        ss.add_model("unit", str(Path(fmu_dir) / f"{mid}.fmu"))
        sim = EcosSimulation(structure=ss, step_size=1e-3)
        sim.init()
        sim.step(100)
        out[mid] = {"time": sim.get_time(), "value": sim.get_real(f"unit::{name}")}
        sim.terminate()
        sim.free()
    return out


if __name__ == "__main__":
    faulthandler.enable()
    probe, fmu_dir, dest = sys.argv[1:4]
    result = globals()[f"probe_{probe}"](fmu_dir)
    Path(dest).write_text(json.dumps(result))
    print(f"probe {probe}: results written", file=sys.stderr, flush=True)
    sys.stdout.flush()
    os._exit(0)
