"""AST → program text that parses back to the same AST (spans aside)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

from rotcal import ast
from rotcal.primitives import registry as primitives

INDENT = "    "

# Binding strength of each expression form, loosest first (mirrors grammar/mprog.lark).
_OR, _AND, _NOT, _COMPARE, _SUM, _PRODUCT, _UNARY, _POWER, _POSTFIX, _ATOM = range(1, 11)
_BINARY_LEVELS: dict[str, tuple[int, int, int]] = {
    # op: (level of the result, least level of the left operand, of the right operand)
    "or": (_OR, _OR, _AND),
    "and": (_AND, _AND, _NOT),
    "+": (_SUM, _SUM, _PRODUCT),
    "-": (_SUM, _SUM, _PRODUCT),
    "*": (_PRODUCT, _PRODUCT, _UNARY),
    "/": (_PRODUCT, _PRODUCT, _UNARY),
    "^": (_POWER, _POSTFIX, _UNARY),
    **{op: (_COMPARE, _SUM, _SUM) for op in ("==", "!=", "<", "<=", ">", ">=")},
}


def unparse(program: ast.Program) -> str:
    return "".join(f"{line}\n" for line in _block(program.statements, 0))


def _wrap(text: str, level: int, least: int) -> str:
    return text if level >= least else f"({text})"


def _at(expr: ast.Expr, least: int) -> str:
    """`expr` as text, in parentheses unless it binds at least as tightly as `least`."""
    level, text = _expr_level(expr)
    return _wrap(text, level, least)


def _expr(expr: ast.Expr, least: int = 0) -> str:
    return _at(expr, least)


def _string(value: str) -> str:
    escaped = value.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
    return '"' + escaped.replace("\t", "\\t") + '"'


def _number(node: ast.Number) -> str:
    value = node.value
    text = str(int(value)) if value.is_integer() and abs(value) < 1e15 else repr(value)
    return text if node.unit is None else f"{text} {node.unit}"


def _args(items: Iterable[ast.Expr]) -> str:
    return ", ".join(_expr(i) for i in items)


def _expr_level(expr: ast.Expr) -> tuple[int, str]:
    handler = _EXPR_HANDLERS[type(expr)]
    return handler(expr)


def _binary(e: ast.Binary) -> tuple[int, str]:
    level, left, right = _BINARY_LEVELS[e.op]
    return level, f"{_at(e.left, left)} {e.op} {_at(e.right, right)}"


def _unary(e: ast.Unary) -> tuple[int, str]:
    if e.op == "not":
        return _NOT, f"not {_at(e.operand, _NOT)}"
    return _UNARY, f"{e.op}{_at(e.operand, _UNARY)}"


class _Text:
    """Sub-expressions as text, for the primitives' unparsers (primitives.base.Unparser)."""

    def expr(self, e: ast.Expr) -> str:
        return _expr(e)

    def sum(self, e: ast.Expr) -> str:
        return _at(e, _SUM)


_TEXT = _Text()


def _primitive(e: ast.Expr) -> tuple[int, str]:
    """A machine expression: a value of its own, never an operand (level 0)."""
    return 0, primitives.primitive_of(e).unparse(e, _TEXT)


def _target(e: ast.Expr) -> str:
    """A postfix target; a bare number is parenthesised so `2.x` cannot read as `2.`."""
    return f"({_expr(e)})" if isinstance(e, ast.Number) else _at(e, _POSTFIX)


def _vector(e: ast.VectorExpr) -> tuple[int, str]:
    return _ATOM, f"({_args(e.items)})"


def _record(e: ast.RecordExpr) -> tuple[int, str]:
    return _ATOM, "{" + ", ".join(f"{f.name}: {_expr(f.value)}" for f in e.fields) + "}"


_EXPR_HANDLERS: dict[type[Any], Callable[[Any], tuple[int, str]]] = {
    ast.Number: lambda e: (_ATOM, _number(e)),
    ast.String: lambda e: (_ATOM, _string(e.value)),
    ast.Bool: lambda e: (_ATOM, "true" if e.value else "false"),
    ast.Name: lambda e: (_ATOM, e.id),
    ast.VectorExpr: _vector,
    ast.ListExpr: lambda e: (_ATOM, f"[{_args(e.items)}]"),
    ast.RecordExpr: _record,
    ast.Reading: lambda e: (_ATOM, f"reading {e.axis}"),
    ast.Unary: _unary,
    ast.Binary: _binary,
    ast.Attribute: lambda e: (_POSTFIX, f"{_target(e.target)}.{e.name}"),
    ast.Index: lambda e: (_POSTFIX, f"{_target(e.target)}[{_expr(e.index)}]"),
    ast.Call: lambda e: (_POSTFIX, f"{e.func}({_args(e.args)})"),
    **dict.fromkeys(primitives.NODES, _primitive),
}


# ---------------------------------------------------------------- statements


def _block(statements: Iterable[ast.Stmt], depth: int) -> list[str]:
    lines: list[str] = []
    for statement in statements:
        lines.extend(_STMT_HANDLERS[type(statement)](statement, depth))
    return lines


def _line(depth: int, text: str) -> list[str]:
    return [INDENT * depth + text]


def _body(head: str, body: Iterable[ast.Stmt], depth: int) -> list[str]:
    return [*_line(depth, head), *_block(body, depth + 1), *_line(depth, "end")]


