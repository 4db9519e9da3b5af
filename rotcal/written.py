"""The unit a program wrote an expression's figures in, read from its syntax tree.

A check's figures are shown in the unit its tolerance is written in (`± 10 um`: µm), and a
reported uncertainty in the unit its expression names (`± length_um`: µm). Values are held
in base units, so that unit is only in the text: a number's unit, a name's unit suffix, a
parameter's default. This reads it, and says None where the text does not tell; the caller
passes over a unit of another dimension than the value's.
"""

from __future__ import annotations

from collections.abc import Callable

from rotcal import ast
from rotcal.units import suffix_unit

ParamDefault = Callable[[str], ast.Expr | None]
"""The default of the program parameter a name stands for, or None (a variable, say)."""

_SAME_UNIT_CALLS = frozenset({"abs", "min", "max", "mean", "sum", "round"})


def written_unit(expr: ast.Expr, param_default: ParamDefault) -> str | None:
    """The unit `expr` is written in: a number's (`10 um`), a name's suffix (`U_um`), a
    parameter's default's (`tolerance` of `param tolerance = 10 um`), a record's name
    suffix for its fields (`length_um.U`), through signs, scaling by a plain number
    (`2 * u_um`), sums, lists and the functions that keep their argument's unit."""
    if isinstance(expr, ast.Number):
        return expr.unit
    if isinstance(expr, ast.Name):
        suffix = suffix_unit(expr.id)
        if suffix is not None:
            return suffix
        default = param_default(expr.id)
        return None if default is None else written_unit(default, param_default)
    if isinstance(expr, ast.Attribute):
        return suffix_unit(expr.name) or written_unit(expr.target, param_default)
    if isinstance(expr, ast.Unary):
        return written_unit(expr.operand, param_default)
    if isinstance(expr, ast.Binary):
        return _binary_unit(expr, param_default)
    if isinstance(expr, ast.VectorExpr | ast.ListExpr):
        return _first_unit(expr.items, param_default)
    if isinstance(expr, ast.Call) and expr.func in _SAME_UNIT_CALLS:
        return _first_unit(expr.args[:1], param_default)
    return None


def _binary_unit(expr: ast.Binary, param_default: ParamDefault) -> str | None:
    if expr.op in ("+", "-"):
        return _first_unit((expr.left, expr.right), param_default)
    if expr.op in ("*", "/") and _plain_number(expr.right):
        return written_unit(expr.left, param_default)
    if expr.op == "*" and _plain_number(expr.left):
        return written_unit(expr.right, param_default)
    return None


def _plain_number(expr: ast.Expr) -> bool:
    return isinstance(expr, ast.Number) and expr.unit is None


def _first_unit(items: tuple[ast.Expr, ...], param_default: ParamDefault) -> str | None:
    for item in items:
        unit = written_unit(item, param_default)
        if unit is not None:
            return unit
    return None
