"""The unit a program wrote an expression's figures in."""

from __future__ import annotations

import pytest

from rotcal import ast
from rotcal.syntax import parse, parse_expression
from rotcal.written import written_unit

PARAMS = parse("""\
param tol = 10 um "a literal"
param twice = 2 * tol "scaled by a plain number"
param guess = (204.8 mm, 278.5 mm, -10.3 mm) "a vector"
param n = 4 "a plain number"
""")
DEFAULTS = {s.name: s.default for s in PARAMS.statements if isinstance(s, ast.Param)}


@pytest.mark.parametrize(("text", "unit"), [
    ("10 um", "um"), ("0.2 deg", "deg"), ("1.15 um/px", "um/px"), ("3", None),
    ("U_um", "um"), ("length_um.U", "um"), ("fit.u_slope_deg", "deg"),
    ("tol", "um"), ("twice", "um"), ("guess.x", "mm"), ("n", None),
    ("-tol", "um"), ("tol / 2", "um"), ("3 * tol", "um"), ("tol * n", None),
    ("tol + 1 mm", "um"), ("x + 1 mm", "mm"), ("abs(tol)", "um"), ("max([e, 2 mm])", "mm"),
    ("sqrt(tol ^ 2)", None), ("x", None), ("e.offset", None),
])
def test_the_written_unit(text: str, unit: str | None) -> None:
    assert written_unit(parse_expression(text), DEFAULTS.get) == unit


def test_a_local_variable_hides_a_parameter_of_its_name() -> None:
    expr = parse_expression("tol")
    assert written_unit(expr, lambda name: None if name == "tol" else DEFAULTS.get(name)) is None
