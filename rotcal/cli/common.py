"""What `check` and `run` share: loading and checking a program, showing diagnostics."""

from __future__ import annotations

import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TextIO

from rotcal.check import CheckedProgram, check
from rotcal.diagnostics import Diagnostic, render
from rotcal.loader import load_program
from rotcal.machine import AxisLimits


class UsageError(Exception):
    """A command-line argument is wrong; the message says which and how."""


def parse_sets(items: Sequence[str]) -> dict[str, str]:
    """`--set NAME=VALUE` items → {NAME: VALUE text}."""
    out: dict[str, str] = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not name.isidentifier() or not value.strip():
            raise UsageError(f"--set takes NAME=VALUE with a unit, e.g. L=20.0012mm; got "
                             f"'{item}'")
        if name in out:
            raise UsageError(f"--set {name} is given twice")
        out[name] = value.strip()
    return out


@dataclass
class Checked:
    program: CheckedProgram | None
    diagnostics: list[Diagnostic]
    sources: dict[str, str]

    def show(self, stream: TextIO | None = None) -> None:
        out = stream if stream is not None else sys.stderr
        for d in self.diagnostics:
            print(render(d, self.sources.get(d.span.file)), file=out)


def load_and_check(path: Path, overrides: Mapping[str, str] | None = None,
                   limits: Mapping[str, AxisLimits] | None = None) -> Checked:
    loaded = load_program(path, str(path))
    diagnostics = list(loaded.diagnostics)
    program = None
    if loaded.unit is not None and not loaded.diagnostics:
        # a file that failed to load would only make the checker's findings misleading
        result = check(loaded.unit, overrides, limits)
        diagnostics += result.diagnostics
        program = result.program
    return Checked(program, diagnostics, loaded.sources)
