"""The ``flexrobot`` command: git-like subcommands, each over one library function.

Exit codes, everywhere: 0 done (and the checks passed), 1 a check failed or a run stopped (or an
internal error: a short line, the traceback with ``--debug``), 2 the user's mistake: one
``error:`` line per problem, naming the file, the key and the reason.
"""

from __future__ import annotations

import argparse
import atexit
import gc
import re
import shutil
import sys
import textwrap
import warnings
from importlib.metadata import version
from pathlib import Path

from ..contract import FlexrobotError, FlexrobotWarning, UsageError, UserError

#: what each subcommand's exit status means: 0, then 1; 2 is always a mistake in the input
EXIT_CODES = {
    "build": ("the FMUs were built", "the build failed"),
    "check": ("every check passed", "a check failed"),
    "run": ("the run completed and the scenario's checks passed",
            "a check failed, the run stopped, or a result file could not be written"),
    "animate": ("the animation was written", "it could not be drawn"),
    "sweep": ("every run was made and the sweep's checks passed", "a sweep check failed"),
    "scenarios": ("listed", "-"),
    "export": ("the SSP was written", "it could not be written"),
}


def _exit_codes(command: str | None) -> str:
    done, failed = EXIT_CODES.get(command, ("done", "a failure"))
    one = f"; 1 {failed}" if failed != "-" else ""
    return (f"exit codes: 0 {done}{one}, or an internal error (--debug shows its traceback); 2 a mistake in "
            f"the input (one 'error:' line per problem, naming the file, the key and the reason)")


def _overrides(args) -> dict:
    overrides = {}
    for item in getattr(args, "set", None) or []:
        key, eq, value = item.partition("=")
        if not eq or not key:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE, e.g. slow.Qs_ddelta=300")
        overrides[key.strip()] = parse_value(value)
    return overrides


def parse_value(text: str):
    """A --set value as TOML reads it (true, 3, 1e-3, "text", [1, 2]); else the text itself."""
    from ..cosim.scenario.load import tomllib

    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text