def _value(e: ast.Expr) -> str:
    return _expr(e)


def _param(s: ast.Param, d: int) -> list[str]:
    text = f"param {s.name} = {_expr(s.default)}"
    if s.description is not None:
        text += f" {_string(s.description)}"
    if s.range is not None:
        r = s.range
        text += (f" within {'[' if r.low_included else '('}{_at(r.low, _SUM)}, "
                 f"{_at(r.high, _SUM)}"
                 f"{']' if r.high_included else ')'}")
    return _line(d, text)


def _if(s: ast.If, d: int) -> list[str]:
    first, *others = s.branches
    lines = [*_line(d, f"if {_expr(first.condition)}"), *_block(first.body, d + 1)]
    for branch in others:
        lines += [*_line(d, f"elif {_expr(branch.condition)}"), *_block(branch.body, d + 1)]
    if s.orelse is not None:
        lines += [*_line(d, "else"), *_block(s.orelse, d + 1)]
    return [*lines, *_line(d, "end")]


def _budget(s: ast.Budget, d: int) -> list[str]:
    head = f"budget {s.name}" + ("" if s.description is None else f" {_string(s.description)}")
    lines = _line(d, head)
    for c in s.components:
        text = f"{c.name} = type {c.kind} {c.method} {_at(c.value, _SUM)}"
        if c.sensitivity is not None:
            text += f" sensitivity {_at(c.sensitivity, _SUM)}"
        lines += _line(d + 1, text)
    if s.coverage is not None:
        lines += _line(d + 1, f"coverage {_at(s.coverage, _SUM)}")
    if s.trials is not None:
        seed = "" if s.seed is None else f" seed {_at(s.seed, _SUM)}"
        lines += _line(d + 1, f"monte carlo {_at(s.trials, _SUM)}{seed}")
    return [*lines, *_line(d, "end")]


def _report_item(item: ast.ReportItem) -> str:
    text = item.name
    if item.uncertainty is not None:
        text += f" ± {_at(item.uncertainty, _SUM)}"
    return text if item.description is None else f"{text} {_string(item.description)}"


def _guard(guard: ast.Expr | None) -> str:
    return "" if guard is None else f" guard {_at(guard, _SUM)}"


def _move(s: ast.Move, d: int) -> list[str]:
    targets = ", ".join(f"{t.axis} {t.mode} {_expr(t.value)}" for t in s.targets)
    return _line(d, f"move {targets}")


_STMT_HANDLERS: dict[type[Any], Callable[[Any, int], list[str]]] = {
    ast.ProgramHeader: lambda s, d: _line(d, f"program {_string(s.name)}"),
    ast.Param: _param,
    ast.Include: lambda s, d: _line(d, f"include {_string(s.path)}"),
    ast.Procedure: lambda s, d: _body(f"procedure {s.name}({', '.join(s.params)})", s.body, d),
    ast.Return: lambda s, d: _line(d, "return" if s.value is None else
                                   f"return {_expr(s.value)}"),
    ast.Assign: lambda s, d: _line(d, f"{s.name} = {_value(s.value)}"),
    ast.Append: lambda s, d: _line(d, f"append {s.name} {_value(s.value)}"),
    ast.Move: _move,
    ast.Budget: _budget,
    ast.Rotate: lambda s, d: _line(d, f"rotate table {s.mode} {_expr(s.value)}"),
    ast.Home: lambda s, d: _line(d, "home"),
    ast.Lock: lambda s, d: _line(d, f"lock {', '.join(s.axes)}"),
    ast.Unlock: lambda s, d: _line(d, f"unlock {', '.join(s.axes)}"),
    ast.Capture: lambda s, d: _line(d, "capture" if s.region is None else
                                    f"capture in {_expr(s.region)}"),
    ast.ExprStmt: lambda s, d: _line(d, _value(s.value)),
    ast.Repeat: lambda s, d: _body(
        f"repeat {_expr(s.count)}" + ("" if s.var is None else f" as {s.var}"), s.body, d),
    ast.For: lambda s, d: _body(f"for {s.var} in {_expr(s.iterable)}", s.body, d),
    ast.If: _if,
    ast.Report: lambda s, d: _line(d, "report " + ", ".join(_report_item(i) for i in s.items)),
    ast.CheckWithin: lambda s, d: _line(
        d, f"check {s.name} within {_at(s.nominal, _SUM)} ± {_at(s.tolerance, _SUM)}"
           f"{_guard(s.guard)}"),
    ast.CheckBetween: lambda s, d: _line(
        d, f"check {s.name} between {_at(s.low, _SUM)} and {_at(s.high, _SUM)}"
           f"{_guard(s.guard)}"),
    ast.Assert: lambda s, d: _line(d, f"assert {_expr(s.condition)} {_string(s.message)}"),
    ast.SaveCalibration: lambda s, d: _line(
        d, "save calibration " + ", ".join(f"{i.name} {_expr(i.value)}" for i in s.items)),
}


def statement_head(statement: ast.Stmt, width: int = 70) -> str:
    """The first line of a statement as text, shortened to `width` (for progress lines)."""
    first = _STMT_HANDLERS[type(statement)](statement, 0)[0]
    return first if len(first) <= width else first[: width - 1] + "…"
