"""The ``flexrobot`` command: git-like subcommands over library functions.

A user's mistake prints one ``error: ...`` line and exits with status 2; ``--debug`` shows the
traceback instead.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import version


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexrobot",
        description="Fully flexible space robot: plant, ILRCI controllers, FMUs and co-simulation.")
    parser.add_argument("--version", action="version", version=f"flexrobot {version('flexrobot')}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of errors")
    parser.add_subparsers(dest="command", metavar="COMMAND")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
