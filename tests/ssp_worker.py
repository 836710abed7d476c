"""Runs an SSP package in another co-simulation tool, in a fresh process, for the tests.

    python tests/ssp_worker.py TOOL SSP OUT.json STEP_SIZE N_STEPS INSTANCE.VARIABLE...

TOOL is ``libcosim`` (libcosimpy, CosimExecution.from_ssp_file) or ``ecos`` (ecospy,
EcosSimulation(ssp_path=...)). The process imports no flexrobot code: the FMUs run the copy they
bundle, as in any other host. It steps one communication step at a time and writes the given
variables after every step, plus (ecos) after initialization, as JSON:
``{"times": [...], "rows": [[...], ...], "initial": [...] or null}``. A negative N_STEPS steps
-N_STEPS steps in one call and writes the variables at the end only (``libcosim`` only).
"""

import json
import sys
from pathlib import Path


def run_libcosim(ssp, h, n, names):
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    ex = CosimExecution.from_ssp_file(ssp_path=str(ssp))  # step size: the SSP's baseStepSize
    obs = CosimObserver.create_last_value()
    ex.add_observer(obs)
    refs = {}
    for name in names:
        inst, var = name.split(".", 1)
        idx = ex.slave_index_from_instance_name(inst)
        by_name = {v.name.decode() if isinstance(v.name, bytes) else v.name: v.reference
                   for v in ex.slave_variables(idx)}
        refs[name] = (idx, by_name[var])
    times, rows = [], []
    if n < 0:  # all steps in one call: the end only
        if not ex.step(-n):
            raise RuntimeError("libcosim: a step failed")
        n = 0
        times.append(ex.status().current_time * 1e-9)
        rows.append([obs.last_real_values(idx, [ref])[0] for idx, ref in refs.values()])
    for k in range(1, n + 1):
        if not ex.step(1):
            raise RuntimeError(f"libcosim: step {k} failed")
        times.append(ex.status().current_time * 1e-9)
        rows.append([obs.last_real_values(idx, [ref])[0] for idx, ref in refs.values()])
    return {"times": times, "rows": rows, "initial": None}


def run_ecos(ssp, h, n, names):
    from ecospy import EcosSimulation

    sim = EcosSimulation(step_size=h, ssp_path=str(ssp))
    sim.init(parameter_set="default")  # ecos applies a parameter set only when named
    ids = [n_.replace(".", "::", 1) for n_ in names]
    initial = [sim.get_real(i) for i in ids]
    times, rows = [], []
    for _ in range(n):
        sim.step(1)
        times.append(sim.get_time())
        rows.append([sim.get_real(i) for i in ids])
    sim.terminate()
    sim.free()
    return {"times": times, "rows": rows, "initial": initial}


if __name__ == "__main__":
    tool, ssp, dest, h, n, *names = sys.argv[1:]
    result = {"libcosim": run_libcosim, "ecos": run_ecos}[tool](Path(ssp), float(h), int(n), names)
    Path(dest).write_text(json.dumps(result))
