"""What a document says, for an editor: the loader and the checker on the editor's texts.

Pure of the protocol: positions here are the parser's (1-based lines and columns, in
characters); rotcal.lsp.server turns them into the editor's.
"""

from __future__ import annotations

import os
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path

from rotcal import ast
from rotcal import types as t
from rotcal.builtins import BUILTINS, RUNTIME_FUNCTIONS
from rotcal.check import Definition, check
from rotcal.diagnostics import Diagnostic
from rotcal.loader import LIBRARY_NAME, ProgramUnit, library_folder, load_program
from rotcal.lsp import words
from rotcal.walk import descendants
from rotcal.written import written_unit

_WORD = re.compile(r"[A-Za-z_µμ][A-Za-z0-9_µμ]*")
_AFTER_NUMBER = re.compile(r"(?<![A-Za-z0-9_.])[0-9][0-9.]*([eE][+-]?[0-9]+)?\s+[A-Za-zµμ]*$")


def path_of(display: str) -> Path:
    """The file a diagnostic or span names (a library file by its library name)."""
    if display.startswith(LIBRARY_NAME):
        return library_folder() / display.removeprefix(LIBRARY_NAME)
    return Path(display)


@dataclass(frozen=True)
class Place:
    """A span in a file (by path)."""

    path: Path
    span: ast.Span


@dataclass
class Analysis:
    """One document loaded with its includes and checked: its diagnostics by file, and the
    names in scope (procedures and parameters of every file it includes, its variables)."""

    path: Path
    unit: ProgramUnit | None
    diagnostics: dict[Path, list[Diagnostic]]
    definitions: list[Definition] = field(default_factory=list)

    @property
    def files(self) -> set[Path]:
        """Every file this analysis read (whose diagnostics it publishes)."""
        shown = {self.path, *self.diagnostics}
        if self.unit is not None:
            shown |= {path_of(p.span.file).resolve() for p in self.unit.programs()}
        return shown

    def statements(self) -> Iterator[tuple[Path, ast.Stmt]]:
        """Every statement of every file, blocks included, with its file."""
        if self.unit is None:
            return
        for program in self.unit.programs():
            path = path_of(program.span.file)
            for node in descendants(program):
                if isinstance(node, ast.Stmt):
                    yield path, node

    def procedures(self) -> dict[str, tuple[Path, ast.Procedure]]:
        return {s.name: (p, s) for p, s in self.statements() if isinstance(s, ast.Procedure)}

    def params(self) -> dict[str, tuple[Path, ast.Param]]:
        return {s.name: (p, s) for p, s in self.statements() if isinstance(s, ast.Param)}

    def include_target(self, statement: ast.Include) -> Path | None:
        included = None if self.unit is None else self.unit.include_of(statement)
        return None if included is None else path_of(included.span.file)

    def variable(self, name: str, line: int) -> Definition | None:
        """The variable `name` as last given a value at or before `line` of this file (the
        whole file where none is)."""
        mine = [d for d in self.definitions if d.name == name
                and path_of(d.span.file).resolve() == self.path.resolve()]
        before = [d for d in mine if d.span.line <= line]
        chosen = before or mine
        return max(chosen, key=lambda d: (d.span.line, d.span.column)) if chosen else None


def analyse(path: Path, texts: Mapping[Path, str]) -> Analysis:
    """`path` (its text from `texts` where the editor holds it) with its includes, checked
    as `rotcal check` checks it: the same diagnostics, worded the same. An error in an
    included file is that file's; its include line in `path` gets one more, naming it."""
    display = str(path)
    loaded = load_program(path, display, {p.resolve(): text for p, text in texts.items()})
    found = list(loaded.diagnostics)
    definitions: list[Definition] = []
    if loaded.unit is not None and not loaded.diagnostics:
        result = check(loaded.unit)
        found += result.diagnostics
        definitions = result.definitions
    by_file: dict[Path, list[Diagnostic]] = {}
    for d in found:
        by_file.setdefault(path_of(d.span.file).resolve(), []).append(d)
    if loaded.unit is not None:
        for d in _at_include_lines(loaded.unit, found, display):
            by_file.setdefault(path.resolve(), []).append(d)
    return Analysis(path, loaded.unit, by_file, definitions)


def _at_include_lines(unit: ProgramUnit, found: list[Diagnostic],
                      root: str) -> Iterator[Diagnostic]:
    """For each included file with errors, one error on the root's include line that
    leads to it, naming the file and its first error."""
    leads: dict[str, ast.Include] = {}  # included file's display name → the root's include
    for program in unit.programs():
        for statement in program.statements:
            if not isinstance(statement, ast.Include):
                continue
            included = unit.include_of(statement)
            if included is None:
                continue
            via = statement if program is unit.root else leads.get(program.span.file)
            if via is not None:
                leads.setdefault(included.span.file, via)
    for file, via in leads.items():
        errors = [d for d in found if d.span.file == file and d.is_error]
        if errors and file != root:
            first = errors[0]
            more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
            yield Diagnostic("error", f"{os.path.basename(file)}:{first.span.line}:"
                             f"{first.span.column}: {first.message}{more}", via.span)


# ---------------------------------------------------------------- words at a place


def word_at(text: str, line: int, column: int) -> tuple[str, int] | None:
    """The name under (1-based) `line`, `column`, and the column it starts at."""
    lines = text.split("\n")
    if not 1 <= line <= len(lines):
        return None
    for m in _WORD.finditer(lines[line - 1]):
        if m.start() + 1 <= column <= m.end() + 1:
            return m.group(), m.start() + 1
    return None


def _line_before(text: str, line: int, column: int) -> str:
    lines = text.split("\n")
    return lines[line - 1][: column - 1] if 1 <= line <= len(lines) else ""


