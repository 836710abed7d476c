"""The ``flexrobot`` command: git-like subcommands over library functions.

A user's mistake prints one ``error: ...`` line and exits with status 2; ``--debug`` shows the
traceback instead. ``check`` exits 1 when a check fails, ``run`` when the run or one of the
scenario's checks fails.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import version
from pathlib import Path


class UsageError(Exception):
    """A user's mistake: reported as one error line."""


def _build(args) -> int:
    from .build import BuildError, build_fmus

    try:
        built = build_fmus(args.out)
    except BuildError as exc:
        raise UsageError(str(exc)) from exc
    for mid, path in built.items():
        print(f"built {path}")
    return 0


def _check(args) -> int:
    from .check import check_fmu

    results = check_fmu(args.fmu)
    for r in results:
        print(r)
    failed = sum(not r.passed for r in results)
    print(f"{args.fmu}: {'all checks passed' if not failed else f'{failed} check(s) failed'}")
    return 1 if failed else 0


def _overrides(args) -> dict:
    overrides = {}
    for item in args.set or []:
        key, eq, value = item.partition("=")
        if not eq:
            raise UsageError(f"--set {item!r}: expected KEY=VALUE, e.g. slow.Qs_ddelta=300")
        overrides[key] = _parse_value(value)
    return overrides


def _export(args) -> int:
    import warnings

    from .build import BuildError
    from .scenario import ScenarioError
    from .ssp import export_ssp

    if args.ssp.suffix.lower() != ".ssp":
        raise UsageError(f"--ssp {args.ssp}: the file name must end in .ssp")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # printed below, one line each
            found = export_ssp(args.scenario, args.ssp, overrides=_overrides(args), fmu_dir=args.fmu_dir)
    except (ScenarioError, BuildError) as exc:
        raise UsageError(str(exc)) from exc
    for w in found:
        print(f"warning: {w}", file=sys.stderr)
    print(f"wrote {args.ssp}")
    return 0


def _run(args) -> int:
    from .run import run_scenario
    from .scenario import ScenarioError, load_scenario

    overrides = _overrides(args)
    try:
        if args.explain:
            return _explain(load_scenario(args.scenario, overrides), args)
        name = load_scenario(args.scenario, overrides).name
        out = args.out or Path("results") / name
        summary = run_scenario(args.scenario, overrides, out_dir=out, engine=args.engine,
                               fmu_dir=args.fmu_dir, progress=not args.quiet and sys.stderr.isatty())
    except ScenarioError as exc:
        raise UsageError(str(exc)) from exc
    status = "completed" if summary["completed"] else f"stopped: {summary['stop_reason']}"
    print(f"{summary['scenario']}: {status} (t = {summary['t_end']:g} s, {summary['steps']} steps, "
          f"{summary['wall_time_s']:.2f} s wall, engine {summary['engine']})")
    m = summary["metrics"]
    if "final_error" in m:
        print("  final error [base, joint 1, joint 2]: " + ", ".join(f"{e:.3g}" for e in m["final_error"]) + " rad")
    for c in summary["checks"]:
        print(f"  {'PASS' if c['passed'] else 'FAIL'}  {c['name']}: {c['detail']}")
    print(f"  results in {out}/")
    return 0 if summary["passed"] else 1


def _explain(scenario, args) -> int:
    from .run import _components
    from .engine import coupling_report

    comps = _components(scenario, args.engine, args.fmu_dir)
    report = coupling_report(comps, scenario.connections, scenario.algorithm)
    print(f"{scenario.name}: {report['algorithm']}, evaluation order: {' -> '.join(report['order'])}")
    for row in report["connections"]:
        print(f"  {row['connection']}: delay {row['delay_steps']} step(s)")
    return 0


def _parse_value(text: str):
    low = text.strip().lower()
    if low in ("true", "false"):
        return low == "true"
    for conv in (int, float):
        try:
            return conv(text)
        except ValueError:
            pass
    return text


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexrobot",
        description="Fully flexible space robot: plant, ILRCI controllers, FMUs and co-simulation.")
    parser.add_argument("--version", action="version", version=f"flexrobot {version('flexrobot')}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    p = sub.add_parser("build", help="build the three FMUs")
    p.add_argument("--out", type=Path, default=Path("build/fmus"), help="output folder (default build/fmus)")
    p.set_defaults(func=_build)
    p = sub.add_parser("check", help="check one FMU on its own")
    p.add_argument("fmu", type=Path, help="an FMI 2.0 Co-Simulation FMU file")
    p.set_defaults(func=_check)
    p = sub.add_parser("run", help="run a scenario file")
    p.add_argument("scenario", type=Path, help="a scenario file (TOML) or an SSP 1.0 package (.ssp)")
    p.add_argument("--out", type=Path, help="results folder (default results/<scenario name>)")
    p.add_argument("--engine", choices=("fmpy", "direct"), default="fmpy",
                   help="fmpy: the FMUs (default); direct: the same units in-process")
    p.add_argument("--fmu-dir", type=Path, default=None, help="where the built-in FMUs are built (default build/fmus)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a parameter or key, e.g. slow.Qs_ddelta=300 or experiment.stop_time=5")
    p.add_argument("--explain", action="store_true", help="print the evaluation order and each connection's delay, and stop")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_run)
    p = sub.add_parser("export", help="write a scenario as an SSP 1.0 package for other tools")
    p.add_argument("scenario", type=Path, help="a scenario file (TOML) or an SSP 1.0 package (.ssp)")
    p.add_argument("--ssp", type=Path, required=True, metavar="OUT.ssp", help="the SSP package to write")
    p.add_argument("--fmu-dir", type=Path, default=None, help="where the built-in FMUs are built (default build/fmus)")
    p.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a parameter or key before exporting, e.g. experiment.stop_time=5")
    p.set_defaults(func=_export)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        return args.func(args)
    except (UsageError, OSError, ValueError) as exc:
        if args.debug:
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("error: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
