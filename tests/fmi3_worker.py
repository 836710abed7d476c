"""Runs the FMI 3.0 FMUs' failure cases in a fresh process (a regression there must not take
the test session down):

    python tests/fmi3_worker.py FMU3_DIR OUT.json

fmpy's FMU3Slave and FMU3Model, the instances made with logging off (fmpy's default), so that
the reasons shown are those an fmpy user sees. flexrobot is imported first: the FMUs then share
its compiled kernels (the code hash matches), as in any Python host that has flexrobot.
"""

import ctypes
import json
import sys
from pathlib import Path

import flexrobot.controllers  # noqa: F401 - see the docstring
import flexrobot.plant  # noqa: F401

from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi3 import FMU3Model, FMU3Slave

STATUS = {2: "discard", 3: "error", 4: "fatal"}


def instance(fmu_dir, mid, name, kind=FMU3Slave):
    path = str(Path(fmu_dir) / f"{mid}.fmu")
    md = read_model_description(path)
    unzip = instance.dirs.setdefault(path, str(extract(path)))
    log = []
    fmu = kind(guid=md.guid, unzipDirectory=unzip, modelIdentifier=mid, instanceName=name)
    fmu.instantiate(logMessage=lambda env, status, category, message: log.append([status, message.decode()]))
    return fmu, {v.name: v.valueReference for v in md.modelVariables}, log, unzip


instance.dirs = {}


def attempt(fn, *args):
    """'ok', or the status name of the FMICallException fn raised."""
    try:
        fn(*args)
        return "ok"
    except FMICallException as exc:
        return STATUS.get(exc.status, str(exc.status))


def main(fmu_dir, dest):
    out = {}
    fmu, vr, log, _ = instance(fmu_dir, "FlexibleSpaceRobot", "refused")
    fmu.setFloat64([vr["k_b"]], [-500.0])
    fmu.enterInitializationMode()
    out["refused"] = {"exit": attempt(fmu.exitInitializationMode), "log": list(log)}
    fmu.terminate()
    fmu.freeInstance()

    fmu, vr, log, _ = instance(fmu_dir, "SlowRLC", "nan")
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.setFloat64([vr["q_1"]], [float("nan")])
    first = attempt(fmu.doStep, 0.0, 1e-3)
    again = attempt(fmu.doStep, 1e-3, 1e-3)
    out["nan"] = {"step": first, "again": again, "terminate": attempt(fmu.terminate), "log": list(log)}
    fmu.freeInstance()

    fmu, vr, log, _ = instance(fmu_dir, "FlexibleSpaceRobot", "me", FMU3Model)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fmu.enterContinuousTimeMode()
    dx = (ctypes.c_double * 20)()
    fmu.setFloat64([vr["tau_m2"]], [float("inf")])
    inf = attempt(fmu.getContinuousStateDerivatives, dx, 20)
    fmu.setFloat64([vr["tau_m2"]], [2.0])
    finite = attempt(fmu.getContinuousStateDerivatives, dx, 20)
    short = attempt(fmu.getContinuousStates, dx, 19)
    out["me"] = {"inf": inf, "finite": finite, "ddq_m2": dx[19], "short": short, "log": list(log)}
    fmu.terminate()
    fmu.freeInstance()

    # pythonfmu3 alone: std::terminate on an unsupported function, a crash on a call after a Fatal
    fmu, vr, log, unzip = instance(fmu_dir, "FastLQR", "limits")
    lib = ctypes.CDLL(f"{unzip}/binaries/x86_64-linux/FastLQR.so")
    vrs, f32 = (ctypes.c_uint * 1)(0), (ctypes.c_float * 1)()
    unsupported = lib.fmi3GetFloat32(ctypes.c_void_p(fmu.component), vrs, 1, f32, 1)
    fmu.enterInitializationMode()
    fmu.exitInitializationMode()
    fatal = attempt(fmu.deserializeFMUState, b"not a state")
    after = attempt(fmu.doStep, 0.0, 1e-3)
    out["limits"] = {"unsupported": unsupported, "fatal": fatal, "after": after,
                     "terminate": attempt(fmu.terminate), "log": list(log)}
    fmu.freeInstance()
    out["pythonfmu"] = sys.modules["pythonfmu"].__file__  # imported by the slave: which copy
    out["resources"] = [str(Path(d) / "resources") for d in instance.dirs.values()]
    Path(dest).write_text(json.dumps(out))


if __name__ == "__main__":
    main(*sys.argv[1:])