def hover(analysis: Analysis, text: str, line: int, column: int) -> str | None:
    """Markdown for the word under the cursor: a statement, a unit, a parameter, a
    procedure, a function's signature, or a variable's type."""
    found = word_at(text, line, column)
    if found is None:
        return None
    word, start = found
    before = _line_before(text, line, start)
    if word in words.UNITS and re.search(r"[0-9.]\s*$", before):
        return f"`{word}`: {words.UNITS[word]}"
    if not before.strip() and word in words.STATEMENTS:
        form, what = words.STATEMENTS[word]
        return f"`{form}`\n\n{what}"
    params = analysis.params()
    if word in params:
        return _param_hover(params[word][1], params)
    procedures = analysis.procedures()
    if word in procedures:
        proc = procedures[word][1]
        return f"`procedure {proc.name}({', '.join(proc.params)})`"
    if word in BUILTINS:
        return f"`{BUILTINS[word].signature}`"
    if word in RUNTIME_FUNCTIONS:
        return f"`{RUNTIME_FUNCTIONS[word].signature}`"
    variable = analysis.variable(word, line)
    if variable is not None and variable.type is not None:
        return f"`{word}`: {_describe(variable.type)}"
    return None


def _param_hover(param: ast.Param, params: Mapping[str, tuple[Path, ast.Param]]) -> str:
    def default(name: str) -> ast.Expr | None:
        return params[name][1].default if name in params else None

    unit = written_unit(param.default, default)
    lines = [f"`param {param.name}`" + ("" if unit is None else f" ({unit})")]
    if param.description is not None:
        lines.append(param.description)
    return "\n\n".join(lines)


def _describe(ty: t.Type) -> str:
    if isinstance(ty, t.RecordT) and ty.fields:
        fields = ", ".join(f"`.{name}` {field.describe()}" for name, field in ty.fields)
        return f"{ty.describe()}: {fields}"
    return ty.describe()


# ---------------------------------------------------------------- completion


@dataclass(frozen=True)
class Completion:
    label: str
    kind: str  # "keyword", "function", "procedure", "param", "variable", "unit", "axis",
    # "field"
    detail: str


def completions(analysis: Analysis, text: str, line: int, column: int) -> list[Completion]:
    """What may be written at (`line`, `column`): after `NAME.`, the fields of its record;
    after a number, units; else statements, functions, procedures, parameters, variables
    and axes in scope."""
    before = _line_before(text, line, column)
    dotted = re.search(r"([A-Za-z_][A-Za-z0-9_]*)\.[A-Za-z0-9_]*$", before)
    if dotted:
        return _fields(analysis, dotted.group(1), line)
    if _AFTER_NUMBER.search(before):
        return [Completion(u, "unit", words.UNITS[u]) for u in words.UNITS]
    items: list[Completion] = []
    if re.fullmatch(r"\s*[a-z]*", before):
        items += [Completion(w, "keyword", form) for w, (form, _) in words.STATEMENTS.items()]
    items += [Completion(b.name, "function", b.signature) for b in BUILTINS.values()]
    items += [Completion(r.name, "function", r.signature) for r in RUNTIME_FUNCTIONS.values()]
    items += [Completion(name, "procedure", f"procedure {name}({', '.join(p.params)})")
              for name, (_, p) in analysis.procedures().items()]
    items += [Completion(name, "param", p.description or "parameter")
              for name, (_, p) in analysis.params().items()]
    seen = {i.label for i in items}
    for d in analysis.definitions:
        if d.name not in seen and path_of(d.span.file).resolve() == analysis.path.resolve():
            seen.add(d.name)
            items.append(Completion(d.name, "variable",
                                    "" if d.type is None else d.type.describe()))
    items += [Completion(a, "axis", "axis") for a in words.AXES]
    return items


def _fields(analysis: Analysis, name: str, line: int) -> list[Completion]:
    variable = analysis.variable(name, line)
    ty = None if variable is None else variable.type
    if not isinstance(ty, t.RecordT):
        return []
    return [Completion(field_name, "field", field.describe()) for field_name, field in ty.fields]


# ---------------------------------------------------------------- definitions and symbols


def definition(analysis: Analysis, text: str, line: int, column: int) -> Place | None:
    """Where the name under the cursor is defined (a procedure, a parameter, a variable),
    or the file an include line names."""
    if analysis.unit is not None:
        for statement in analysis.unit.root.statements:
            if isinstance(statement, ast.Include) and statement.span.line == line:
                target = analysis.include_target(statement)
                return None if target is None else Place(target, ast.Span(line=1, column=1))
    found = word_at(text, line, column)
    if found is None:
        return None
    word = found[0]
    for table in (analysis.procedures(), analysis.params()):
        if word in table:
            path, statement = table[word]
            return Place(path, statement.span)
    variable = analysis.variable(word, line)
    return None if variable is None else Place(path_of(variable.span.file), variable.span)


@dataclass(frozen=True)
class Symbol:
    name: str
    kind: str  # "program", "param", "procedure", "budget"
    span: ast.Span
    detail: str


def symbols(program: ast.Program) -> list[Symbol]:
    """The document's outline: its program header, parameters, procedures and budgets."""
    out: list[Symbol] = []
    for s in program.statements:
        if isinstance(s, ast.ProgramHeader):
            out.append(Symbol(s.name, "program", s.span, "program"))
        elif isinstance(s, ast.Param):
            out.append(Symbol(s.name, "param", s.span, s.description or ""))
        elif isinstance(s, ast.Procedure):
            out.append(Symbol(s.name, "procedure", s.span, f"({', '.join(s.params)})"))
        elif isinstance(s, ast.Budget):
            out.append(Symbol(s.name, "budget", s.span, s.description or ""))
    return out
