"""The command line `rotcal`: thin; parses arguments and calls the library.

Each subcommand lives in its own module exposing `add_parser(subparsers)`, which registers
the subcommand with `func=handler`, `handler(args) -> int` returning the exit status.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from rotcal.shutdown import (
    Interrupted,
    handling_signals,
    ignore_signals,
    install_signal_handlers,
    stop_raising,
)

SUBCOMMANDS = ("check", "run", "simulate", "report", "edge", "hole", "focus", "sim",
               "camera", "fmt", "lsp")


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser for `argv` (default: the process's arguments). Where they start with a
    subcommand's name only that subcommand is registered, its module alone imported: for
    start-up time, `rotcal run` does without the `sim` servers', the cameras' and the
    Modbus client's modules. Otherwise (`rotcal`, `rotcal --help`, a misspelt command)
    every subcommand is, so that help and errors list them all."""
    parser = argparse.ArgumentParser(
        prog="rotcal",
        description="Calibrate and run a four-axis vision CMM from measurement programs.",
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    first = next(iter(sys.argv[1:] if argv is None else argv), None)
    for name in (first,) if first in SUBCOMMANDS else SUBCOMMANDS:
        try:
            module = importlib.import_module(f"rotcal.cli.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"rotcal.cli.{name}":
                raise
            continue
        module.add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run one command in this process (tests, scripts): the signal handlers are restored
    when it returns."""
    with handling_signals():
        return _command(argv)


def script() -> int:
    """The `rotcal` command and `python -m rotcal`: the handlers stay until the process
    ends, so a signal in its last moments is passed over, never a traceback or a kill."""
    install_signal_handlers()
    status = _command(None)
    ignore_signals()
    return status


def _command(argv: list[str] | None) -> int:
    """SIGINT, SIGTERM and SIGHUP take one path from the first moment: a run stops its
    machine and keeps its record (exit 3); before a run starts, or in another command, the
    process says so and exits 130, never with a traceback."""
    command = "rotcal"
    try:
        args = build_parser(argv).parse_args(argv)
        command = f"rotcal {args.command}"
        status: int = args.func(args)
    except (Interrupted, KeyboardInterrupt) as exc:
        name = exc.signal_name if isinstance(exc, Interrupted) else "SIGINT"
        print(f"{command}: interrupted by {name}", file=sys.stderr)
        return 130
    except Exception as exc:  # a bug: say so plainly, without a traceback
        print(f"{command}: internal error ({type(exc).__name__}: {exc}); please "
              "report it with the command and its input", file=sys.stderr)
        return 70
    finally:
        stop_raising()  # the command is done: a signal from here on is passed over
    return status
