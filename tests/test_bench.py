"""The benchmark scripts run (quickly): they must not rot. No timing is asserted."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.slow  # the benchmark scripts in fresh processes
BENCH = Path(__file__).resolve().parent.parent / "bench"


@pytest.mark.parametrize("script,expected", [
    ("bench_plant.py", ["1. right-hand side", "2. one 1 ms macro step", "3. the 0.05 s horizon",
                        "rk6, one step per 1 ms (default)", "dopri5", "rk4"]),
    ("integrators.py --closed-loop", ["rk6, 1 per 1 ms", "vern7, 1 per 1 ms", "dop853, 1 per 1 ms",
                                      "dopri5, rtol 1e-09", "rk6 - dopri5: final error by at most"]),
    ("bench_cosim.py", ["1. the paper scenario", "the three FMUs add", "2. where a macro step goes",
                        "plant step", "slow gather", "recording", "3. the master's own overhead",
                        "4. libcosim and our master", "libcosim", "x faster"]),
    ("bench_fmi3.py", ["1. the paper scenario", "FMI 2.0 FMUs", "FMI 3.0 FMUs", "with the loader",
                       "pythonfmu3 alone", "3. Model Exchange", "CVode rtol 1e-12", "4. 1 fresh processes",
                       "ended abnormally", "5. ecos' command-line host"]),
])
def test_bench_script_runs_quick(script, expected):
    name, *options = script.split()
    proc = subprocess.run([sys.executable, str(BENCH / name), "--quick", *options], capture_output=True,
                          text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    for text in expected:
        assert text in proc.stdout


def test_reference_runs_compare_tells_same_from_different(tmp_path):
    """bench/reference_runs.py compare: byte for byte, summaries without wall times and paths."""
    def write(root, value, wall):
        run = root / "paper-ilrci-direct"
        run.mkdir(parents=True)
        (run / "results.csv").write_text(f"time,plant.q_0\n0,0\n0.01,{value!r}\n")
        (run / "summary.json").write_text(json.dumps({"completed": True, "wall_time_s": wall}))

    write(tmp_path / "a", 0.5, 1.0)
    write(tmp_path / "b", 0.5, 2.0)
    write(tmp_path / "c", 0.5 + 1e-12, 1.0)
    script = str(BENCH / "reference_runs.py")
    same = subprocess.run([sys.executable, script, "compare", str(tmp_path / "a"), str(tmp_path / "b")],
                          capture_output=True, text=True)
    other = subprocess.run([sys.executable, script, "compare", str(tmp_path / "a"), str(tmp_path / "c")],
                           capture_output=True, text=True)
    assert same.returncode == 0 and "0 difference(s)" in same.stdout, same.stdout + same.stderr
    assert other.returncode == 1 and "DIFFERENT (largest difference 2.00e-12" in other.stdout, other.stdout
