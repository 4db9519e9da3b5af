"""Program text → syntax tree (`rotcal.ast`), or one `RotcalSyntaxError` in a user's words.

The grammar is data (`grammar/mprog.lark`), parsed LALR(1) with `strict=True`. The tree is
built while parsing (lark's inline transformer), and nesting is bounded, so no input — binary
bytes, a BOM, CRLF, 10,000 parentheses, a 10 MB line — can exhaust the stack or escape as
anything but the syntax error.

For speed (a 10,000-line program in well under a second) a leaner loop over lark's own
parse table, lexers and callbacks (`rotcal.fast_lalr`) builds the tree; lark's parser runs
only when that loop meets an error, so every message is lark's as before.
"""

from __future__ import annotations

import gc
import hashlib
import math
import os
from collections.abc import Iterator
from contextlib import contextmanager
from functools import cache, partial
from importlib import resources
from pathlib import Path
from typing import Any, NoReturn

import lark
from lark import Token, Transformer
from lark.exceptions import (
    UnexpectedCharacters,
    UnexpectedEOF,
    UnexpectedInput,
    UnexpectedToken,
)

from rotcal import ast
from rotcal.diagnostics import Diagnostic, RotcalSyntaxError
from rotcal.fast_lalr import FastLalr, Rejected
from rotcal.primitives import registry as primitives
from rotcal.primitives.base import Builder, Primitive
from rotcal.units import DimensionError, lookup_unit

MAX_NESTING = 100
"""Deepest nesting of expressions, or of blocks, that a program may use."""

_TERMINAL_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "STRING": "a string in double quotes",
    "UNIT": "a unit",
    "AXIS": "an axis (X, Y or Z)",
    "ORIENTATION": "'vertical' or 'horizontal'",
    "POLARITY": "'rising' or 'falling'",
    "COMPARE": "a comparison",
    "PLUSMINUS": "'±'",
    "SAMPLE_USE": "'single' or 'mean'",
    "DISTRIBUTION": "'uniform', 'triangular' or 'normal'",
    "_NL": "the end of the line",
    "$END": "the end of the file",
    **{name: words for p in primitives.PRIMITIVES for name, words in p.terminals.items()},
}
_OPERATORS = {"+", "-", "*", "/", "^", ".", "[", "and", "or", "COMPARE", "UNIT"}


class _TooDeep(Exception):
    def __init__(self, span: ast.Span, what: str) -> None:
        self.span = span
        self.what = what


@cache
def _parser() -> lark.Lark:
    """The language's grammar (grammar/mprog.lark) with the machine expressions' rules
    (rotcal.primitives), and the tree builder with their callbacks."""
    language = resources.files("rotcal").joinpath("grammar/mprog.lark").read_text("utf-8")
    grammar = language + primitives.grammar()
    return lark.Lark(
        grammar,
        parser="lalr",
        lexer="contextual",
        strict=True,
        maybe_placeholders=True,
        keep_all_tokens=True,
        transformer=_with_primitives(_ToAst()),
        cache=_grammar_cache(grammar),
    )


def _grammar_cache(grammar: str) -> str | bool:
    """Where lark keeps its analysis of the grammar between commands (lark's `cache`; it
    checks the file against the grammar, its options and its own version, and analyses
    afresh where they differ): a file named by the grammar's hash in the user's cache folder,
    $XDG_CACHE_HOME/rotcal or ~/.cache/rotcal, made private. False (no cache) where that
    folder cannot be made or there is no home folder. For start-up time: the analysis
    takes 0.3–0.5 s of every command that parses a program, reading it back 0.04 s."""
    try:
        folder = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "rotcal"
        folder.mkdir(mode=0o700, parents=True, exist_ok=True)
    except (OSError, RuntimeError):  # RuntimeError: no home folder to be found
        return False
    digest = hashlib.sha256(f"{grammar}\0{lark.__version__}".encode()).hexdigest()[:16]
    return str(folder / f"grammar-{digest}.lark")


def _with_primitives(builder: _ToAst) -> _ToAst:
    """`builder` with a callback for each rule of each primitive's grammar."""
    for primitive in primitives.PRIMITIVES:
        setattr(builder, primitive.name, partial(builder.primitive, primitive))
        for rule, build in primitive.parts().items():
            setattr(builder, rule, partial(_part, build))
    return builder


def _part(build: Builder, children: list[Any]) -> Any:
    return build(*_split(children))


