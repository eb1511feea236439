"""``taichi-dem cases``: the packaged case files, by name, with their descriptions."""
from __future__ import annotations

import argparse


def register(subparsers) -> None:
    p = subparsers.add_parser("cases", help="list the packaged cases (runnable by name: taichi-dem run NAME)",
                              description="List the case files that ship with the package: the study's "
                                          "cases and the small demo. Each runs by name, e.g. "
                                          "'taichi-dem run mixed_sr2'; --path prints where the files are.")
    p.add_argument("--path", action="store_true", help="print the folder of the packaged case files only")
    p.set_defaults(func=cases_command)


def cases_command(args: argparse.Namespace) -> int:
    from ..catalog import case_description, cases_dir, packaged_cases

    if args.path:
        print(cases_dir())
        return 0
    known = packaged_cases()
    width = max((len(n) for n in known), default=0)
    for name, path in known.items():
        print(f"{name.ljust(width)}  {case_description(path)}".rstrip())
    return 0
