"""`rotcal check PROGRAM...`: parse and check; nothing moves. Exit 0 valid, 1 invalid."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rotcal.cli.common import UsageError, load_and_check, parse_sets
from rotcal.cli.machines import MachineChoice, add_machine_arguments


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "check", help="check programs without running them",
        description="Parse and check measurement programs. Every error is listed with its "
                    "file, line and column; nothing moves. Exit status 0 when every program "
                    "is valid, 1 otherwise.")
    p.add_argument("programs", nargs="+", metavar="PROGRAM", type=Path)
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter value with its unit, e.g. L=20.0012mm")
    add_machine_arguments(p, scene=False)
    p.set_defaults(func=run_check)


def run_check(args: argparse.Namespace) -> int:
    try:
        overrides = parse_sets(args.sets)
        choice = MachineChoice.from_args(args)
    except UsageError as exc:
        print(f"rotcal check: error: {exc}", file=sys.stderr)
        return 1
    status = 0
    for path in args.programs:
        try:
            limits = choice.limits(path)
        except UsageError as exc:
            print(f"rotcal check: error: {exc}", file=sys.stderr)
            status = 1
            continue
        checked = load_and_check(path, overrides, limits)
        checked.show()
        if checked.program is None:
            status = 1
    return status