def _sub_expressions(node: ast.Node) -> Iterator[ast.Expr]:
    """The expressions directly inside `node`, through the parts that are not expressions
    themselves (a focus's `± 1 mm`), for the nesting bound."""
    for name in type(node).model_fields:
        value = getattr(node, name)
        for item in value if isinstance(value, tuple) else (value,):
            if isinstance(item, ast.Expr):
                yield item
            elif isinstance(item, ast.Node):
                yield from _sub_expressions(item)


def parse(text: str | bytes, file: str = "<text>") -> ast.Program:
    """Parse a whole program. Returns its AST or raises `RotcalSyntaxError`.

    The fast loop (`FastLalr`) parses; where it meets a token or character the grammar
    does not allow, lark's own parser takes over from that point, so every syntax error
    is lark's, worded as before.
    """
    source = _normalise(text, file)
    builder = _parser()
    _ToAst.file = file
    _ToAst.depth = {}
    try:
        with _gc_paused():
            try:
                program = _fast_parser().parse(source + "\n")
            except Rejected as stop:
                program = stop.resume(builder)
    except _TooDeep as deep:
        _fail(f"{deep.what} nested too deeply (more than {MAX_NESTING} levels)",
              file, deep.span.line, deep.span.column, source)
    except UnexpectedInput as exc:
        _fail(_describe(exc, builder), file, *_position(exc, source), source)
    except _LiteralError as bad:
        _fail(bad.message, file, bad.token.line or 1, bad.token.column or 1, source)
    finally:
        _ToAst.depth = {}
    assert isinstance(program, ast.Program)
    return program


