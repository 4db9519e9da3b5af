"""`rotcal fmt`: a program's text in the one canonical layout, its meaning unchanged.

The layout is the one the shipped programs are written in:

- four spaces of indentation per block (`procedure`, `if`/`elif`/`else`, `repeat`, `for`,
  `budget`, each closed by `end`); a line continued with `\\` goes on four spaces deeper,
  its backslash one space after the line's last token;
- one space between tokens, none inside brackets, before `,` `:` `.` or after `.`, none
  between a procedure's or function's name and its `(`, none after a unary `-`, `+`;
  a number's unit one space after it (`20 mm`);
- comments are kept, in their order, on their lines: a comment line is indented as the
  line it precedes (or as the block it ends, where it was written inside it), and a
  comment line hung under the previous line's trailing comment (deeper than that line's
  code) stays in its column; a
  trailing comment keeps its column where the code leaves room, else it stands two
  spaces after the code;
- blank lines are kept where they were (a run of them as one), none at the start or end
  of the file, which ends with one newline.

Only whitespace changes: tokens are written as they were (`+-` stays `+-`, `1.0` stays
`1.0`). The text is parsed first (a syntax error is the parser's own), and the result is
parsed again and compared with the first tree (spans aside), so a formatting mistake can
never change what a program means.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from functools import cache
from importlib import resources

from rotcal import ast
from rotcal.primitives import registry as primitives
from rotcal.syntax import parse
from rotcal.walk import descendants

INDENT = "    "
TRAILING_GAP = "  "
"""Between code and a trailing comment that cannot keep its column."""

_OPENERS = frozenset({"procedure", "repeat", "for", "if", "budget"})
_MIDDLES = frozenset({"elif", "else"})

_UNIT = (r"(?:nm|um|µm|μm|mm|m|rad|deg|arcsec|px|ms|s)"
         r"(?:/(?:nm|um|µm|μm|mm|m|rad|deg|arcsec|px|ms|s))?(?![A-Za-z0-9_µμ])")
_TOKENS = re.compile(r"""
    (?P<continuation>\\[ \t]*(?P<continued_comment>\#[^\n]*)?\n)
  | (?P<newline>\n)
  | (?P<space>[ \t]+)
  | (?P<comment>\#[^\n]*)
  | (?P<string>"[^"\\\n]*(?:\\.[^"\\\n]*)*")
  | (?P<number>(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op>==|!=|<=|>=|\+-|±|[-+*/^<>=(),.\[\]{}:])
""", re.VERBOSE)
_UNIT_AFTER_NUMBER = re.compile(r"[ \t]*(" + _UNIT + ")")


class FormattingError(Exception):
    """The formatter's output would not mean what its input meant: a bug in the formatter
    (the input is left as it was)."""


@cache
def keywords() -> frozenset[str]:
    """Every word the grammar spells out (grammar/mprog.lark and the primitives' rules)."""
    grammar = resources.files("rotcal").joinpath("grammar/mprog.lark").read_text("utf-8")
    return frozenset(re.findall(r'"([A-Za-z]+)"', grammar + primitives.grammar()))


_VALUE_WORDS = frozenset({"true", "false", "table", "X", "Y", "Z"})
"""Words that end a value: an operator after them is binary (`reading X - 1 mm`)."""


@dataclass(frozen=True)
class _Token:
    kind: str  # a group of _TOKENS, or "unit"
    text: str
    line: int
    column: int  # 1-based, as the parser counts


@dataclass(frozen=True)
class _Roles:
    """What the parsed program says of some tokens, by (line, column): the names that are
    values (a variable read, so `along -H` is a subtraction even where `along` is a
    word of the language) and the names that start a call (glued to their `(`)."""

    values: frozenset[tuple[int, int]]
    calls: frozenset[tuple[int, int]]

    @classmethod
    def of(cls, program: ast.Program) -> _Roles:
        nodes = list(descendants(program))
        return cls(frozenset((n.span.line, n.span.column) for n in nodes
                             if isinstance(n, ast.Name)),
                   frozenset((n.span.line, n.span.column) for n in nodes
                             if isinstance(n, ast.Call)))


@dataclass
class _Segment:
    """One physical line of a statement: its tokens and its trailing comment."""

    tokens: list[_Token] = field(default_factory=list)
    comment: str | None = None
    comment_column: int = 0  # 0-based, as written
    indent: int = 0  # as written, in characters


@dataclass
class _Line:
    """A statement (its segments, more than one where continued), a comment line, or a
    blank line (no segments)."""

    segments: list[_Segment]

    @property
    def blank(self) -> bool:
        return not self.segments

    @property
    def comment_only(self) -> bool:
        return len(self.segments) == 1 and not self.segments[0].tokens \
            and self.segments[0].comment is not None

    @property
    def first_word(self) -> str | None:
        tokens = self.segments[0].tokens if self.segments else []
        return tokens[0].text if tokens and tokens[0].kind == "name" else None


def format_text(text: str | bytes, file: str = "<text>") -> str:
    """`text` in the canonical layout. Raises `RotcalSyntaxError` for text that is not a
    program (the parser's own message), `FormattingError` for a formatter bug."""
    before = parse(text, file)
    source = text.decode("utf-8") if isinstance(text, bytes) else text
    source = source.removeprefix("\ufeff").replace("\r\n", "\n").replace("\r", "\n")
    formatted = _layout(_lines(source + "\n"), _Roles.of(before))
    if parse(formatted, file) != before:
        raise FormattingError(f"{file}: the formatted text would parse to a different "
                              "program; the file is left as it was")
    return formatted


def _lines(source: str) -> list[_Line]:
    lines: list[_Line] = []
    segments: list[_Segment] = []
    segment = _Segment()
    line_start = 0
    physical = 1
    at_line_start = True
    pos = 0
    while pos < len(source):
        m = _TOKENS.match(source, pos)
        if m is None:  # the parser accepted the text, so this cannot happen
            raise FormattingError(f"cannot read the text at offset {pos}")
        kind = m.lastgroup or ""
        value = m.group()
        if kind == "space":
            if at_line_start:
                segment.indent = len(value.expandtabs(4))
        elif kind == "comment":
            segment.comment, segment.comment_column = value.rstrip(), pos - line_start
        elif kind in ("newline", "continuation"):
            if kind == "continuation":
                if m.group("continued_comment"):
                    segment.comment = m.group("continued_comment").rstrip()
                    segment.comment_column = m.start("continued_comment") - line_start
                segments.append(segment)
            else:
                if segment.tokens or segment.comment is not None or segments:
                    segments.append(segment)
                lines.append(_Line(segments))
                segments = []
            segment = _Segment()
            physical += 1
            line_start = m.end()
            at_line_start = True
            pos = m.end()
            continue
        else:
            segment.tokens.append(_Token(kind, value, physical, pos - line_start + 1))
            if kind == "number" and (unit := _UNIT_AFTER_NUMBER.match(source, m.end())):
                segment.tokens.append(_Token("unit", unit.group(1), 0, 0))
                pos = unit.end()
                at_line_start = False
                continue
        at_line_start = False
        pos = m.end()
    return lines


def _layout(lines: list[_Line], roles: _Roles) -> str:
    depths = _depths(lines)
    out: list[str] = []
    hung_under: int | None = None  # the indentation of a line with a trailing comment
    for i, line in enumerate(lines):
        if line.blank:
            if out and out[-1] != "":
                out.append("")
            hung_under = None
        elif line.comment_only:
            segment = line.segments[0]
            if hung_under is not None and segment.indent > hung_under:
                out.append(" " * segment.indent + (segment.comment or ""))
                continue
            out.append(INDENT * _comment_depth(lines, depths, i) + (segment.comment or ""))
            hung_under = None
        else:
            out.extend(_statement(line, depths[i], roles))
            last = line.segments[-1]
            hung_under = len(INDENT) * depths[i] if last.comment is not None else None
    while out and out[-1] == "":
        out.pop()
    return "".join(f"{line}\n" for line in out)


def _statement(line: _Line, depth: int, roles: _Roles) -> list[str]:
    """A statement's lines: a continued line four spaces deeper than the statement, or as
    much deeper as it was written (aligned under a bracket, say)."""
    out = []
    first = line.segments[0]
    for n, segment in enumerate(line.segments):
        extra = max(len(INDENT), segment.indent - first.indent) if n else 0
        code = INDENT * depth + " " * extra + _join(segment.tokens, roles)
        if n < len(line.segments) - 1:
            code += " \\"
        if segment.comment is not None:
            column = max(segment.comment_column, len(code) + len(TRAILING_GAP))
            code = code.ljust(column) + segment.comment
        out.append(code)
    return out


def _depths(lines: list[_Line]) -> list[int]:
    """Each line's block depth (a comment or blank line: the depth where it stands)."""
    depths: list[int] = []
    depth = 0
    for line in lines:
        word = line.first_word
        if word == "end" or word in _MIDDLES:
            depth = max(depth - 1, 0)
        depths.append(depth)
        if word in _OPENERS or word in _MIDDLES:
            depth += 1
    return depths


def _comment_depth(lines: list[_Line], depths: list[int], i: int) -> int:
    """A comment line stands as the next code line does; before an `end`, `elif` or
    `else` it stays inside the block where it was written deeper than that line."""
    for j in range(i + 1, len(lines)):
        line = lines[j]
        if line.blank or line.comment_only:
            continue
        closes = line.first_word == "end" or line.first_word in _MIDDLES
        if closes and lines[i].segments[0].indent > line.segments[0].indent:
            return depths[j] + 1
        return depths[j]
    return 0


_NO_SPACE_AFTER = frozenset({"(", "[", "{", "."})
_NO_SPACE_BEFORE = frozenset({")", "]", "}", ",", ":", "."})
_SIGNS = frozenset({"-", "+"})
_SIGN_STARTS = frozenset({"-", "+", "+-", "±"})


def _join(tokens: list[_Token], roles: _Roles) -> str:
    parts: list[str] = []
    previous: _Token | None = None
    before_previous: _Token | None = None
    unary = False  # the previous token is a unary sign
    for token in tokens:
        if previous is not None and not _glued(previous, before_previous, token, unary,
                                               roles):
            parts.append(" ")
        parts.append(token.text)
        unary = token.kind == "op" and token.text in _SIGNS \
            and not _ends_value(previous, roles)
        previous, before_previous = token, previous
    return "".join(parts)


def _glued(previous: _Token, before: _Token | None, token: _Token, unary: bool,
           roles: _Roles) -> bool:
    if previous.kind == "op" and previous.text in _NO_SPACE_AFTER:
        return True
    if token.kind != "op":
        return unary  # a unary sign sits on its operand
    if token.text in _NO_SPACE_BEFORE:
        return True
    if token.text == "(":
        return (previous.line, previous.column) in roles.calls \
            or (before is not None and before.text == "procedure")  # its parameters
    if token.text == "[":
        return _ends_value(previous, roles)  # an index
    return unary and token.text not in _SIGN_STARTS  # `- -x`, never `+-x`


def _ends_value(token: _Token | None, roles: _Roles) -> bool:
    """Whether `token` ends a value, so that a sign after it is an operator."""
    if token is None:
        return False
    if token.kind in ("number", "unit", "string"):
        return True
    if token.kind == "name":
        return (token.line, token.column) in roles.values or token.text not in keywords() \
            or token.text in _VALUE_WORDS
    return token.text in (")", "]", "}")
