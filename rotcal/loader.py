"""Reads a program file and the files it includes into one `ProgramUnit`.

An `include "lib/x.mprog"` is resolved relative to the including file and must stay inside
the root program's folder tree. A missing, unreadable, outside or cyclic include is a
diagnostic at the include statement; a syntax error in an included file is reported in
that file.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import NoReturn

from rotcal import ast
from rotcal.diagnostics import Diagnostic, RotcalSyntaxError
from rotcal.syntax import parse

MAX_FILE_BYTES = 64 * 1024 * 1024


@dataclass
class ProgramUnit:
    """The root program, every included program, and the text of each file."""

    root: ast.Program
    root_path: Path
    sources: dict[str, str] = field(default_factory=dict)  # display name → text
    included: dict[tuple[str, str], ast.Program] = field(default_factory=dict)
    """(display name of the including file, include path as written) → the program."""

    def include_of(self, statement: ast.Include) -> ast.Program | None:
        return self.included.get((statement.span.file, statement.path))

    def programs(self) -> list[ast.Program]:
        return [self.root, *self.included.values()]


@dataclass
class LoadResult:
    unit: ProgramUnit | None
    diagnostics: list[Diagnostic]
    sources: dict[str, str]


def read_source(path: Path, display: str) -> str | bytes:
    """The file's bytes; an unreadable or oversized file raises `RotcalSyntaxError`."""
    try:
        size = path.stat().st_size
        if size > MAX_FILE_BYTES:
            _raise(display, f"the file is too large ({size} bytes; at most {MAX_FILE_BYTES})")
        return path.read_bytes()
    except OSError as exc:
        _raise(display, f"cannot read the file: {exc.strerror or exc}")


def _raise(display: str, message: str) -> NoReturn:
    span = ast.Span(file=display, line=1, column=1)
    raise RotcalSyntaxError(Diagnostic("error", message, span))


def load_program(path: Path, display: str | None = None) -> LoadResult:
    """Parse `path` and, recursively, its includes. Never raises for bad input."""
    display = display if display is not None else str(path)
    sources: dict[str, str] = {}
    diagnostics: list[Diagnostic] = []
    root = _parse_file(path, display, sources, diagnostics)
    if root is None:
        return LoadResult(None, diagnostics, sources)
    unit = ProgramUnit(root=root, root_path=path, sources=sources)
    root_dir = path.resolve().parent
    _resolve(unit, root, path.resolve(), display, root_dir, [path.resolve()], diagnostics)
    return LoadResult(unit, diagnostics, sources)


def _parse_file(path: Path, display: str, sources: dict[str, str],
                diagnostics: list[Diagnostic]) -> ast.Program | None:
    try:
        raw = read_source(path, display)
        text = raw.decode("utf-8", errors="replace") if isinstance(raw, bytes) else raw
        sources[display] = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
        return parse(raw, display)
    except RotcalSyntaxError as exc:
        diagnostics.append(exc.diagnostic)
        return None


def _resolve(unit: ProgramUnit, program: ast.Program, path: Path, display: str,
             root_dir: Path, chain: list[Path], diagnostics: list[Diagnostic]) -> None:
    for statement in _top_level_includes(program):
        target = (path.parent / statement.path).resolve()
        target_display = os.path.normpath(os.path.join(os.path.dirname(display),
                                                       statement.path))
        problem = _include_problem(statement, target, root_dir, chain)
        if problem:
            diagnostics.append(Diagnostic("error", problem, statement.span))
            continue
        included = _parse_file(target, target_display, unit.sources, diagnostics)
        if included is None:
            continue
        unit.included[(display, statement.path)] = included
        _resolve(unit, included, target, target_display, root_dir, [*chain, target],
                 diagnostics)


def _include_problem(statement: ast.Include, target: Path, root_dir: Path,
                     chain: list[Path]) -> str | None:
    if not target.is_relative_to(root_dir):
        return f"'{statement.path}' is outside the program's folder; an include must stay inside it"
    if target in chain:
        cycle = " → ".join(p.name for p in [*chain[chain.index(target):], target])
        return f"'{statement.path}' is included in a cycle: {cycle}"
    if not target.is_file():
        return f"cannot include '{statement.path}': no such file"
    return None


def _top_level_includes(program: ast.Program) -> list[ast.Include]:
    return [s for s in program.statements if isinstance(s, ast.Include)]