def _tell(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


def _build(args) -> int:
    from ..cosim.build import build_fmus

    for path in build_fmus(args.out, notify=_tell, fmi=args.fmi).values():
        print(f"built {path}")
    return 0


def _check(args) -> int:
    from ..robot.physics import check_fmu

    results = check_fmu(args.fmu)
    for r in results:
        print(r)
    failed = sum(not r.passed for r in results)
    print(f"{args.fmu}: {'all checks passed' if not failed else f'{failed} check(s) failed'}")
    return 1 if failed else 0


def _export(args) -> int:
    from ..robot.scenario import export_ssp

    if args.ssp.suffix.lower() != ".ssp":
        raise UsageError(f"--ssp {args.ssp}: the file name must end in .ssp")
    export_ssp(args.scenario, args.ssp, overrides=_overrides(args), fmu_dir=args.fmu_dir,
               as_written=args.as_written, notify=_tell)
    print(f"wrote {args.ssp}")
    return 0


def _scenarios(args) -> int:
    from ..cosim.scenario import read_toml, shipped_scenarios

    width = max(60, shutil.get_terminal_size((100, 24)).columns)
    for name, path in shipped_scenarios().items():
        text = first_sentence(read_toml(path).get("description", ""))
        print(textwrap.fill(text, width, initial_indent=f"{name:28s} ", subsequent_indent=" " * 29,
                            break_on_hyphens=False, break_long_words=False))
    return 0


def first_sentence(text: str) -> str:
    """A description's first sentence, whole: up to a '.', '!' or '?' followed by a capital letter
    or the end ('eq. 13' does not end one)."""
    text = " ".join(text.split())
    end = re.search(r"[.!?](?=\s+[A-Z(\[]|$)", text)
    return text[:end.end()] if end else text


def _run(args) -> int:
    from ..cosim.results import default_results_dir
    from ..robot.run import run_scenario
    from ..robot.scenario import load_scenario

    overrides = _overrides(args)
    scenario = load_scenario(args.scenario, overrides)
    if args.explain:
        return _explain(scenario, args)
    out = args.out or default_results_dir(scenario, args.engine)
    summary = run_scenario(scenario, out_dir=out, engine=args.engine,
                           fmu_dir=args.fmu_dir, checks=not args.no_checks,
                           progress=not args.quiet and sys.stderr.isatty(), notify=_tell,
                           animation=True if args.animate else None)
    status = "completed" if summary["completed"] else f"stopped: {summary['stop_reason']}"
    print(f"{summary['scenario']}: {status} (t = {summary['t_end']:g} s, {summary['steps']} steps, "
          f"{summary['wall_time_s']:.2f} s wall, engine {summary['engine']})")
    m = summary["metrics"]
    if "final_error" in m:
        print("  final error [base, joint 1, joint 2]: " + ", ".join(f"{e:.3g}" for e in m["final_error"]) + " rad")
    for c in summary["checks"]:
        print(f"  {c['status'].upper():7s} {c['name']}: {c['detail']}")
    if "error" in (summary.get("animation") or {}):
        print(f"warning: no animation: {summary['animation']['error']}", file=sys.stderr)
    print(f"  results in {out}/ (report.html)")
    for problem in summary.get("write_errors", []):
        print(f"error: {out}: could not write {problem}", file=sys.stderr)
    return 0 if summary["passed"] and not summary.get("write_errors") else 1


def _animate(args) -> int:
    from ..robot.animation import animate_results

    anim = animate_results(args.results_dir, args.out, scale=args.scale, joint_scale=args.joint_scale,
                           fps=args.fps, speed=args.speed)
    print(f"wrote {anim.path} ({anim.describe()})")
    return 0


def _sweep(args) -> int:
    from ..sweeps import run_sweep

    # At exit, after the other handlers (registered later, they run first): frozen, the objects of
    # Dask, bokeh, pandas and matplotlib are freed without a last collection over them, and the
    # prompt is back half a second sooner. Every file is closed by then.
    atexit.register(gc.freeze)
    table = run_sweep(args.sweep, scheduler=args.scheduler, workers=args.workers, engine=args.engine,
                      out_dir=args.out, resume=args.resume, fmu_dir=args.fmu_dir,
                      progress=not args.quiet and sys.stderr.isatty(), log=print)
    info = table.attrs
    c = info["counts"]
    print(f"{info['name']}: {c['rows']} of {info['runs']} runs: {c['completed']} completed and {c['stopped']} "
          f"stopped before their stop time; {c['passed']} passed their scenario's checks "
          f"({info['wall_time_s']:.1f} s wall)")
    print("  outcomes: " + ", ".join(f"{k} {v}" for k, v in c["outcomes"].items())
          + " (failed: the run left no result)")
    for r in info["checks"]:
        print(f"  {r['status'].upper():7s} {r['name']}: {r['detail']}")
    print(f"  results in {info['out']}/")
    return 0 if info["passed"] else 1


def _explain(scenario, args) -> int:
    from ..cosim.components import make_components
    from ..cosim.master import coupling_report, make_algorithm

    comps = make_components(scenario, args.engine, args.fmu_dir)
    algorithm = make_algorithm(scenario.algorithm, scenario.iterations, scenario.tolerance)
    report = coupling_report(comps, scenario.connections, algorithm, scenario.order)
    print(f"{scenario.name}: {report['algorithm']}, evaluation order: {' -> '.join(report['order'])}")
    for row in report["connections"]:
        note = " (breaks an algebraic loop)" if row.get("breaks_loop") else ""
        print(f"  {row['connection']}: delay {row['delay_steps']} step(s){note}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    from ..cosim.components import ENGINES

    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the traceback of an error")
    parser = argparse.ArgumentParser(
        prog="flexrobot", parents=[common], epilog=_exit_codes(None),
        description="Fully flexible space robot: plant, ILRCI controllers, FMUs and co-simulation.")
    parser.add_argument("--version", action="version", version=f"flexrobot {version('flexrobot')}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    def command(name, func, help_):
        p = sub.add_parser(name, parents=[common], help=help_, description=help_, epilog=_exit_codes(name))
        p.set_defaults(func=func)
        return p

    def overrides(p, what="override a parameter or key, e.g. slow.Qs_ddelta=300 or experiment.stop_time=5"):
        p.add_argument("--set", action="append", metavar="KEY=VALUE", help=what)

    p = command("build", _build, "build an FMU of every registered unit (the plant and the two controllers)")
    p.add_argument("--out", type=Path, help="output folder (default build/fmus, with --fmi 3 build/fmus3)")
    p.add_argument("--fmi", choices=("2", "3"), default="2",
                   help="FMI version: 2 (2.0 Co-Simulation, default) or 3 (3.0 Co-Simulation, and "
                        "Model Exchange for the plant)")
    p = command("check", _check, "check one FMU on its own")
    p.add_argument("fmu", type=Path, help="an FMI 2.0 or 3.0 Co-Simulation FMU file")
    p = command("run", _run, "run a scenario")
    p.add_argument("scenario", help="a scenario file (TOML), an SSP 1.0 package (.ssp), or the name "
                                    "of a shipped scenario (flexrobot scenarios lists them)")
    p.add_argument("--out", type=Path, help="results folder (default results/<name>[--<overrides>][--<engine>])")
    p.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                   help="fmpy: the FMUs (default); direct: the same units in-process")
    p.add_argument("--fmu-dir", type=Path, default=None, help="where the built-in FMUs are built (default build/fmus)")
    overrides(p)
    p.add_argument("--explain", action="store_true", help="print the evaluation order and each connection's delay, and stop")
    p.add_argument("--no-checks", action="store_true", help="do not evaluate the scenario's [[checks]]")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--animate", action="store_true",
                   help="also write animation.gif (as output.animation = true in the scenario)")
    _animate_arguments(command("animate", _animate, "draw the robot moving, from a run's results folder"))
    p = command("sweep", _sweep, "run many runs of a scenario (a sweep or Monte Carlo study) on Dask")
    p.add_argument("sweep", help="a sweep file (TOML), or the name of a shipped sweep (scenarios/sweeps/)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (tcp://HOST:PORT, or its "
                                                          "scheduler file); default: a local cluster")
    p.add_argument("--workers", type=int, metavar="N", help="local cluster: N worker processes (default: one per "
                                                            "core); with --scheduler: wait for N workers")
    p.add_argument("--engine", choices=ENGINES, default=ENGINES[0],
                   help="fmpy: the FMUs (default); direct: the same units in-process")
    p.add_argument("--out", type=Path, help="results folder (default results/sweeps/<name>)")
    p.add_argument("--resume", action="store_true", help="run only the runs that runs.csv in --out lacks")
    p.add_argument("--fmu-dir", type=Path, default=None, help="where the built-in FMUs are built (default build/fmus)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    command("scenarios", _scenarios, "list the shipped scenarios")
    p = command("export", _export, "write a scenario as an SSP 1.0 package for other tools")
    p.add_argument("scenario", help="a scenario file (TOML), an SSP 1.0 package (.ssp), or a shipped scenario's name")
    p.add_argument("--ssp", type=Path, required=True, metavar="OUT.ssp", help="the SSP package to write")
    p.add_argument("--fmu-dir", type=Path, default=None, help="where the built-in FMUs are built (default build/fmus)")
    overrides(p, "override a parameter or key before exporting, e.g. experiment.stop_time=5")
    p.add_argument("--as-written", action="store_true",
                   help="export the scenario unchanged, not prepared for the Jacobi masters of libcosim and ecos")
    return parser


def _warning_line(show):
    """warnings.showwarning that prints flexrobot's warnings as one ``warning:`` line each."""
    def line(message, category, filename, lineno, file=None, text=None):
        if issubclass(category, FlexrobotWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, text)
    return line


def _animate_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("results_dir", type=Path, metavar="RESULTS_DIR",
                   help="a results folder (results.csv, summary.json)")
    p.add_argument("--out", type=Path, metavar="FILE.gif|.mp4",
                   help="the animation to write (default RESULTS_DIR/animation.gif; .mp4 needs imageio-ffmpeg)")
    p.add_argument("--scale", type=float, metavar="K",
                   help="magnification of the link deflection (default: the largest deflection drawn as 5%% "
                        "of the shorter link, rounded down to 1, 2 or 5 x 10^n)")
    p.add_argument("--joint-scale", type=float, metavar="K",
                   help="magnification of the joint deformation sigma (default: the largest drawn as 15 degrees, "
                        "rounded down likewise)")
    p.add_argument("--fps", type=float, default=20.0, help="frames per second of the animation (default 20, at most 50 for GIF)")
    p.add_argument("--speed", type=float, default=1.0, metavar="X",
                   help="simulated seconds per second of animation (default 1)")


def _report(exc: BaseException, debug: bool) -> int:
    """The error lines and exit status of an exception that ended a command."""
    if isinstance(exc, UserError):
        problems = getattr(exc, "problems", None)
        source = getattr(exc, "source", None)
        lines = [f"{source}: {p}" for p in problems] if problems and source else [str(exc)]
        for line in lines:
            print(f"error: {line}", file=sys.stderr)
        return 2
    kind = "error" if isinstance(exc, FlexrobotError) else f"internal error ({type(exc).__name__})"
    print(f"{kind}: {exc}" + ("" if debug else " (--debug shows the traceback)"), file=sys.stderr)
    return 1


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    debug = getattr(args, "debug", False)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("always", FlexrobotWarning)
            warnings.showwarning = _warning_line(warnings.showwarning)
            return args.func(args)
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # noqa: BLE001 - every failure becomes a line and an exit status
        if debug and not isinstance(exc, UserError):
            raise
        if debug:
            import traceback

            traceback.print_exc()
        return _report(exc, debug)


if __name__ == "__main__":
    sys.exit(main())
