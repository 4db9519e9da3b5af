"""The command line `rotcal`: thin; parses arguments and calls the library.

Each subcommand lives in its own module exposing `add_parser(subparsers)`, which registers
the subcommand with `func=handler`, `handler(args) -> int` returning the exit status.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS = ("check", "run", "report", "edge", "focus", "sim")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="rotcal",
        description="Calibrate and run a four-axis vision CMM from measurement programs.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in SUBCOMMANDS:
        try:
            module = importlib.import_module(f"rotcal.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"rotcal.cli.{name}":
                raise
            continue
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status: int = args.func(args)
    except KeyboardInterrupt:
        print("rotcal: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: say so plainly, without a traceback
        print(f"rotcal {args.command}: internal error ({type(exc).__name__}: {exc}); please "
              "report it with the command and its input", file=sys.stderr)
        return 70
    return status
