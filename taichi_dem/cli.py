"""Command line: ``taichi-dem <command> ...``.  A thin layer over library calls.

Each command lives in the module that owns its work and registers itself through a
``register(subparsers)`` function that adds a parser whose ``func(args)`` does it.
Option values are checked while the line is parsed (the types of
:mod:`taichi_dem.arguments`), so a bad value stops a command before it starts.
Every refusal is one line on stderr and exit status 2: a bad option or value, a user
error (:class:`taichi_dem.errors.UserError`), a file that cannot be read or written.
``python -m taichi_dem`` is the same as ``taichi-dem``.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from .errors import Interrupted, UserError, describe_os_error

# Modules that register sub-commands, in the order they appear in --help.
COMMAND_MODULES = [
    "taichi_dem.commands.run",
    "taichi_dem.commands.cases",
    "taichi_dem.analysis.commands",
    "taichi_dem.render.commands",
    "taichi_dem.commands.export_liggghts",
    "taichi_dem.commands.reproduce",
    "taichi_dem.commands.sweep",
    "taichi_dem.commands.bench",
    "taichi_dem.commands.warm_cache",
]


class Parser(argparse.ArgumentParser):
    """An argument parser whose refusals are one line: the error and where to look."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see '{self.prog} --help')\n")


def version() -> str:
    from importlib.metadata import PackageNotFoundError
    from importlib.metadata import version as installed_version

    try:
        return installed_version("taichi_dem")
    except PackageNotFoundError:  # sources on sys.path without an installation
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="taichi-dem",
        description="Discrete element simulation of swelling granular beds, on Taichi.",
    )
    parser.add_argument("--version", action="version", version=f"taichi-dem {version()}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    for command in sub.choices.values():
        _finite_numbers(command)
    return parser


def _finite_numbers(parser: argparse.ArgumentParser) -> None:
    """Numbers on the command line are finite: an option declared with the builtin
    ``int`` or ``float`` (which takes 'nan' and 'inf') gets the finite parsers of
    :mod:`taichi_dem.arguments` instead."""
    from . import arguments

    for action in parser._actions:
        if action.type is float:
            action.type = arguments.real
        elif action.type is int:
            action.type = arguments.integer


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a refused option (already reported)
        return exc.code if isinstance(exc.code, int) else 2
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        result = args.func(args)
    except UserError as exc:
        print(f"taichi-dem {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        if exc.filename is None:
            raise
        print(f"taichi-dem {args.command}: error: {describe_os_error(exc)}", file=sys.stderr)
        return 2
    except Interrupted as exc:  # a soak stopped by SIGINT or SIGTERM, with its checkpoint
        print(f"taichi-dem {args.command}: {exc}", file=sys.stderr)
        return 128 + exc.signal_number
    except KeyboardInterrupt:
        print(f"taichi-dem {args.command}: interrupted; outputs written so far are kept",
              file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
