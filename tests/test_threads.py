"""The same bits whatever the thread settings of the process (docs/results.md, "The same
numbers in every process"): the controllers' design runs with BLAS / LAPACK on one thread.

With more threads, OpenBLAS rounds scipy's Riccati solution differently: the virtual force gain
K_s came out one ulp apart, so a Dask worker (one thread) and the main process (one per core)
disagreed in the last digit. The tests set the thread counts themselves, so that they see it on
any machine whatever its environment (a CI with OMP_NUM_THREADS=1 or one core did not).
"""

import os
import re
import subprocess
import sys

import numpy as np
import pytest
from threadpoolctl import threadpool_limits

from flexrobot.controllers import FastController, FastParams, SlowController, SlowParams
from flexrobot.robot import run_scenario

THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")
H = 1e-3
DESIGNS = {  # every path of the design: continuous LQR (eqs. 78, 86), discrete LQR, the predictors
    "paper": {},
    "designed for 10 ms": {"design_step": 0.01},
    "told a delay of 2 steps": {"input_delay": 2},
}


def _design(overrides) -> dict:
    """Every constant the two controllers compute before their compiled steps run."""
    slow, fast = SlowController(SlowParams(**overrides)), FastController(FastParams(**overrides))
    slow._discretize(H)
    out = {"K_s": slow.K_s, "gains": slow.gains, "Ad": slow._Ad, "Bd": slow._Bd, "K_f": fast.K_f}
    for name, ctl in (("slow", slow), ("fast", fast)):
        if ctl.predictor is not None:
            ctl.predictor._build(H)
            out[f"{name} Phi_d"], out[f"{name} G"] = ctl.predictor.Phi_d, ctl.predictor.G
    return out


@pytest.mark.parametrize("overrides", DESIGNS.values(), ids=DESIGNS.keys())
def test_design_is_the_same_bits_with_any_number_of_blas_threads(overrides):
    with threadpool_limits(1):
        reference = _design(overrides)
    for threads in (2, 4):  # forced, even on one core (without the pin, K_s differs with 2)
        with threadpool_limits(threads):
            got = _design(overrides)
        assert got.keys() == reference.keys()
        for name, value in reference.items():
            assert np.array_equal(got[name], value), (threads, name, np.abs(got[name] - value).max())


RUNS = {  # every design path again, and the steps (the predictors' products among them) with it
    "paper-ilrci": {},
    "ours-10ms": {},
    "paper-ilrci under Jacobi": {"experiment.algorithm": "jacobi"},
}


@pytest.mark.parametrize("name", RUNS, ids=RUNS.keys())
def test_a_direct_run_is_the_same_bytes_with_any_number_of_blas_threads(name, tmp_path):
    overrides = {"experiment.stop_time": 0.2, **RUNS[name]}
    written = {}
    for threads in (1, 4):
        with threadpool_limits(threads):
            run_scenario(name.split()[0], overrides, out_dir=tmp_path / str(threads), engine="direct", plots=False)
        written[threads] = (tmp_path / str(threads) / "results.csv").read_bytes()
    assert written[4] == written[1]


RUN = """import sys
from flexrobot.robot import run_scenario
out, fmu_dir = sys.argv[1:]
for engine in ("fmpy", "direct"):
    run_scenario("paper-ilrci", {"experiment.stop_time": 0.2}, out_dir=f"{out}/{engine}",
                 engine=engine, fmu_dir=fmu_dir, plots=False)
"""


def _masked_summary(path) -> bytes:
    """summary.json with the value of its one legitimately varying entry, the run's wall time,
    replaced: every other byte must be the same."""
    text, n = re.subn(r'("wall_time_s": )[^,\n]+', r"\1<masked>", path.read_text())
    assert n == 1, path
    return text.encode()


@pytest.mark.slow
def test_a_run_writes_the_same_bytes_with_the_thread_variables_unset_1_and_2(fmu_dir, tmp_path):
    """paper-ilrci through the FMUs (fmpy, the FMUs in this process) and on the direct engine, in
    fresh processes with OMP_NUM_THREADS, OPENBLAS_NUM_THREADS and MKL_NUM_THREADS unset, 1 and 2."""
    clean = {k: v for k, v in os.environ.items() if k not in THREAD_VARIABLES}
    settings = {"unset": clean, **{n: {**clean, **dict.fromkeys(THREAD_VARIABLES, n)} for n in ("1", "2")}}
    procs = {name: subprocess.Popen([sys.executable, "-c", RUN, str(tmp_path / name), str(fmu_dir)], env=env,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for name, env in settings.items()}
    for name, proc in procs.items():
        out = proc.communicate(timeout=600)[0]
        assert proc.returncode == 0, f"{name}:\n{out[-3000:]}"
    for engine in ("fmpy", "direct"):
        ref = tmp_path / "unset" / engine
        assert (ref / "results.csv").stat().st_size > 1000
        for name in ("1", "2"):
            got = tmp_path / name / engine
            assert (got / "results.csv").read_bytes() == (ref / "results.csv").read_bytes(), (engine, name)
            assert _masked_summary(got / "summary.json") == _masked_summary(ref / "summary.json"), (engine, name)
