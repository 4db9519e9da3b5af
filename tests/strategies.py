"""Hypothesis strategies for syntax trees of the measurement language."""

from __future__ import annotations

from typing import Any

from hypothesis import strategies as st

from rotcal import ast
from rotcal.primitives.edge import Edge
from rotcal.primitives.focus import AroundHere, Between, Focus
from rotcal.primitives.seek import Seek
from rotcal.primitives.shadow import Shadow
from rotcal.units import UNIT_NAMES

KEYWORDS = frozenset("""
    program param include procedure end return move to by rotate table home lock unlock capture
    focus along within between and captures edge shadow seek until polarity in repeat as for if elif
    else report check assert save calibration or not true false reading vertical horizontal
    rising falling X Y Z""".split())

names = st.from_regex(r"[a-z][a-z0-9_]{0,6}", fullmatch=True).filter(
    lambda n: n not in KEYWORDS and n not in UNIT_NAMES)
units = st.sampled_from([None, "mm", "um", "µm", "deg", "rad", "arcsec", "px", "s",
                         "um/px", "mm/px", "deg/s"])
numbers = st.builds(
    lambda v, u: ast.Number(value=v, unit=u),
    st.floats(min_value=0, max_value=1e12, allow_nan=False, allow_infinity=False), units)
strings = st.text(st.characters(codec="utf-8", exclude_categories=("Cc", "Cs")), max_size=12)
axes = st.sampled_from(["X", "Y", "Z"])
binary_ops = st.sampled_from(["+", "-", "*", "/", "^", "and", "or", "==", "!=", "<", "<=",
                              ">", ">="])


