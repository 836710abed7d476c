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
