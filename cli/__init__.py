"""The ``flexrobot`` command (:mod:`.main`): git-like subcommands over the library functions."""

from .main import build_parser, main

__all__ = ["build_parser", "main"]
