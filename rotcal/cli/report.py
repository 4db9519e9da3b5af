"""`rotcal report RUN_DIR`: (re)build RUN_DIR/report.html from a run record.

Exit status: 0 written, 1 the record is missing or unreadable (the message says which file).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rotcal.report import ReportError, write_report


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "report", help="build the HTML report of a run record",
        description="Write RUN_DIR/report.html, one self-contained file (images embedded, "
                    "nothing fetched), from the record 'rotcal run --out RUN_DIR' left. "
                    "Exit status: 0 written, 1 no readable record.")
    p.add_argument("run_dir", type=Path, metavar="RUN_DIR")
    p.add_argument("--quiet", action="store_true", help="do not print the report's path")
    p.set_defaults(func=report_command)


def report_command(args: argparse.Namespace) -> int:
    try:
        path = write_report(args.run_dir)
    except ReportError as exc:
        print(f"rotcal report: error: {exc}", file=sys.stderr)
        return 1
    except OSError as exc:
        print(f"rotcal report: error: cannot write the report in {args.run_dir}: "
              f"{exc.strerror or exc}", file=sys.stderr)
        return 1
    if not args.quiet:
        print(path)
    return 0
