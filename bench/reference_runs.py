"""Reference runs: every shipped scenario on both engines, a Jacobi and an iterated run, to show
that a change keeps the numbers bit for bit (or how far it moves them).

    python bench/reference_runs.py run OUT [--fmu-dir DIR]   # the 24 runs, into OUT/<run>/
    python bench/reference_runs.py compare A B               # byte for byte; else how far apart

To compare two revisions, run the first in a checkout of the other (``git worktree add ../base
REV``, installed in a virtual environment of its own) and the second here, then compare the two
folders. The runs pin the numerical libraries to one thread (as the gain design does itself).
``compare`` checks results.csv and envelope.csv byte for byte and summary.json without its wall
times and paths; where results.csv differs it prints the largest difference of a column over
that column's range.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

IGNORED = {"wall_time_s", "source", "files"}  #: summary entries that differ from run to run
THREADS = {k: "1" for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")}


def runs() -> dict[str, list[str]]:
    """run name -> the arguments of ``flexrobot run`` after the scenario."""
    from flexrobot.cosim.scenario.load import shipped_scenarios

    out = {f"{name}-{engine}": [name, "--engine", engine] for name in shipped_scenarios()
           for engine in ("fmpy", "direct")}
    out["paper-jacobi-fmpy"] = ["paper-ilrci", "--set", "experiment.algorithm=jacobi"]
    out["paper-iter-direct"] = ["paper-ilrci", "--set", "experiment.iterations=3", "--set",
                                "experiment.stop_time=2", "--engine", "direct"]
    return out


def run(out: Path, fmu_dir: Path | None) -> int:
    failed = 0
    env = {**os.environ, **THREADS}
    for name, args in runs().items():
        cmd = [sys.executable, "-m", "flexrobot.cli", "run", *args, "--quiet", "--out", str(out / name)]
        if fmu_dir is not None:
            cmd += ["--fmu-dir", str(fmu_dir)]
        code = subprocess.run(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True).returncode
        print(f"{name:40s} exit {code}")
        failed += code not in (0, 1)  # 1: a run whose checks fail on purpose is still a result
    return 1 if failed else 0


def _summary(path: Path):
    def clean(o):
        if isinstance(o, dict):
            return {k: clean(v) for k, v in o.items() if k not in IGNORED}
        return [clean(v) for v in o] if isinstance(o, list) else o
    return clean(json.loads(path.read_text()))


def _spread(a: Path, b: Path) -> float:
    """The largest difference of a column of results.csv over that column's range."""
    x, y = (np.genfromtxt(p, delimiter=",", skip_header=1) for p in (a, b))
    if x.shape != y.shape:
        return float("inf")
    span = np.nanmax(x, axis=0) - np.nanmin(x, axis=0)
    return float(np.nanmax(np.abs(x - y) / np.where(span > 0, span, 1.0)))


def compare(a: Path, b: Path) -> int:
    differences = 0
    for run_a in sorted(p for p in a.iterdir() if p.is_dir()):
        run_b = b / run_a.name
        if not (run_b / "results.csv").is_file():
            print(f"{run_a.name:40s} missing in {b}")
            differences += 1
            continue
        files = [f for f in ("results.csv", "envelope.csv") if (run_a / f).is_file()]
        same = all((run_a / f).read_bytes() == (run_b / f).read_bytes() for f in files)
        summary = _summary(run_a / "summary.json") == _summary(run_b / "summary.json")
        detail = "" if same else f" (largest difference {_spread(run_a / 'results.csv', run_b / 'results.csv'):.2e} of a column's range)"
        print(f"{run_a.name:40s} {'same' if same else 'DIFFERENT'}{detail}, summary {'same' if summary else 'DIFFERENT'}")
        differences += (not same) + (not summary)
    print(f"{differences} difference(s)")
    return 1 if differences else 0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="the reference runs into OUT")
    r.add_argument("out", type=Path)
    r.add_argument("--fmu-dir", type=Path)
    c = sub.add_parser("compare", help="two folders of reference runs")
    c.add_argument("a", type=Path)
    c.add_argument("b", type=Path)
    args = ap.parse_args()
    return run(args.out, args.fmu_dir) if args.command == "run" else compare(args.a, args.b)


if __name__ == "__main__":
    sys.exit(main())
