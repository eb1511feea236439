"""Command line: ``taichi-dem <command> ...``.  A thin layer over library calls.

Each command lives in the module that owns its work and registers itself through a
``register(subparsers)`` function that adds a parser whose ``func(args)`` does it.
User errors (:class:`taichi_dem.errors.UserError`) print one message and exit 2.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from .errors import UserError

# Modules that register sub-commands, in the order they appear in --help.
COMMAND_MODULES = [
    "taichi_dem.commands.run",
    "taichi_dem.analysis.commands",
    "taichi_dem.render.commands",
    "taichi_dem.commands.reproduce",
    "taichi_dem.commands.bench",
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="taichi-dem",
        description="Discrete element simulation of swelling granular beds, on Taichi.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMAND_MODULES:
        importlib.import_module(name).register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 1
    try:
        result = args.func(args)
    except UserError as exc:
        print(f"taichi-dem {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"taichi-dem {args.command}: interrupted; outputs written so far are kept",
              file=sys.stderr)
        return 130
    return int(result or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
