"""Stress: FMU lifecycles in fresh processes, in fmpy and in a native host; every process must
exit normally (run by hand; tests/test_native_host.py runs a bounded version).

    python bench/stress_lifecycles.py [--fmu-dir DIR] [--processes 25] [--lifecycles 20]

Each process runs its lifecycles (instantiate, set up, set inputs, initialize, 20 steps, read,
terminate, free) cycling through the three FMUs and four kinds: a normal run, a non-finite
input (the plant's first doStep returns fmi2Discard; a controller, which computes its outputs
from its inputs in initialization, ends it with fmi2Error), a parameter the FMU refuses
(fmi2ExitInitializationMode returns fmi2Error) and a wrong resource location (instantiation
returns NULL), then exits the way a host does (fmpy: the interpreter's normal exit; the C host
of tests/c_host.c, run with an empty environment: dlclose, return from main). Two more C-host
processes run with FLEXROBOT_PYTHON pointing nowhere (every instantiation returns NULL).
pythonfmu 0.7.0's write-after-free at exit made about one such exit in five abort
("corrupted double-linked list"); the loader of cosim/native removes it.

Prints, per host, the lifecycles, processes, abnormal exits (a signal, a non-zero status or no
final "done" line) and lifecycles with another outcome than expected; then the totals.
"""

import argparse
import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
C_HOST = ROOT / "tests" / "c_host.c"
STEPS = 20
# per FMU: a normal run's inputs (value reference=value), a non-finite input, an output to read,
# and a parameter it refuses
FMUS = {"FlexibleSpaceRobot": ("0=1.0", "1=nan", "5", ("k_b", -500.0)),
        "SlowRLC": ("0=1.9,1=0.7,2=0.5", "1=nan", "14", ("K0_1", -1.0)),
        "FastLQR": ("1=2.0,2=1.0", "1=inf", "23", ("Rf", -1.0))}
KINDS = ("ok", "discard", "refused", "bad-location")
REFUSED = "exitInitializationMode=3"  # fmi2Error: the FMU logged the reason


def expected(kind: str, mid: str) -> str:
    """The outcome of a lifecycle: a non-finite input is a Discard of the plant's first step, and
    a refused initialization of a controller (which computes its outputs from its inputs there)."""
    if kind == "discard":
        return "discard@0" if mid == "FlexibleSpaceRobot" else REFUSED
    return {"ok": "ok", "refused": REFUSED, "bad-location": "null"}[kind]


def _refused(mid: str) -> str:
    from flexrobot.contract import declaration

    name, value = FMUS[mid][3]
    return f"{[v.name for v in declaration(mid)].index(name)}={value}"


def compile_c_host(dest: Path) -> Path:
    """tests/c_host.c, compiled with gcc against fmpy's FMI 2.0 headers."""
    from flexrobot.cosim.native import fmi_headers

    subprocess.run(["gcc", "-O1", "-Wall", "-I", str(fmi_headers()), str(C_HOST), "-o", str(dest), "-ldl"],
                   check=True, capture_output=True, text=True)
    return dest


def extract_fmus(fmu_dir: Path, dest: Path) -> dict:
    """model identifier -> (unzipped folder, GUID); one folder for all processes (the FMUs' code
    and its compiled kernels come from the per-user copy wherever they are unzipped)."""
    from fmpy import extract, read_model_description

    return {mid: (Path(extract(str(fmu_dir / f"{mid}.fmu"), str(dest / mid))),
                  read_model_description(str(fmu_dir / f"{mid}.fmu")).guid) for mid in FMUS}