@contextmanager
def _gc_paused() -> Iterator[None]:
    """Hold the cyclic garbage collector while a tree is built.

    Building allocates tens of thousands of nodes that all stay alive; the collections
    their allocation triggers would walk the growing tree again and again (about a third
    of the parse). Paused, the collector meets the finished tree once per generation.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


@cache
def _fast_parser() -> FastLalr:
    return FastLalr(_parser())


def parse_expression(text: str, what: str = "<value>") -> ast.Expr:
    """Parse a single expression (a `--set` value, say) by wrapping it as an assignment."""
    program = parse(f"value = {text}", what)
    statements = program.statements
    if len(statements) != 1 or not isinstance(statements[0], ast.Assign):
        raise RotcalSyntaxError(
            Diagnostic("error", f"'{text}' is not a single value", ast.Span(file=what, line=1,
                                                                             column=1)), text)
    return statements[0].value


def _normalise(text: str | bytes, file: str) -> str:
    if isinstance(text, bytes):
        data = text
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError as exc:
            head = data[: exc.start]
            line = head.count(b"\n") + 1
            column = exc.start - (head.rfind(b"\n") + 1) + 1
            _fail(f"the file is not UTF-8 text (byte 0x{data[exc.start]:02x} cannot be read)",
                  file, line, column, None)
    if text.startswith("\ufeff"):
        text = text[1:]
    return text.replace("\r\n", "\n").replace("\r", "\n")


def _fail(message: str, file: str, line: int, column: int, source: str | None) -> NoReturn:
    span = ast.Span(file=file, line=line, column=column, end_line=line, end_column=column + 1)
    raise RotcalSyntaxError(Diagnostic("error", message, span), source) from None


def _position(exc: UnexpectedInput, source: str) -> tuple[int, int]:
    line = exc.line if isinstance(exc.line, int) and exc.line > 0 else None
    column = exc.column if isinstance(exc.column, int) and exc.column > 0 else None
    if line is None or column is None:  # at the end of the input
        lines = source.split("\n")
        return len(lines), len(lines[-1]) + 1
    return line, column


def _describe(exc: UnexpectedInput, builder: lark.Lark) -> str:
    accepts = _accepts(exc)
    if isinstance(exc, UnexpectedCharacters):
        char = exc.char
        if char == '"':
            return "unterminated string: a string closes with \" on the same line"
        shown = repr(char) if char.isprintable() else f"U+{ord(char):04X}"
        return f"unexpected character {shown}" + _expected(accepts or exc.allowed, builder)
    if isinstance(exc, UnexpectedToken):
        token = exc.token
        if token.type == "NAME" and "UNIT" in accepts:
            return _unknown_unit(str(token))
        if token.type == "END" and "END" not in accepts:
            return "unexpected 'end': there is no block to close here"
        return f"unexpected {_token_words(token)}" + _expected(accepts or exc.expected,
                                                               builder)
    if isinstance(exc, UnexpectedEOF):
        return "unexpected end of the file" + _expected(exc.expected, builder)
    return "the text cannot be read as a program"


def _accepts(exc: UnexpectedInput) -> set[str]:
    """The terminals the parser really accepts at the error (LALR's lookahead sets are
    wider, so the interactive parser is asked)."""
    interactive = getattr(exc, "interactive_parser", None)
    if interactive is None:
        return set(getattr(exc, "accepts", None) or getattr(exc, "expected", None) or ())
    try:
        return set(interactive.accepts())
    except UnexpectedInput:
        return set(getattr(exc, "expected", None) or ())


def _unknown_unit(text: str) -> str:
    try:
        lookup_unit(text)
    except DimensionError as exc:
        return str(exc)
    return f"'{text}' cannot follow a number here"


def _token_words(token: Token) -> str:
    if token.type == "$END":
        return "end of the file"
    if token.type == "_NL":
        return "end of the line"
    value = str(token)
    if len(value) > 40:
        value = value[:37] + "..."
    kind = {"NAME": "name ", "NUMBER": "number ", "STRING": "string ", "UNIT": "unit "}
    return f"{kind.get(token.type, '')}'{value}'"


_VALUE_STARTS = {"NUMBER", "NAME", "STRING", "(", "[", "{", "-", "+", "not", "true", "false",
                 "reading"}


def _expected(terminals: Any, builder: lark.Lark) -> str:
    if not terminals:
        return ""
    words: set[str] = set()
    operators = False
    value = "NUMBER" in terminals
    for name in terminals:
        literal = _literal(name, builder)
        if value and (literal or name) in _VALUE_STARTS:
            continue
        if (literal or name) in _OPERATORS:
            operators = True
            continue
        if name in _TERMINAL_WORDS:
            words.add(_TERMINAL_WORDS[name])
        elif literal is not None:
            words.add(f"'{literal}'")
        else:
            words.add(name.lower())
    ordered = sorted(words, key=lambda w: (w.startswith("the end"), w))
    tail = [w for w in ordered if w.startswith("the end")]
    ordered = [w for w in ordered if not w.startswith("the end")]
    ordered += ["a value"] if value else []
    ordered += ["an operator"] if operators else []
    ordered += tail
    if len(ordered) > 8:
        ordered = [*ordered[:7], "..."]
    if len(ordered) == 1:
        return f"; expected {ordered[0]}"
    return f"; expected {', '.join(ordered[:-1])} or {ordered[-1]}"


def _literal(name: str, builder: lark.Lark) -> str | None:
    try:
        pattern = builder.get_terminal(name).pattern
    except KeyError:
        return None
    return pattern.value if pattern.type == "str" else None


class _LiteralError(Exception):
    def __init__(self, token: Token, message: str) -> None:
        self.token = token
        self.message = message


_KEPT_TERMINALS = frozenset(
    {"NAME", "NUMBER", "STRING", "UNIT", "AXIS", "ORIENTATION", "POLARITY", "COMPARE",
     "PLUSMINUS", "SAMPLE_USE", "DISTRIBUTION",
     *(name for p in primitives.PRIMITIVES for name in p.terminals)}
)


def _edges(child: Any) -> tuple[tuple[int, int], tuple[int, int]] | None:
    if isinstance(child, Token):
        if child.line is None or child.type == "_NL":
            return None
        return (child.line, child.column or 1), (child.end_line or child.line,
                                                 child.end_column or 1)
    if isinstance(child, ast.Node) and child.span.line:
        return (child.span.line, child.span.column), (child.span.end_line,
                                                      child.span.end_column)
    if isinstance(child, tuple) and child:
        first, last = _edges(child[0]), _edges(child[-1])
        if first and last:
            return first[0], last[1]
    return None


_new = ast.make


def _split(children: list[Any]) -> tuple[ast.Span, list[Any]]:
    """The span covering all children, and the children with punctuation dropped.

    The parser keeps every token (so a statement's span starts at its keyword); the
    callbacks see only the meaningful ones. (`_edges` for each end, with its two
    commonest cases, a token and a node, written out: this runs once per node.)
    """
    start = end = None
    for child in children:
        if isinstance(child, Token):
            if child.line is not None and child.type != "_NL":
                start = child.line, child.column or 1
                break
        elif isinstance(child, ast.Node):
            if child.span.line:
                start = child.span.line, child.span.column
                break
        elif (edges := _edges(child)) is not None:
            start = edges[0]
            break
    for child in reversed(children):
        if isinstance(child, Token):
            if child.line is not None and child.type != "_NL":
                end = child.end_line or child.line, child.end_column or 1
                break
        elif isinstance(child, ast.Node):
            if child.span.line:
                end = child.span.end_line, child.span.end_column
                break
        elif (edges := _edges(child)) is not None:
            end = edges[1]
            break
    if start is not None and end is not None:
        span = _new(ast.Span, file=_ToAst.file, line=start[0], column=start[1],
                    end_line=end[0], end_column=end[1])
    else:
        span = _new(ast.Span, file=_ToAst.file)
    kept = [c for c in children if not isinstance(c, Token) or c.type in _KEPT_TERMINALS]
    return span, kept


def _text(token: Token) -> str:
    return str(token)


def _unquote(token: Token) -> str:
    body = str(token)[1:-1]
    out: list[str] = []
    chars = iter(body)
    for c in chars:
        if c != "\\":
            out.append(c)
            continue
        nxt = next(chars, "")
        out.append({"n": "\n", "t": "\t", '"': '"', "\\": "\\"}.get(nxt, "\\" + nxt))
    return "".join(out)


def _number(token: Token) -> float:
    value = float(str(token))
    if math.isinf(value):
        raise _LiteralError(token, f"number '{token}' is too large")
    return value


class _ToAst(Transformer[Token, Any]):
    """Builds AST nodes as the parser reduces; tracks nesting depth by node identity.

    Every callback gets all the rule's children (tokens kept) and starts with `_split`.
    """

    file: str = "<text>"
    depth: dict[int, int] = {}  # noqa: RUF012 - reset by parse() around each run

    # --- machine expressions (rotcal.primitives)
    def primitive(self, primitive: Primitive[Any], children: list[Any]) -> ast.Expr:
        node = primitive.build(*_split(children))
        return self._expr(node, list(_sub_expressions(node)))

    # --- nesting bookkeeping
    def _nest(self, node: Any, children: list[Any], what: str) -> Any:
        deepest = 0
        for child in children:
            for item in child if isinstance(child, tuple) else (child,):
                deepest = max(deepest, self.depth.get(id(item), 0))
        if deepest + 1 > MAX_NESTING:
            raise _TooDeep(node.span, what)
        self.depth[id(node)] = deepest + 1
        return node

    def _expr(self, node: ast.Expr, children: list[Any]) -> ast.Expr:
        return self._nest(node, children, "expression")  # type: ignore[no-any-return]

    def _block(self, node: ast.Stmt, bodies: list[Any]) -> ast.Stmt:
        return self._nest(node, bodies, "block")  # type: ignore[no-any-return]

    # --- structure
    def start(self, children: list[Any]) -> ast.Program:
        span, c = _split(children)
        return _new(ast.Program, statements=tuple(c), span=span)

    def block(self, children: list[Any]) -> tuple[ast.Stmt, ...]:
        return tuple(_split(children)[1])

    def names(self, children: list[Any]) -> tuple[str, ...]:
        return tuple(_text(t) for t in _split(children)[1])

    def args(self, children: list[Any]) -> tuple[ast.Expr, ...]:
        return tuple(_split(children)[1])

    def axes(self, children: list[Any]) -> tuple[str, ...]:
        return tuple(_text(t) for t in _split(children)[1])

    def program_header(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.ProgramHeader, name=_unquote(c[0]), span=span)

    def param_decl(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        description = None if c[2] is None else _unquote(c[2])
        return _new(ast.Param, name=_text(c[0]), default=c[1], description=description,
                    range=c[3], span=span)

    def param_range(self, children: list[Any]) -> ast.ParamRange:
        span, c = _split(children)
        return _new(ast.ParamRange, low_included=c[0], low=c[1], high=c[2], high_included=c[3],
                    span=span)

    def range_low(self, children: list[Any]) -> bool:
        return _text(children[0]) == "["

    def range_high(self, children: list[Any]) -> bool:
        return _text(children[0]) == "]"

    def include(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Include, path=_unquote(c[0]), span=span)

    def procedure(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        node = _new(ast.Procedure, name=_text(c[0]), params=c[1] or (), body=c[2], span=span)
        return self._block(node, [c[2]])

    def return_stmt(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Return, value=c[0] if c else None, span=span)

    def assignment(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Assign, name=_text(c[0]), value=c[1], span=span)

    def append(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Append, name=_text(c[0]), value=c[1], span=span)

    # --- motion
    def move(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Move, targets=tuple(c), span=span)

    def _move_target(self, mode: str, children: list[Any]) -> ast.MoveTarget:
        span, c = _split(children)
        return _new(ast.MoveTarget, axis=_text(c[0]), mode=mode, value=c[1],
                    span=span)

    def move_to(self, children: list[Any]) -> ast.MoveTarget:
        return self._move_target("to", children)

    def move_by(self, children: list[Any]) -> ast.MoveTarget:
        return self._move_target("by", children)

    def rotate_to(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Rotate, mode="to", value=c[0], span=span)

    def rotate_by(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Rotate, mode="by", value=c[0], span=span)

    def home(self, children: list[Any]) -> ast.Stmt:
        return _new(ast.Home, span=_split(children)[0])

    def lock(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Lock, axes=c[0], span=span)

    def unlock(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Unlock, axes=c[0], span=span)

    # --- vision
    def capture(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Capture, region=c[0], span=span)

    def action_stmt(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.ExprStmt, value=c[0], span=span)

    def polarity(self, children: list[Any]) -> str:
        return _text(_split(children)[1][0])

    def in_region(self, children: list[Any]) -> ast.Expr:
        return _split(children)[1][0]  # type: ignore[no-any-return]

    # --- control
    def call_stmt(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        args = c[1] or ()
        call = self._expr(_new(ast.Call, func=_text(c[0]), args=args, span=span), [args])
        return _new(ast.ExprStmt, value=call, span=span)

    def repeat(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return self._block(_new(ast.Repeat, count=c[0], var=c[1], body=c[2], span=span), [c[2]])

    def loop_var(self, children: list[Any]) -> str:
        return _text(_split(children)[1][0])

    def for_loop(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        node = _new(ast.For, var=_text(c[0]), iterable=c[1], body=c[2], span=span)
        return self._block(node, [c[2]])

    def if_stmt(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        first = _new(ast.Branch, condition=c[0], body=c[1], span=span)
        elifs: list[ast.Branch] = list(c[2:-1])
        orelse = c[-1]
        node = _new(ast.If, branches=(first, *elifs), orelse=orelse, span=span)
        return self._block(node, [c[1], *[b.body for b in elifs], orelse or ()])

    def elif_clause(self, children: list[Any]) -> ast.Branch:
        span, c = _split(children)
        return _new(ast.Branch, condition=c[0], body=c[1], span=span)

    def else_clause(self, children: list[Any]) -> tuple[ast.Stmt, ...]:
        return _split(children)[1][0]  # type: ignore[no-any-return]

    # --- results
    def report(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Report, items=tuple(c), span=span)

    def report_item(self, children: list[Any]) -> ast.ReportItem:
        span, c = _split(children)  # NAME, then ± and the uncertainty, then the description
        description = None if c[3] is None else _unquote(c[3])
        return _new(ast.ReportItem, name=_text(c[0]), uncertainty=c[2],
                    description=description, span=span)

    def check_within(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.CheckWithin, name=_text(c[0]), nominal=c[1], tolerance=c[3],
                    guard=c[4], span=span)

    def check_between(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.CheckBetween, name=_text(c[0]), low=c[1], high=c[2], guard=c[3],
                    span=span)

    def guard(self, children: list[Any]) -> ast.Expr:
        return _split(children)[1][0]  # type: ignore[no-any-return]

    def assert_stmt(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.Assert, condition=c[0], message=_unquote(c[1]), span=span)

    def save(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        return _new(ast.SaveCalibration, items=tuple(c), span=span)

    def save_item(self, children: list[Any]) -> ast.SaveItem:
        span, c = _split(children)
        return _new(ast.SaveItem, name=_text(c[0]), value=c[1], span=span)

    # --- uncertainty budgets
    def budget(self, children: list[Any]) -> ast.Stmt:
        span, c = _split(children)
        settings: dict[str, Any] = {}
        components = []
        for line in c[2:]:
            if isinstance(line, ast.BudgetComponent):
                components.append(line)
                continue
            key, values, token = line
            if key in settings:
                raise _LiteralError(token, f"a budget has one '{key}' line")
            settings[key] = values
        trials, seed = settings.get("monte carlo", (None, None))
        description = None if c[1] is None else _unquote(c[1])
        return _new(ast.Budget, name=_text(c[0]), description=description,
                    components=tuple(components), coverage=settings.get("coverage"),
                    trials=trials, seed=seed, span=span)

    def _component(self, kind: str, children: list[Any]) -> ast.BudgetComponent:
        span, c = _split(children)
        return _new(ast.BudgetComponent, name=_text(c[0]), kind=kind, method=_text(c[1]),
                    value=c[2], sensitivity=c[3], span=span)

    def type_a(self, children: list[Any]) -> ast.BudgetComponent:
        return self._component("A", children)

    def type_b(self, children: list[Any]) -> ast.BudgetComponent:
        return self._component("B", children)

    def sensitivity(self, children: list[Any]) -> ast.Expr:
        return _split(children)[1][0]  # type: ignore[no-any-return]

    def coverage(self, children: list[Any]) -> tuple[str, Any, Token]:
        return "coverage", _split(children)[1][0], children[0]

    def monte_carlo(self, children: list[Any]) -> tuple[str, Any, Token]:
        c = _split(children)[1]
        return "monte carlo", (c[0], c[1]), children[0]

    # --- expressions
    def _binary(self, op: str, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        left, right = c[0], c[-1]
        node = _new(ast.Binary, op=op, left=left, right=right, span=span)
        return self._expr(node, [left, right])

    def or_op(self, children: list[Any]) -> ast.Expr:
        return self._binary("or", children)

    def and_op(self, children: list[Any]) -> ast.Expr:
        return self._binary("and", children)

    def compare(self, children: list[Any]) -> ast.Expr:
        return self._binary(_text(_split(children)[1][1]), children)

    def add(self, children: list[Any]) -> ast.Expr:
        return self._binary("+", children)

    def sub(self, children: list[Any]) -> ast.Expr:
        return self._binary("-", children)

    def mul(self, children: list[Any]) -> ast.Expr:
        return self._binary("*", children)

    def div(self, children: list[Any]) -> ast.Expr:
        return self._binary("/", children)

    def pow(self, children: list[Any]) -> ast.Expr:
        return self._binary("^", children)

    def _unary(self, op: str, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        node = _new(ast.Unary, op=op, operand=c[0], span=span)
        return self._expr(node, c)

    def not_op(self, children: list[Any]) -> ast.Expr:
        return self._unary("not", children)

    def neg(self, children: list[Any]) -> ast.Expr:
        return self._unary("-", children)

    def pos(self, children: list[Any]) -> ast.Expr:
        return self._unary("+", children)

    def field(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        node = _new(ast.Attribute, target=c[0], name=_text(c[1]), span=span)
        return self._expr(node, c[:1])

    def index(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        return self._expr(_new(ast.Index, target=c[0], index=c[1], span=span), c)

    def call(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        args = c[1] or ()
        return self._expr(_new(ast.Call, func=_text(c[0]), args=args, span=span), [args])

    def atom(self, children: list[Any]) -> ast.Expr:
        """`( expr )`: the parentheses only group."""
        return _split(children)[1][0]  # type: ignore[no-any-return]

    def number(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        unit = None if c[1] is None else _text(c[1])
        return _new(ast.Number, value=_number(c[0]), unit=unit, span=span)

    def string(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        return _new(ast.String, value=_unquote(c[0]), span=span)

    def true(self, children: list[Any]) -> ast.Expr:
        return _new(ast.Bool, value=True, span=_split(children)[0])

    def false(self, children: list[Any]) -> ast.Expr:
        return _new(ast.Bool, value=False, span=_split(children)[0])

    def name(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        return _new(ast.Name, id=_text(c[0]), span=span)

    def vector(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        items = (c[0], *c[1])
        return self._expr(_new(ast.VectorExpr, items=items, span=span), [items])

    def list_expr(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        items = c[0] or ()
        return self._expr(_new(ast.ListExpr, items=items, span=span), [items])

    def record(self, children: list[Any]) -> ast.Expr:
        span, fields = _split(children)
        node = _new(ast.RecordExpr, fields=tuple(fields), span=span)
        return self._expr(node, [tuple(f.value for f in fields)])

    def record_field(self, children: list[Any]) -> ast.RecordField:
        span, c = _split(children)
        return _new(ast.RecordField, name=_text(c[0]), value=c[1], span=span)

    def reading(self, children: list[Any]) -> ast.Expr:
        span, c = _split(children)
        return _new(ast.Reading, axis=_text(c[0]), span=span)

    def reading_table(self, children: list[Any]) -> ast.Expr:
        return _new(ast.Reading, axis="table", span=_split(children)[0])
