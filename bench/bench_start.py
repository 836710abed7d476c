"""How long our FMUs take to start in a fresh host process, and `flexrobot check` on each.

    python bench/bench_start.py [--fmu-dir DIR] [--repeat N]

Each start is a new ``python -c "import fmpy; fmpy.simulate_fmu(X.fmu, stop_time=0.05)"``
process on a copy of the FMU in a new folder, as a host that unpacks it afresh (wall time, and
the process's CPU time, which a busy machine inflates less):

- imports: a process that only imports fmpy, numpy, scipy.linalg and numba (the floor);
- first start, nothing compiled: a new, empty per-user cache (``FLEXROBOT_CACHE_DIR``) and the
  FMU without the kernels it ships, as on a machine that cannot use them (another CPU, numba or
  Python version): each kernel the FMU runs is compiled (how many: numba's cache log);
- first start, shipped kernels: a new, empty cache and the FMU as built, as on a new machine of
  the kind the FMUs were built on;
- later start: the cache of that first start, a new copy of the FMU (best of N);
- check: ``flexrobot check X.fmu`` after a first one (best of N).

The FMUs are built first into a temporary folder unless --fmu-dir names built ones.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
import zipfile
from pathlib import Path

MIDS = ("FlexibleSpaceRobot", "SlowRLC", "FastLQR")
IMPORTS = "import fmpy, numpy, scipy.linalg, numba"


def timed(cmd, env) -> tuple[float, float, str]:
    """(wall s, CPU s, output) of one process, which must succeed."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode != 0:
        raise SystemExit(f"{' '.join(map(str, cmd))} failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc.stdout + proc.stderr


def start(fmu: Path, work: Path, cache: Path, count=False) -> tuple[float, float, int]:
    """A fresh process simulating a new copy of fmu for 0.05 s with the per-user cache in
    ``cache``: (wall s, CPU s, kernels compiled, when count, from numba's cache log)."""
    copy = Path(shutil.copy(fmu, tempfile.mkdtemp(dir=work)))
    env = {**os.environ, "FLEXROBOT_CACHE_DIR": str(cache), **({"NUMBA_DEBUG_CACHE": "1"} if count else {})}
    wall, cpu, out = timed([sys.executable, "-c", f"import fmpy; fmpy.simulate_fmu({str(copy)!r}, stop_time=0.05)"], env)
    return wall, cpu, out.count("[cache] data saved to")


def without_kernels(fmu: Path, dest: Path) -> Path:
    """A copy of fmu without the kernels it ships (resources/flexrobot-kernels)."""
    with zipfile.ZipFile(fmu) as z, zipfile.ZipFile(dest, "w", zipfile.ZIP_DEFLATED) as out:
        for info in z.infolist():
            if not info.filename.startswith("resources/flexrobot-kernels/"):
                out.writestr(info, z.read(info))
    return dest


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--fmu-dir", type=Path, help="built FMUs (default: build them into a temporary folder)")
    parser.add_argument("--repeat", type=int, default=3, help="best of N for the later starts and the checks")
    args = parser.parse_args(argv)
    n = args.repeat
    with tempfile.TemporaryDirectory(prefix="bench_start_") as tmp:
        work = Path(tmp)
        fmu_dir = args.fmu_dir
        if fmu_dir is None:
            fmu_dir = work / "fmus"
            timed([sys.executable, "-m", "flexrobot.cli", "build", "--out", str(fmu_dir)], dict(os.environ))
        floor = min(timed([sys.executable, "-c", IMPORTS], dict(os.environ))[:2] for _ in range(n))
        print(f"imports ({IMPORTS}): {floor[0]:.2f} s ({floor[1]:.2f} s CPU)\n")
        print(f"{'':<19} {'first start,':>33} {'first start,':>19} {'later start':>19} {'check':>19}")
        print(f"{'':<19} {'nothing compiled':>33} {'shipped kernels':>19}")
        for mid in MIDS:
            fmu = fmu_dir / f"{mid}.fmu"
            cold = start(without_kernels(fmu, work / f"{mid}-stripped.fmu"), work, work / f"cold-{mid}", count=True)
            cache = work / f"shipped-{mid}"
            shipped = start(fmu, work, cache)
            later = min(start(fmu, work, cache)[:2] for _ in range(n))
            check = [sys.executable, "-m", "flexrobot.cli", "check", str(fmu)]
            env = {**os.environ, "FLEXROBOT_CACHE_DIR": str(cache)}
            timed(check, env)
            checked = min(timed(check, env)[:2] for _ in range(n))
            print(f"{mid:<19} {cold[0]:6.1f} s ({cold[1]:4.1f} s CPU, {cold[2]:2d} compiled) "
                  + " ".join(f"{w:6.2f} s ({c:4.2f} CPU)" for w, c in (shipped[:2], later, checked)))
    print(f"\nwall time (CPU time); the imports, later starts and checks: best of {n}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