def plan(fmus: dict, n: int, offset: int) -> list[tuple[str, str]]:
    """n lifecycles as (expected outcome, plan line for tests/c_host.c); offset varies the order."""
    lines = []
    for i in range(offset, offset + n):
        mid = list(FMUS)[i % 3]
        kind = KINDS[(i // 3) % len(KINDS)]
        folder, guid = fmus[mid]
        uri = "file:///nonexistent/resources" if kind == "bad-location" else "-"
        sets, bad, gets, _ = FMUS[mid]
        sets = {"discard": bad, "refused": f"{sets},{_refused(mid)}"}.get(kind, sets)
        lines.append((expected(kind, mid), f"{mid} {folder} {guid} {uri} {STEPS} {sets} {gets}"))
    return lines


def fmpy_host() -> None:
    """The plan on stdin, run through fmpy's FMU2Slave; prints what tests/c_host.c prints."""
    from ctypes import byref

    from fmpy import fmi2
    from fmpy.fmi1 import FMICallException
    from fmpy.logging import addLoggerProxy

    def log(env, instance, status, category, message):
        print(f"log {instance.decode()} {status} {message.decode()}", flush=True)

    callbacks = fmi2.fmi2CallbackFunctions()
    callbacks.logger = fmi2.fmi2CallbackLoggerTYPE(log)
    callbacks.allocateMemory = fmi2.defaultCallbacks.allocateMemory
    callbacks.freeMemory = fmi2.defaultCallbacks.freeMemory
    addLoggerProxy(byref(callbacks))
    for line in sys.stdin:
        mid, folder, guid, uri, steps, sets, gets = line.split()
        fmu = fmi2.FMU2Slave(guid=guid, unzipDirectory=folder, modelIdentifier=mid, instanceName=mid)
        if uri != "-":
            c = fmu.fmi2Instantiate(mid.encode(), fmi2.fmi2CoSimulation, guid.encode(), uri.encode(),
                                    byref(callbacks), fmi2.fmi2False, fmi2.fmi2True)
            print(f"result {mid} {'null' if c is None else 'instance'}", flush=True)
            continue
        fmu.instantiate(callbacks=callbacks, loggingOn=True)
        if int(steps) < 0:
            fmu.freeInstance()
            print(f"result {mid} freed", flush=True)
            continue
        fmu.setupExperiment(startTime=0.0)
        pairs = [item.split("=") for item in sets.split(",")] if sets != "-" else []
        fmu.setReal([int(vr) for vr, _ in pairs], [float(v) for _, v in pairs])
        fmu.enterInitializationMode()
        try:
            fmu.exitInitializationMode()
        except FMICallException as exc:  # refused: FMI 2.0 allows only freeing it now
            print(f"result {mid} exitInitializationMode={exc.status}", flush=True)
            fmu.freeInstance()
            continue
        outcome = "ok"
        for k in range(int(steps)):
            try:
                fmu.doStep(k * 1e-3, 1e-3)
            except FMICallException as exc:
                outcome = f"discard@{k}" if exc.status == fmi2.fmi2Discard else f"doStep={exc.status}"
                break
        values = fmu.getReal([int(vr) for vr in gets.split(",")]) if gets != "-" else []
        print(f"result {mid} {outcome}", *(repr(v) for v in values), flush=True)
        fmu.terminate()
        fmu.freeInstance()
    print("done", flush=True)


def run_process(cmd, lines, env=None) -> tuple[bool, int]:
    """One host process over the plan lines: (exited normally, lifecycles with another outcome)."""
    proc = subprocess.run(cmd, input="".join(line + "\n" for _, line in lines), env=env,
                          capture_output=True, text=True, timeout=600)
    outcomes = re.findall(r"^result \S+ (\S+)", proc.stdout, re.M)
    wrong = sum(got != expected for (expected, _), got in zip(lines, outcomes)) + abs(len(lines) - len(outcomes))
    normal = proc.returncode == 0 and proc.stdout.rstrip().endswith("done")
    if not normal:
        print(f"  abnormal exit {proc.returncode}: {proc.stderr.strip()[-300:]}", file=sys.stderr)
    return normal, wrong


def stress(fmus: dict, host: Path, processes: int, lifecycles: int) -> dict:
    """host -> {"lifecycles", "processes", "abnormal", "wrong"}; fmus as extract_fmus gives
    them, host the compiled tests/c_host.c. The processes run one after the other."""
    hosts = {"fmpy": ([sys.executable, __file__, "--fmpy-host"], None, lifecycles, processes),
             "c_host": ([str(host)], {}, lifecycles, processes),
             "c_host, FLEXROBOT_PYTHON=/nonexistent": (
                 [str(host)], {"FLEXROBOT_PYTHON": "/nonexistent/bin/python3"}, 3, min(processes, 2))}
    counts = {}
    for name, (cmd, env, n, procs) in hosts.items():
        c = counts[name] = {"lifecycles": 0, "processes": procs, "abnormal": 0, "wrong": 0}
        for k in range(procs):
            lines = plan(fmus, n, k)
            if env and "FLEXROBOT_PYTHON" in env:  # no Python for any instantiation
                lines = [("null", line) for _, line in lines]
            normal, wrong = run_process(cmd, lines, env)
            c["lifecycles"] += len(lines)
            c["abnormal"] += not normal
            c["wrong"] += wrong
    return counts


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--fmu-dir", type=Path, help="the three FMUs (default: flexrobot build into a temporary folder)")
    parser.add_argument("--processes", type=int, default=25, help="processes per host")
    parser.add_argument("--lifecycles", type=int, default=20, help="lifecycles per process")
    parser.add_argument("--fmpy-host", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.fmpy_host:
        return fmpy_host()
    with tempfile.TemporaryDirectory(prefix="flexrobot_stress_") as tmp:
        fmu_dir = args.fmu_dir
        if fmu_dir is None:
            from flexrobot.cosim.build import build_fmus

            fmu_dir = Path(tmp) / "built"
            build_fmus(fmu_dir)
        fmus = extract_fmus(fmu_dir, Path(tmp) / "fmus")
        counts = stress(fmus, compile_c_host(Path(tmp) / "c_host"), args.processes, args.lifecycles)
    for name, c in counts.items():
        print(f"{name}: {c['lifecycles']} lifecycles in {c['processes']} processes, "
              f"{c['abnormal']} abnormal exits, {c['wrong']} unexpected outcomes")
    total = {key: sum(c[key] for c in counts.values()) for key in ("lifecycles", "processes", "abnormal", "wrong")}
    print(f"total: {total['lifecycles']} lifecycles in {total['processes']} processes, "
          f"{total['abnormal']} abnormal exits, {total['wrong']} unexpected outcomes")


if __name__ == "__main__":
    main()
