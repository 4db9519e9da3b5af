"""`rotcal run PROGRAM`: check, then run on a machine, leaving a complete run record.

Exit status: 0 done and every check passed, 1 invalid program (nothing moved), 3 aborted
(partial record kept), 4 done with a failed check.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import os
import sys
import time
from pathlib import Path
from typing import Any, TextIO

import cv2

import rotcal
import rotcal.vision
from rotcal import ast
from rotcal.cli import console
from rotcal.cli.common import UsageError, load_and_check, parse_sets
from rotcal.cli.machines import (
    NO_MACHINE_PROVENANCE,
    MachineChoice,
    NoMachine,
    add_machine_arguments,
)
from rotcal.cli.out_dir import prepare_out
from rotcal.interpreter import Interpreter, RunOutcome
from rotcal.machine import MachineError
from rotcal.record import RunRecord, call_chain_text, value_json
from rotcal.report import ReportError, write_report
from rotcal.store import SqliteStore, StoreError, default_store_path
from rotcal.unparse import statement_head
from rotcal.walk import saves_calibration, uses_machine

_SHOWN = (ast.Move, ast.Rotate, ast.Home, ast.Capture, ast.ExprStmt, ast.Assign, ast.Report,
          ast.CheckWithin, ast.CheckBetween, ast.SaveCalibration, ast.Lock, ast.Unlock)


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "run", help="run a program on the virtual machine or a configured one",
        description="Check a program, then run it. Exit status: 0 done and every check "
                    "passed, 1 invalid program (nothing moved), 3 aborted (partial record "
                    "kept), 4 done with a failed check.")
    p.add_argument("program", type=Path, metavar="PROGRAM")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter value with its unit, e.g. L=20.0012mm")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="where the run record goes: a new or empty folder; default "
                        "runs/<UTC time>-<program name>")
    p.add_argument("--overwrite", action="store_true",
                   help="empty the --out folder first when it is not empty")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.add_argument("--store", type=Path, metavar="PATH",
                   help="the calibration store (SQLite); default: $ROTCAL_STORE, else "
                        "$XDG_DATA_HOME/rotcal/calibrations.sqlite")
    add_machine_arguments(p)
    p.set_defaults(func=run_program)


class _ProgressPrinter:
    """Statement, line and elapsed time: one updating line on a terminal, else plain lines."""

    def __init__(self, stream: TextIO) -> None:
        self.stream = stream
        self.tty = stream.isatty()

    def __call__(self, statement: ast.Stmt, elapsed_s: float) -> None:
        if not isinstance(statement, _SHOWN):
            return
        text = (f"[{elapsed_s:8.1f} s] {statement.span.file}:{statement.span.line}: "
                f"{statement_head(statement)}")
        if self.tty:
            self.stream.write("\r\x1b[K" + text)
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.tty:
            self.stream.write("\r\x1b[K")
            self.stream.flush()


def _default_out(name: str) -> Path:
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    safe = "".join(c if c.isalnum() or c in "-_." else "_" for c in name) or "program"
    return Path("runs") / f"{stamp}-{safe}"


RUN_THREADS = 1
"""OpenCV's worker threads in a run: one. A run's images are a few megapixels, filtered one
at a time; a second thread of OpenCV's pool saves little wall time on them and costs CPU
time (its hand-offs and waits: 5-12 % more CPU for the renderer's and the focus measure's
filters, measured on the 2-core machine, docs/virtual-machine.md), and the virtual machine
is to cost a tenth of the machine time it simulates on one core (issue 20)."""


def run_program(args: argparse.Namespace) -> int:
    cv2.setNumThreads(RUN_THREADS)
    try:
        overrides = parse_sets(args.sets)
        choice = MachineChoice.from_args(args)
        limits = choice.limits(args.program)
    except UsageError as exc:
        print(f"rotcal run: error: {exc}", file=sys.stderr)
        return 1
    checked = load_and_check(args.program, overrides, limits)
    checked.show()
    if checked.program is None:
        print("rotcal run: the program has errors; nothing was moved", file=sys.stderr)
        return 1
    program = checked.program
    out = args.out or _default_out(program.name)
    store = SqliteStore(default_store_path(args.store))
    needs_machine = uses_machine(program.unit, program.procedures)
    try:
        missing = choice.missing_scene(args.program) if needs_machine else None
        if missing is not None:
            raise UsageError(missing)
        if saves_calibration(program.unit, program.procedures):
            store.check_writable()  # before the first motion, not after every measurement
        created = prepare_out(out, overwrite=args.overwrite,
                              keep=(args.program, store.path, Path.cwd()))
    except (UsageError, StoreError) as exc:
        print(f"rotcal run: error: {exc}; nothing was moved", file=sys.stderr)
        return 1
    if not needs_machine and choice.asked:
        print(f"rotcal run: note: {args.program} never uses the machine; it runs with none "
              "(--machine and --scene are not used)", file=sys.stderr)
    try:
        machine, machine_provenance = (
            choice.build(args.program) if needs_machine else (NoMachine(), NO_MACHINE_PROVENANCE))
    except (UsageError, MachineError) as exc:
        print(f"rotcal run: error: {exc}", file=sys.stderr)
        if created:
            out.rmdir()  # still empty: the record was never begun
        return 3
    root_text = checked.sources.get(str(args.program), "")
    provenance = {
        "program": program.name,
        "program_file": str(args.program),
        "program_text": root_text,
        "program_sha256": hashlib.sha256(root_text.encode("utf-8")).hexdigest(),
        "included_files": {name: {"sha256": hashlib.sha256(text.encode()).hexdigest(),
                                  "text": text}
                           for name, text in checked.sources.items()
                           if name != str(args.program)},
        "parameters": {k: value_json(v, k) for k, v in program.params.items()},
        "overrides": overrides,
        "rotcal_version": rotcal.__version__,
        "start_time": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        **machine_provenance,
    }
    record = RunRecord(out, provenance)
    progress = None if args.quiet else _ProgressPrinter(sys.stderr)
    record.provenance["store"] = str(store.path)
    interpreter = Interpreter(program, machine, record, rotcal.vision, progress, store)
    try:
        outcome = interpreter.run()
    finally:
        _close(machine)
    if progress is not None:
        progress.done()
    try:
        write_report(out, record.frames)
    except (ReportError, OSError) as exc:
        print(f"rotcal run: warning: no report ({exc}); 'rotcal report {out}' retries",
              file=sys.stderr)
    _summary(outcome, out, sys.stdout)
    return outcome.exit_code


def _close(machine: object) -> None:
    """Release the machine's connections; the run's record is written already, so a failure
    here is only said."""
    close = getattr(machine, "close", None)
    if callable(close):
        try:
            close()
        except Exception as exc:  # a driver's close is best effort
            print(f"rotcal run: warning: closing the machine: {exc}", file=sys.stderr)


def _summary(outcome: RunOutcome, out: Path, stream: TextIO) -> None:
    """Print the run's values, checks and ending. The record and its report are written
    already, so a console that is gone (stdout a pipe whose reader closed, as `| head`
    does) loses only its lines: an abort's message still goes to stderr, and the exit code
    stays the run's own."""
    try:
        _print_results(outcome, stream)
        if outcome.error is None:
            machine_time = outcome.result["provenance"].get("machine_time_s", 0.0)
            print(f"run {outcome.status} ({machine_time:.1f} s machine time); record in {out}",
                  file=stream)
        stream.flush()  # a broken pipe shows here, not in Python's own flush at exit
    except OSError:
        _discard_output(stream)
    if outcome.error is not None:
        e = outcome.error
        print(f"{e['file']}:{e['line']}:{e['column']}: error: {e['message']}", file=sys.stderr)
        if e.get("called_from"):
            print(f"  {call_chain_text(e['called_from'])}", file=sys.stderr)
        print(f"run aborted; partial record in {out}", file=sys.stderr)


def _discard_output(stream: TextIO) -> None:
    """Point `stream`'s descriptor at the null device, so that what it still buffers is
    flushed there at exit instead of failing again (the Python docs' advice for SIGPIPE)."""
    with contextlib.suppress(OSError, ValueError):  # a stream without a descriptor
        fd = stream.fileno()
        devnull = os.open(os.devnull, os.O_WRONLY)
        try:
            os.dup2(devnull, fd)
        finally:
            os.close(devnull)


def _print_results(outcome: RunOutcome, stream: TextIO) -> None:
    result = outcome.result
    for name, entry in result["values"].items():
        for line in console.reported_lines(name, entry):
            print(line, file=stream)
    for c in result["checks"]:
        print(console.check_line(c), file=stream)
    provenance = result["provenance"]
    for used in provenance.get("calibrations_used", []):
        for line in console.calibration_lines(used):
            print(line, file=stream)
    if "nominal_pixel_size" in provenance:
        print(console.nominal_pixel_line(provenance["nominal_pixel_size"]), file=stream)
