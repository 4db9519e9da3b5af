"""Reads a program file and the files it includes into one `ProgramUnit`.

An `include "lib/x.mprog"` is resolved relative to the including file and must stay inside
its tree: the root program's folder, or, for a file of the standard library, the library.
`include "rotcal:lib/x.mprog"` names a file of the standard library (the shipped
`programs/lib/`, installed with the package as `rotcal/lib/`), from any program anywhere.
A missing, unreadable, absolute, outside or cyclic include is a diagnostic at the include
statement; a syntax error in an included file is reported in that file, a library file
under its library name (`rotcal:lib/edges.mprog:6:13: error: ...`).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path, PurePosixPath
from typing import NoReturn

from rotcal import ast
from rotcal.diagnostics import Diagnostic, RotcalSyntaxError
from rotcal.syntax import parse

MAX_FILE_BYTES = 64 * 1024 * 1024
LIBRARY_PREFIX = "rotcal:"
LIBRARY_FOLDER = "lib"
LIBRARY_NAME = f"{LIBRARY_PREFIX}{LIBRARY_FOLDER}/"  # how a library file is named: + its path


def library_folder() -> Path:
    """The standard library's folder: `rotcal/lib` in the installed package (in the source
    tree a link to programs/lib)."""
    return Path(str(resources.files("rotcal").joinpath(LIBRARY_FOLDER))).resolve()


@dataclass(frozen=True)
class _Tree:
    """The folder a file's relative includes must stay in, and how its files are named."""

    folder: Path  # resolved
    library: bool

    def display(self, target: Path, including_display: str, written: str) -> str:
        """A library file by its library name; a program's file as the including file's
        name joined with the include's path (as the user wrote them)."""
        if self.library:
            return LIBRARY_NAME + target.relative_to(self.folder).as_posix()
        return os.path.normpath(os.path.join(os.path.dirname(including_display), written))

    def outside(self, written: str) -> str:
        if self.library:
            return (f"'{written}' is outside the standard library; its files are named "
                    f"{LIBRARY_NAME}NAME.mprog, and an include must stay among them")
        return f"'{written}' is outside the program's folder; an include must stay inside it"


@dataclass(frozen=True)
class _Target:
    path: Path  # resolved
    display: str
    tree: _Tree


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


def load_program(path: Path, display: str | None = None,
                 texts: Mapping[Path, str] | None = None) -> LoadResult:
    """Parse `path` and, recursively, its includes. Never raises for bad input. `texts`
    (by resolved path) are read instead of those files: an editor's unsaved documents."""
    display = display if display is not None else str(path)
    sources: dict[str, str] = {}
    diagnostics: list[Diagnostic] = []
    texts = texts or {}
    root = _parse_file(path, display, sources, diagnostics, texts)
    if root is None:
        return LoadResult(None, diagnostics, sources)
    unit = ProgramUnit(root=root, root_path=path, sources=sources)
    tree = _Tree(path.resolve().parent, library=False)
    _resolve(unit, root, path.resolve(), display, tree, [path.resolve()], diagnostics, texts)
    return LoadResult(unit, diagnostics, sources)


def _parse_file(path: Path, display: str, sources: dict[str, str],
                diagnostics: list[Diagnostic], texts: Mapping[Path, str]) -> ast.Program | None:
    try:
        resolved = path.resolve()
        raw = texts[resolved] if resolved in texts else read_source(path, display)
        text = raw.decode("utf-8", errors="replace") if isinstance(raw, bytes) else raw
        sources[display] = text.lstrip("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
        return parse(raw, display)
    except RotcalSyntaxError as exc:
        diagnostics.append(exc.diagnostic)
        return None


def _resolve(unit: ProgramUnit, program: ast.Program, path: Path, display: str,
             tree: _Tree, chain: list[Path], diagnostics: list[Diagnostic],
             texts: Mapping[Path, str]) -> None:
    for statement in _top_level_includes(program):
        try:
            target = _target(statement.path, path, display, tree, chain)
        except _Refused as refused:
            diagnostics.append(Diagnostic("error", str(refused), statement.span))
            continue
        included = _parse_file(target.path, target.display, unit.sources, diagnostics, texts)
        if included is None:
            continue
        unit.included[(display, statement.path)] = included
        _resolve(unit, included, target.path, target.display, target.tree,
                 [*chain, target.path], diagnostics, texts)


class _Refused(Exception):
    """An include that may not be read; the message says why."""


def _target(written: str, path: Path, display: str, tree: _Tree, chain: list[Path]) -> _Target:
    """The file `include "written"` in `path` reads: inside its tree, not in a cycle, a file."""
    target = _locate(written, path, display, tree)
    if target.path in chain:
        cycle = " → ".join(p.name for p in [*chain[chain.index(target.path):], target.path])
        raise _Refused(f"'{written}' is included in a cycle: {cycle}")
    if not target.path.is_file():
        where = (f" in the standard library (it holds {_library_listing(target.tree)})"
                 if target.tree.library else "")
        raise _Refused(f"cannot include '{written}': no such file{where}")
    return target


def _locate(written: str, path: Path, display: str, tree: _Tree) -> _Target:
    if written.startswith(LIBRARY_PREFIX):
        library = _Tree(library_folder(), library=True)
        inside = PurePosixPath(written.removeprefix(LIBRARY_PREFIX))
        if inside.is_absolute() or inside.parts[:1] != (LIBRARY_FOLDER,):
            raise _Refused(library.outside(written))
        return _within(library.folder / Path(*inside.parts[1:]), library, display, written)
    if Path(written).is_absolute():
        raise _Refused(f"'{written}' is an absolute path; an include names a file relative "
                       f"to the including file, or a library file as {LIBRARY_NAME}NAME.mprog")
    return _within(path.parent / written, tree, display, written)


def _within(candidate: Path, tree: _Tree, display: str, written: str) -> _Target:
    """`candidate` with every link followed, if that stays inside `tree`."""
    target = candidate.resolve()
    if not target.is_relative_to(tree.folder):
        raise _Refused(tree.outside(written))
    return _Target(target, tree.display(target, display, written), tree)


def _library_listing(tree: _Tree) -> str:
    names = sorted(p.relative_to(tree.folder).as_posix() for p in tree.folder.rglob("*.mprog"))
    return ", ".join(names) if names else "no files"


def _top_level_includes(program: ast.Program) -> list[ast.Include]:
    return [s for s in program.statements if isinstance(s, ast.Include)]
