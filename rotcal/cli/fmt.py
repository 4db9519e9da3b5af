"""`rotcal fmt [--check] FILE...`: programs in the canonical layout (rotcal.formatting).

A folder stands for the `.mprog` files under it. Exit 0 when every file is (or now is)
formatted; 1 for a file that cannot be read as a program (its error as `rotcal check`
words it, the file untouched), or, with `--check`, when a file would change (listed).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

from rotcal.diagnostics import RotcalSyntaxError
from rotcal.formatting import format_text


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "fmt", help="lay programs out in the canonical layout",
        description="Rewrite measurement programs in the one canonical layout (indentation, "
                    "spacing; comments and blank lines kept where they are). The meaning "
                    "never changes. With --check nothing is written: the files that would "
                    "change are listed and the exit status is 1.")
    p.add_argument("files", nargs="+", metavar="FILE", type=Path,
                   help="a program, or a folder of them (its .mprog files, recursively)")
    p.add_argument("--check", action="store_true",
                   help="only list the files that are not formatted; exit 1 if any")
    p.set_defaults(func=run_fmt)


def _programs(paths: list[Path]) -> list[Path]:
    found: list[Path] = []
    for path in paths:
        found.extend(sorted(path.rglob("*.mprog")) if path.is_dir() else [path])
    return found


def run_fmt(args: argparse.Namespace) -> int:
    status = 0
    for path in _programs(args.files):
        try:
            data = path.read_bytes()
        except OSError as exc:
            print(f"{path}: error: cannot read the file ({exc.strerror})", file=sys.stderr)
            status = 1
            continue
        try:
            formatted = format_text(data, str(path))
        except RotcalSyntaxError as exc:
            print(exc.render(), file=sys.stderr)
            status = 1
            continue
        if formatted.encode("utf-8") == data:
            continue
        if args.check:
            print(f"{path}: would be reformatted")
            status = 1
            continue
        try:
            path.write_text(formatted, encoding="utf-8")
        except OSError as exc:
            print(f"{path}: error: cannot write the file ({exc.strerror})", file=sys.stderr)
            status = 1
            continue
        print(f"{path}: reformatted")
    return status