def _extend(children: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    small = st.lists(children, max_size=3).map(tuple)
    return st.one_of(
        st.builds(lambda o, a, b: ast.Binary(op=o, left=a, right=b), binary_ops, children,
                  children),
        st.builds(lambda o, a: ast.Unary(op=o, operand=a), st.sampled_from(["-", "+", "not"]),
                  children),
        st.builds(lambda t, n: ast.Attribute(target=t, name=n), children, names),
        st.builds(lambda t, i: ast.Index(target=t, index=i), children, children),
        st.builds(lambda f, a: ast.Call(func=f, args=a), names, small),
        st.builds(lambda a, b: ast.VectorExpr(items=(a, *b)), children,
                  st.lists(children, min_size=1, max_size=2)),
        st.builds(lambda items: ast.ListExpr(items=items), small),
        _records(children),
    )


def _records(values: st.SearchStrategy[Any]) -> st.SearchStrategy[ast.RecordExpr]:
    """Record literals of one to three fields (a repeated name parses: the checker refuses
    it)."""
    field = st.builds(lambda n, v: ast.RecordField(name=n, value=v), names, values)
    return st.lists(field, min_size=1, max_size=3).map(
        lambda fields: ast.RecordExpr(fields=tuple(fields)))


leaves = st.one_of(
    numbers,
    st.builds(lambda s: ast.String(value=s), strings),
    st.builds(lambda b: ast.Bool(value=b), st.booleans()),
    st.builds(lambda n: ast.Name(id=n), names),
    st.builds(lambda a: ast.Reading(axis=a), st.sampled_from(["X", "Y", "Z", "table"])),
)
expressions = st.recursive(leaves, _extend, max_leaves=12)
records = _records(expressions)
polarities = st.sampled_from([None, "rising", "falling"])
orientations = st.sampled_from(["vertical", "horizontal"])
focus_spans = st.one_of(
    st.builds(lambda h: AroundHere(half_width=h), expressions),
    st.builds(lambda lo, hi: Between(low=lo, high=hi), expressions, expressions))
focus = st.builds(lambda a, w, r, n: Focus(axis=a, within=w, region=r, captures=n), axes,
                  focus_spans, st.none() | expressions, st.none() | expressions)
edge = st.builds(lambda o, p, r: Edge(orientation=o, polarity=p, region=r), orientations,
                 polarities, st.none() | expressions)
shadow = st.builds(lambda r: Shadow(region=r), st.none() | expressions)
seek = st.builds(lambda a, s, o, p, t: Seek(axis=a, step=s, orientation=o, polarity=p,
                                                travel=t),
                 axes, expressions, orientations, polarities, expressions)
values = st.one_of(expressions, focus, edge, shadow, seek)

simple_statements = st.one_of(
    st.builds(lambda n, v: ast.Assign(name=n, value=v), names, values),
    st.builds(lambda n, v: ast.Append(name=n, value=v), names, values),
    st.builds(lambda ts: ast.Move(targets=tuple(ts)), st.lists(
        st.builds(lambda a, m, v: ast.MoveTarget(axis=a, mode=m, value=v), axes,
                  st.sampled_from(["to", "by"]), expressions), min_size=1, max_size=3)),
    st.builds(lambda m, v: ast.Rotate(mode=m, value=v), st.sampled_from(["to", "by"]),
              expressions),
    st.just(ast.Home()),
    st.builds(lambda r: ast.Capture(region=r), st.none() | expressions),
    st.builds(lambda a: ast.Lock(axes=tuple(a)), st.lists(axes, min_size=1, max_size=3)),
    st.builds(lambda a: ast.Unlock(axes=tuple(a)), st.lists(axes, min_size=1, max_size=3)),
    st.builds(lambda v: ast.ExprStmt(value=v), st.one_of(focus, seek, st.builds(
        lambda f, a: ast.Call(func=f, args=tuple(a)), names,
        st.lists(expressions, max_size=2)))),
    st.builds(lambda items: ast.Report(items=tuple(items)), st.lists(
        st.builds(lambda n, u, d: ast.ReportItem(name=n, uncertainty=u, description=d), names,
                  st.none() | expressions, st.none() | strings), min_size=1, max_size=3)),
    st.builds(lambda n, a, b, g: ast.CheckWithin(name=n, nominal=a, tolerance=b, guard=g),
              names, expressions, expressions, st.none() | expressions),
    st.builds(lambda n, a, b, g: ast.CheckBetween(name=n, low=a, high=b, guard=g), names,
              expressions, expressions, st.none() | expressions),
    st.builds(lambda c, m: ast.Assert(condition=c, message=m), expressions, strings),
    st.builds(lambda items: ast.SaveCalibration(items=tuple(items)), st.lists(
        st.builds(lambda n, v: ast.SaveItem(name=n, value=v), names, expressions),
        min_size=1, max_size=2)),
    st.builds(lambda v: ast.Return(value=v), st.none() | values),
    st.builds(
        lambda n, d, cs, k, trials, seed: ast.Budget(
            name=n, description=d, components=tuple(cs), coverage=k, trials=trials,
            seed=None if trials is None else seed),
        names, st.none() | strings,
        st.lists(st.builds(
            lambda n, kind, v, sens, i: ast.BudgetComponent(
                name=n, kind=kind, method=("single", "mean")[i % 2] if kind == "A" else
                ("uniform", "triangular", "normal")[i % 3], value=v, sensitivity=sens),
            names, st.sampled_from(["A", "B"]), expressions, st.none() | expressions,
            st.integers(0, 5)), max_size=3),
        st.none() | expressions, st.none() | expressions, st.none() | expressions),
)


def _blocks(inner: st.SearchStrategy[Any]) -> st.SearchStrategy[Any]:
    body = st.lists(inner, max_size=3).map(tuple)
    return st.one_of(
        st.builds(lambda c, v, b: ast.Repeat(count=c, var=v, body=b), expressions,
                  st.none() | names, body),
        st.builds(lambda v, i, b: ast.For(var=v, iterable=i, body=b), names, expressions, body),
        st.builds(lambda bs, e: ast.If(branches=tuple(bs), orelse=e), st.lists(
            st.builds(lambda c, b: ast.Branch(condition=c, body=b), expressions, body),
            min_size=1, max_size=2), st.none() | body),
    )


statements = st.recursive(simple_statements, _blocks, max_leaves=8)
top_level = st.one_of(
    statements,
    st.builds(lambda n: ast.ProgramHeader(name=n), strings),
    st.builds(lambda n, d, s, r: ast.Param(name=n, default=d, description=s, range=r), names,
              expressions, st.none() | strings, st.none() | st.builds(
                  lambda lo, hi, a, b: ast.ParamRange(low=lo, high=hi, low_included=a,
                                                      high_included=b),
                  expressions, expressions, st.booleans(), st.booleans())),
    st.builds(lambda p: ast.Include(path=p), strings),
    st.builds(lambda n, ps, b: ast.Procedure(name=n, params=tuple(ps), body=tuple(b)), names,
              st.lists(names, max_size=3), st.lists(statements, max_size=3)),
)
programs = st.builds(lambda ss: ast.Program(statements=tuple(ss)),
                     st.lists(top_level, max_size=6))


@st.composite
def windows_in(draw: st.DrawFn, rows: int, columns: int) -> tuple[int, int, int, int]:
    """A window inside a sensor of `rows` × `columns` px: (u0, v0, width, height)."""
    u0, v0 = draw(st.integers(0, columns - 1)), draw(st.integers(0, rows - 1))
    return u0, v0, draw(st.integers(1, columns - u0)), draw(st.integers(1, rows - v0))


@st.composite
def sensor_windows(draw: st.DrawFn, max_side: int = 64
                   ) -> tuple[tuple[int, int], tuple[int, int, int, int]]:
    """A sensor (rows, columns) and a window inside it, (u0, v0, width, height) px."""
    rows, columns = draw(st.integers(1, max_side)), draw(st.integers(1, max_side))
    return (rows, columns), draw(windows_in(rows, columns))
