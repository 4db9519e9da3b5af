"""Static checks: every mistake in a program at once, each with its position.

What is checked before anything moves: undefined names, wrong arity, unit mismatches where
units are known, unknown axes, moves of an axis locked at that point (where the lock state is
known), literal targets beyond the travel limits, duplicate parameters, includes (missing,
cyclic, outside the folder), `--set` values of the wrong dimension; and warnings for values
computed and never used. A program with an error never starts a run.
"""

from __future__ import annotations

import difflib
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from rotcal import ast
from rotcal import types as t
from rotcal.builtins import BUILTINS, RUNTIME_FUNCTIONS, SignatureError
from rotcal.diagnostics import (
    Diagnostic,
    LocatedError,
    RotcalSyntaxError,
    Severity,
    call_chain,
)
from rotcal.evaluate import Evaluator
from rotcal.loader import ProgramUnit
from rotcal.machine import AxisLimits
from rotcal.primitives import registry as primitives
from rotcal.primitives.base import check_region
from rotcal.syntax import parse_expression
from rotcal.units import (
    ANGLE,
    DIMENSIONLESS,
    LENGTH,
    UNIT_NAMES,
    Dimension,
    DimensionError,
    Quantity,
    add_dimension,
    display_unit,
    in_unit,
    lookup_unit,
    power_dimension,
    suffix_mismatch,
)
from rotcal.values import RECORD_KIND, Record, Value, Vector, repeated_field
from rotcal.vision.types import Region
from rotcal.walk import calls_in, names_read

AXES = ("X", "Y", "Z")
MAX_CHECKED_CALL_DEPTH = 32
MAX_CHECKED_SIGNATURES = 4096
FUNCTION_NAMES = frozenset(BUILTINS) | frozenset(RUNTIME_FUNCTIONS)


@dataclass
class CheckedProgram:
    """A program that passed its checks, ready for the interpreter."""

    unit: ProgramUnit
    name: str
    params: dict[str, Value]  # as used: defaults, then --set
    procedures: dict[str, ast.Procedure]


@dataclass
class CheckResult:
    program: CheckedProgram | None
    diagnostics: list[Diagnostic]
    definitions: list[Definition] = field(default_factory=list)
    """Every variable given a value, where and with what type (for an editor)."""

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.diagnostics if d.is_error]


def value_type(value: Value) -> t.Type:
    """The static type of a run-time value (for parameters)."""
    if isinstance(value, bool):
        return t.BOOL
    if isinstance(value, Quantity):
        return t.QuantityT(value.dim)
    if isinstance(value, Vector):
        return t.VectorT(value.dim)
    if isinstance(value, str):
        return t.STRING
    if isinstance(value, tuple):
        item: t.Type = value_type(value[0]) if value else t.UNKNOWN
        for v in value[1:]:
            item = t.join(item, value_type(v))
        return t.ListT(item)
    if isinstance(value, Region):
        return t.REGION
    assert isinstance(value, Record)
    if value.kind == RECORD_KIND:  # a parameter's default may be a record literal
        return t.RecordT(value.kind, tuple((k, value_type(v)) for k, v in value.fields.items()))
    return t.UNKNOWN


# ---------------------------------------------------------------- constants


class NotConstant(Exception):
    pass


class _ConstantActions:
    """Actions for constant folding: anything that touches the machine is not a constant."""

    def reading(self, node: ast.Reading) -> Value:
        raise NotConstant

    def primitive(self, node: ast.Expr) -> Value:
        raise NotConstant

    def call_procedure(self, node: ast.Call, args: list[Value]) -> Value:
        raise NotConstant

    def call_runtime(self, node: ast.Call, args: list[Value]) -> Value:
        raise NotConstant


def constant_value(expr: ast.Expr, params: Mapping[str, Value]) -> Value:
    """`expr` evaluated from literals and parameters; NotConstant when it needs more."""

    def lookup(name: ast.Name) -> Value:
        if name.id in params:
            return params[name.id]
        raise NotConstant

    return Evaluator(lookup, _ConstantActions())(expr)


@dataclass(frozen=True)
class Admitted:
    """A parameter's declared range; an end is included when `[` or `]` says so."""

    low: Quantity
    high: Quantity
    low_included: bool
    high_included: bool

    def contains(self, value: Value) -> bool:
        if not isinstance(value, Quantity) or value.dim != self.low.dim:
            return False
        above = value.value >= self.low.value if self.low_included else (
            value.value > self.low.value)
        below = value.value <= self.high.value if self.high_included else (
            value.value < self.high.value)
        return above and below

    def __str__(self) -> str:
        return (f"{'[' if self.low_included else '('}{self.low}, {self.high}"
                f"{']' if self.high_included else ')'}")


def _count(value: Value) -> int | None:
    """A vector's number of components (a `--set` must match the default's)."""
    return len(value.values) if isinstance(value, Vector) else None


# ---------------------------------------------------------------- environments


@dataclass(eq=False)
class Definition:
    name: str
    span: ast.Span
    kind: str  # "param", "var", "loop"
    used: bool = False
    type: t.Type | None = None  # what a variable is given here (for an editor's hover)


@dataclass
class Symbol:
    type: t.Type
    definitions: frozenset[Definition]
    kind: str


LockState = dict[str, "tuple[bool, ast.Span] | None"]  # None: not known here


@dataclass
class Env:
    symbols: dict[str, Symbol]
    locks: LockState
    procedure: ast.Procedure | None = None
    rebound: set[str] = field(default_factory=set)  # names bound since this copy was made

    def copy(self) -> Env:
        return Env(dict(self.symbols), dict(self.locks), self.procedure)

    def bind(self, name: str, symbol: Symbol) -> None:
        self.symbols[name] = symbol
        self.rebound.add(name)


def _join_into(c: _Checker, env: Env, paths: list[Env], loop_var: str | None = None) -> None:
    """Make `env` what is known after control reaches one point from any of `paths`.

    Paths start as copies of `env`, so only the names a path rebound need joining. A name
    that holds a quantity of one dimension on one path and of another on another is an
    error: no later use could be checked, and a path not taken in a run would go unseen.
    """
    for name in sorted(set().union(*(p.rebound for p in paths))):
        known = [s for s in (p.symbols.get(name) for p in paths) if s is not None]
        if name != loop_var:  # a loop's own variable may take another unit in another loop
            _dimension_conflict(c, name, known)
        ty = known[0].type
        for s in known[1:]:
            ty = t.join(ty, s.type)
        defs = frozenset().union(*(s.definitions for s in known))
        env.bind(name, Symbol(ty, defs, known[0].kind))
    env.locks = _join_locks([p.locks for p in paths])


def _dimension_conflict(c: _Checker, name: str, symbols: list[Symbol]) -> None:
    first: dict[Dimension, Symbol] = {}
    for symbol in symbols:
        dim = _quantity_dim(symbol.type)
        if dim is not None:
            first.setdefault(dim, symbol)
    if len(first) < 2:
        return
    (dim_a, _), (dim_b, other) = list(first.items())[:2]
    where = max((d.span for d in other.definitions), key=lambda s: (s.line, s.column))
    c.error(f"'{name}' is {in_unit(dim_b)} here but {in_unit(dim_a)} on another path",
            where)


# ---------------------------------------------------------------- the checker


@dataclass
class _Checker:
    unit: ProgramUnit
    limits: Mapping[str, AxisLimits] | None
    diagnostics: list[Diagnostic] = field(default_factory=list)
    params: dict[str, Value] = field(default_factory=dict)
    param_spans: dict[str, ast.Span] = field(default_factory=dict)
    procedures: dict[str, ast.Procedure] = field(default_factory=dict)
    definitions: list[Definition] = field(default_factory=list)
    unknown_params: dict[str, ast.Span] = field(default_factory=dict)  # defaults that failed
    overrides: dict[str, str] = field(default_factory=dict)  # --set values not yet applied
    calls: list[tuple[str, ast.Span]] = field(default_factory=list)
    """The procedure calls whose bodies are being checked now, outermost first."""
    returns: list[list[t.Type]] = field(default_factory=list)  # per body being checked
    signatures: dict[tuple[Any, ...], t.Type] = field(default_factory=dict)
    """A procedure's result for argument types and lock state already checked."""
    reported: set[tuple[str, str, ast.Span]] = field(default_factory=set)
    lock_effects: dict[tuple[str, tuple[bool | None, ...]], LockState] = field(
        default_factory=dict)
    saturated: bool = False  # MAX_CHECKED_SIGNATURES reached

    def error(self, message: str, span: ast.Span) -> None:
        self._diagnose("error", message, span)

    def warning(self, message: str, span: ast.Span) -> None:
        if not self.calls:  # a body checked for one call adds no warnings of its own
            self._diagnose("warning", message, span)

    def _diagnose(self, severity: Severity, message: str, span: ast.Span) -> None:
        """One diagnostic per message and place: a body checked for several calls reports a
        mistake once, naming the first call chain that shows it."""
        key = (severity, message, span)
        if key in self.reported:
            return
        self.reported.add(key)
        if self.calls:
            message += " (" + call_chain(self.calls) + ")"
        self.diagnostics.append(Diagnostic(severity, message, span))

    # --- the walk over statements
    def run(self, overrides: Mapping[str, str]) -> str:
        name = self._header()
        self.overrides = dict(overrides)
        self._collect(self.unit.root)
        for name in self.overrides:
            hint = _suggest(name, self.params)
            self.error(f"--set {name}: the program has no parameter '{name}'{hint}",
                       ast.Span(file="--set", line=1, column=1))
        env = Env({}, {axis: (False, ast.NO_SPAN) for axis in AXES})
        for pname, value in self.params.items():
            d = Definition(pname, self.param_spans[pname], "param", used=True)
            env.symbols[pname] = Symbol(value_type(value), frozenset([d]), "param")
        for pname, span in self.unknown_params.items():
            env.symbols[pname] = Symbol(t.UNKNOWN, frozenset([Definition(pname, span, "param",
                                                                         used=True)]), "param")
        for procedure in self.procedures.values():
            self._procedure_body(procedure, env)
        self.block(self.unit.root.statements, env)
        for d in self.definitions:
            if d.kind == "var" and not d.used:
                self.warning(f"'{d.name}' is given a value that is never used", d.span)
        return name

    def _header(self) -> str:
        headers = [s for s in self.unit.root.statements if isinstance(s, ast.ProgramHeader)]
        for extra in headers[1:]:
            self.error("a program has one 'program' line", extra.span)
        for program in self.unit.included.values():
            for s in program.statements:
                if isinstance(s, ast.ProgramHeader):
                    self.error("an included file has no 'program' line of its own", s.span)
        if headers and self.unit.root.statements[0] is not headers[0]:
            self.error("the 'program' line comes first", headers[0].span)
        return headers[0].name if headers else self.unit.root_path.stem

    def _collect(self, program: ast.Program) -> None:
        """Parameters and procedures, in order, through includes (they are hoisted)."""
        for s in program.statements:
            if isinstance(s, ast.Param):
                self._param(s)
            elif isinstance(s, ast.Procedure):
                self._declare_procedure(s)
            elif isinstance(s, ast.Include):
                included = self.unit.include_of(s)
                if included is not None:
                    self._collect(included)

    def _param(self, s: ast.Param) -> None:
        if s.name in self.param_spans:
            self.error(f"parameter '{s.name}' is already declared at "
                       f"{self.param_spans[s.name]}", s.span)
            return
        if s.name in FUNCTION_NAMES:
            self.error(f"'{s.name}' is the name of a function", s.span)
        try:
            value = constant_value(s.default, self.params)
        except NotConstant:
            self.error(f"the default of parameter '{s.name}' must be a constant: numbers "
                       "with units and earlier parameters", s.default.span)
            self.unknown_params[s.name] = s.span
            return
        except LocatedError as exc:
            self.error(exc.message, exc.span)
            self.unknown_params[s.name] = s.span
            return
        admits = self._admitted(s, value)
        if s.name in self.overrides:
            # the default is not used: a derived one (`span = W / 2 - 6.5 mm`) that a --set
            # of W took out of range may be replaced by a --set of its own
            text = self.overrides.pop(s.name)
            given = self._override(s.name, text, value)
            if given is not None and admits is not None and not admits.contains(given):
                self.error(f"--set {s.name}={text}: '{s.name}' admits {admits}, not {given}",
                           ast.Span(file="--set", line=1, column=1))
            elif given is not None:
                value = given
        elif admits is not None and not admits.contains(value):
            self.error(f"the default of '{s.name}', {value}, is outside its range {admits}",
                       s.default.span)
        self.params[s.name] = value
        self.param_spans[s.name] = s.span

    def _admitted(self, s: ast.Param, default: Value) -> Admitted | None:
        """The range a parameter declares (`within (0 mm, 200 mm)`), its ends constants of
        the default's dimension; None when it declares none, or one that cannot be used."""
        if s.range is None:
            return None
        if not isinstance(default, Quantity):
            self.error(f"a range bounds a number or quantity; '{s.name}' is "
                       f"{_describe_value(default)}", s.range.span)
            return None
        ends = []
        for end in (s.range.low, s.range.high):
            try:
                q = constant_value(end, self.params)
            except (NotConstant, LocatedError):
                self.error("a range's ends must be constants: numbers with units and earlier "
                           "parameters", end.span)
                return None
            if not isinstance(q, Quantity) or q.dim != default.dim:
                self.error(f"'{s.name}' is {in_unit(default.dim)} but this end of its range "
                           f"is {_describe_value(q)}", end.span)
                return None
            ends.append(q)
        low, high = ends
        if low.value > high.value:
            self.error(f"the range's low end {low} is above its high end {high}",
                       s.range.low.span)
            return None
        return Admitted(low, high, s.range.low_included, s.range.high_included)

    def _declare_procedure(self, s: ast.Procedure) -> None:
        if s.name in FUNCTION_NAMES:
            self.error(f"'{s.name}' is a built-in function; choose another name", s.span)
        elif s.name in self.procedures:
            self.error(f"procedure '{s.name}' is already defined at "
                       f"{self.procedures[s.name].span}", s.span)
        else:
            self.procedures[s.name] = s
        seen: set[str] = set()
        for p in s.params:
            if p in seen:
                self.error(f"procedure '{s.name}' names its parameter '{p}' twice", s.span)
            seen.add(p)

    def _override(self, name: str, text: str, default: Value) -> Value | None:
        """A `--set` value in place of the default, if it is a constant of the same shape
        (kind, dimension, component count); None, with an error, if not.

        Applied as the parameter is declared, so later defaults (`span = W / 2 - 6.5 mm`)
        follow it."""
        span = ast.Span(file="--set", line=1, column=1)
        try:
            value = constant_value(parse_expression(text, f"--set {name}"), self.params)
        except RotcalSyntaxError as exc:
            self.error(f"--set {name}={text}: {exc.diagnostic.message}", span)
            return None
        except (NotConstant, LocatedError):
            self.error(f"--set {name}={text}: the value must be a constant, e.g. 20.0012mm",
                       span)
            return None
        if value_type(value) != value_type(default):
            self.error(f"--set {name}={text}: the parameter is {_describe_value(default)}, "
                       f"the value is {_describe_value(value)}", span)
            return None
        if _count(value) != _count(default):
            self.error(f"--set {name}={text}: the parameter has {_count(default)} "
                       f"components, the value {_count(value)}", span)
            return None
        return value

    def _procedure_body(self, procedure: ast.Procedure, outer: Env) -> None:
        env = Env({n: s for n, s in outer.symbols.items() if s.kind == "param"},
                  {axis: None for axis in AXES}, procedure)
        for p in procedure.params:
            env.symbols[p] = Symbol(t.UNKNOWN, frozenset([Definition(p, procedure.span, "loop")]),
                                    "var")
        self.block(procedure.body, env)

    def call(self, procedure: ast.Procedure, args: list[t.Type], span: ast.Span,
             env: Env) -> t.Type:
        """Check `procedure`'s body for this call's argument types and lock state; its result.

        Each distinct signature is checked once; a recursive call, or one deeper than
        MAX_CHECKED_CALL_DEPTH, is taken as returning what cannot be known."""
        key = (procedure.name, tuple(args), _lock_key(env.locks))
        if key in self.signatures:
            return self.signatures[key]
        if len(self.calls) >= MAX_CHECKED_CALL_DEPTH:
            return t.UNKNOWN
        if len(self.signatures) >= MAX_CHECKED_SIGNATURES:
            if not self.saturated:  # said once, at the call where it happened
                self.saturated = True
                self.diagnostics.append(Diagnostic(
                    "warning", f"more than {MAX_CHECKED_SIGNATURES} distinct procedure calls: "
                    "further ones are checked on their own only, and at run time", span))
            return t.UNKNOWN
        self.signatures[key] = t.UNKNOWN  # while its own body is checked (recursion)
        inner = Env({n: s for n, s in env.symbols.items() if s.kind == "param"},
                    dict(env.locks), procedure)
        for name, ty in zip(procedure.params, args, strict=False):
            self.check_suffix(name, ty, span)
            inner.symbols[name] = Symbol(ty, frozenset([Definition(name, span, "loop")]), "var")
        self.calls.append((procedure.name, span))
        self.returns.append([])
        try:
            self.block(procedure.body, inner)
        finally:
            self.calls.pop()
            returned = self.returns.pop()
        result: t.Type = t.NOTHING
        if returned:
            result = returned[0]
            for ty in returned[1:]:
                result = t.join(result, ty)
        self.signatures[key] = result
        return result

    def block(self, statements: Iterable[ast.Stmt], env: Env) -> Env:
        for statement in statements:
            handler = _STATEMENT_CHECKS[type(statement)]
            handler(self, statement, env)
        return env

    def nested_block(self, statements: tuple[ast.Stmt, ...], env: Env) -> Env:
        for s in statements:
            if isinstance(s, ast.Param | ast.Procedure | ast.Include | ast.ProgramHeader):
                word = {ast.Param: "a parameter", ast.Procedure: "a procedure",
                        ast.Include: "an include", ast.ProgramHeader: "the 'program' line"}
                self.error(f"{word[type(s)]} belongs at the top level of a file, not inside a "
                           "block", s.span)
        return self.block(statements, env)

    # --- definitions and uses
    def define(self, name: str, ty: t.Type, span: ast.Span, env: Env, kind: str = "var") -> None:
        if name in self.params:
            self.error(f"'{name}' is a parameter and cannot be given a new value", span)
            return
        if name in self.procedures or name in FUNCTION_NAMES:
            self.error(f"'{name}' is the name of a function", span)
            return
        self.check_suffix(name, ty, span)
        d = Definition(name, span, kind, type=ty)
        if not self.calls:  # a body checked for one call repeats the generic pass's names
            self.definitions.append(d)
        env.bind(name, Symbol(ty, frozenset([d]), "var"))

    def check_suffix(self, name: str, ty: t.Type, span: ast.Span) -> None:
        """A name ending in a unit (`_um`, `_deg`) holds values of that unit's dimension."""
        dim = _quantity_dim(ty)
        problem = None if dim is None else suffix_mismatch(name, dim)
        if problem is not None:
            self.error(problem, span)

    def use(self, name: str, span: ast.Span, env: Env) -> t.Type:
        symbol = env.symbols.get(name)
        if symbol is None and name in self.procedures:
            params = ", ".join(self.procedures[name].params)
            self.error(f"'{name}' is a procedure, not a value; call it: {name}({params})", span)
            return t.UNKNOWN
        if symbol is None and name in UNIT_NAMES:
            self.error(f"'{name}' is a unit, not a value; write a ratio unit without spaces, "
                       "e.g. um/px", span)
            return t.UNKNOWN
        if symbol is None:
            hint = _suggest(name, [*env.symbols, *self.params])
            where = " in this procedure" if env.procedure else ""
            self.error(f"'{name}' is not defined{where}{hint}", span)
            return t.UNKNOWN
        for d in symbol.definitions:
            d.used = True
        return symbol.type

    # --- expressions
    def type_of(self, expr: ast.Expr, env: Env) -> t.Type:
        return _EXPRESSION_TYPES[type(expr)](self, expr, env)

    def expect_dim(self, expr: ast.Expr, env: Env, dim: Dimension, what: str) -> None:
        ty = self.type_of(expr, env)
        wanted = t.QuantityT(dim).describe()
        if isinstance(ty, t.QuantityT):
            if ty.dim is not None and ty.dim != dim:
                self.error(f"{what} must be {wanted}, not {ty.describe()}", expr.span)
        elif not isinstance(ty, t.Unknown):
            self.error(f"{what} must be {wanted}, not {ty.describe()}", expr.span)

    def expect(self, expr: ast.Expr, env: Env, kind: type[t.Type], what: str) -> t.Type:
        ty = self.type_of(expr, env)
        if not isinstance(ty, kind | t.Unknown):
            self.error(f"{what} must be {kind().describe()}, not {ty.describe()}", expr.span)
        return ty

    def check_axis_free(self, axis: str, span: ast.Span, env: Env, doing: str) -> None:
        state = env.locks.get(axis)
        if state is not None and state[0]:
            self.error(f"axis {axis} is locked here (locked at line {state[1].line}); unlock it "
                       f"before {doing}", span)

    def lock_effect(self, statements: Iterable[ast.Stmt], locks: LockState,
                    visiting: frozenset[str] = frozenset()) -> LockState:
        """The lock state after `statements`, for procedures and loops."""
        state = dict(locks)
        for s in statements:
            if isinstance(s, ast.Lock | ast.Unlock):
                for axis in s.axes:
                    state[axis] = (isinstance(s, ast.Lock), s.span)
            elif isinstance(s, ast.If):
                paths = [self.lock_effect(b.body, state, visiting) for b in s.branches]
                paths.append(self.lock_effect(s.orelse or (), state, visiting))
                state = _join_locks(paths)
            elif isinstance(s, ast.Repeat | ast.For):
                state = _join_locks([state, self.lock_effect(s.body, state, visiting)])
            for call in calls_in(s) if not isinstance(s, ast.If | ast.Repeat | ast.For) else []:
                if call.func in self.procedures and call.func not in visiting:
                    state = self.call_lock_effect(call.func, state, visiting)
        return state

    def call_lock_effect(self, name: str, locks: LockState,
                         visiting: frozenset[str] = frozenset()) -> LockState:
        """The lock state after a call of procedure `name`, once per entry state: a tree of
        calls is walked in time linear in its procedures, not in its paths."""
        key = (name, _lock_key(locks))
        if key not in self.lock_effects:
            self.lock_effects[key] = self.lock_effect(self.procedures[name].body, locks,
                                                      visiting | {name})
        return dict(self.lock_effects[key])


def _lock_key(locks: LockState) -> tuple[bool | None, ...]:
    """What a lock state says, without where each lock was set."""
    return tuple(None if state is None else state[0] for state in (locks.get(a) for a in AXES))


def _quantity_dim(ty: t.Type) -> Dimension | None:
    """The known dimension of a quantity, a vector, or the items of a list of them."""
    while isinstance(ty, t.ListT):
        ty = ty.item
    return ty.dim if isinstance(ty, t.QuantityT | t.VectorT) else None


def _join_locks(paths: list[LockState]) -> LockState:
    out: LockState = {}
    for axis in AXES:
        states = [p.get(axis) for p in paths]
        first = states[0]
        same = all(s is not None and first is not None and s[0] == first[0] for s in states)
        out[axis] = first if same else None
    return out


def _suggest(name: str, candidates: Iterable[str]) -> str:
    close = difflib.get_close_matches(name, list(candidates), n=1)
    return f"; did you mean '{close[0]}'?" if close else ""


def _describe_value(value: Value) -> str:
    return value_type(value).describe()


# ---------------------------------------------------------------- statement checks


StatementCheck = Callable[[_Checker, Any, Env], None]


def _check_include(c: _Checker, s: ast.Include, env: Env) -> None:
    included = c.unit.include_of(s)
    if included is not None:
        c.block(included.statements, env)


def _check_return(c: _Checker, s: ast.Return, env: Env) -> None:
    if env.procedure is None:
        c.error("'return' belongs inside a procedure", s.span)
    returned = t.NOTHING if s.value is None else c.type_of(s.value, env)
    if s.value is not None and isinstance(returned, t.NothingT):
        c.error("this procedure returns no value", s.value.span)
    if c.returns:
        c.returns[-1].append(returned)


def _check_assign(c: _Checker, s: ast.Assign, env: Env) -> None:
    ty = c.type_of(s.value, env)
    if isinstance(ty, t.NothingT):
        c.error("this procedure returns no value", s.value.span)
    c.define(s.name, ty, s.span, env)


def _check_append(c: _Checker, s: ast.Append, env: Env) -> None:
    if s.name in c.params:
        c.error(f"'{s.name}' is a parameter and cannot be given a new value", s.span)
    current = c.use(s.name, s.span, env)
    item = c.type_of(s.value, env)
    if isinstance(current, t.Unknown):
        return
    if not isinstance(current, t.ListT):
        c.error(f"'append' adds to a list; '{s.name}' is {current.describe()}", s.span)
        return
    differ = t.clash(current.item, item)
    if differ is not None and differ.in_unit:
        c.error(f"cannot append {differ.second} to a list of {differ.first}", s.value.span)
    elif differ is not None:
        c.error(f"cannot append {differ.second} to a list holding {differ.first}", s.value.span)
    c.check_suffix(s.name, item, s.value.span)
    env.bind(s.name, Symbol(t.join(current, t.ListT(item)), env.symbols[s.name].definitions,
                            "var"))


def _check_move(c: _Checker, s: ast.Move, env: Env) -> None:
    seen: set[str] = set()
    for target in s.targets:
        if target.axis in seen:
            c.error(f"axis {target.axis} appears twice in one move", target.span)
        seen.add(target.axis)
        c.expect_dim(target.value, env, LENGTH, f"a move of {target.axis}")
        c.check_axis_free(target.axis, target.span, env, "moving it")
        if target.mode == "to":
            _check_limit(c, target)


def _check_limit(c: _Checker, target: ast.MoveTarget) -> None:
    if c.limits is None or target.axis not in c.limits:
        return
    try:
        value = constant_value(target.value, c.params)
    except (NotConstant, LocatedError):
        return
    if not isinstance(value, Quantity) or value.dim != LENGTH:
        return
    limits = c.limits[target.axis]
    if not limits.contains(value.value):
        c.error(f"{target.axis} to {value.value:g} mm is outside the travel of {target.axis} "
                f"({limits.lower_mm:g} mm to {limits.upper_mm:g} mm)", target.value.span)


def _check_rotate(c: _Checker, s: ast.Rotate, env: Env) -> None:
    c.expect_dim(s.value, env, ANGLE, "a table rotation")


def _check_home(c: _Checker, s: ast.Home, env: Env) -> None:
    for axis in AXES:
        c.check_axis_free(axis, s.span, env, "homing")


def _check_lock(c: _Checker, s: ast.Lock | ast.Unlock, env: Env) -> None:
    for axis in s.axes:
        env.locks[axis] = (isinstance(s, ast.Lock), s.span)


def _check_capture(c: _Checker, s: ast.Capture, env: Env) -> None:
    check_region(_TypeScope(c, env), s.region)


def _check_expr_stmt(c: _Checker, s: ast.ExprStmt, env: Env) -> None:
    c.type_of(s.value, env)
    if isinstance(s.value, ast.Call) and s.value.func in BUILTINS:
        c.warning(f"the value of {s.value.func}() is never used", s.span)


def _loop(c: _Checker, body: tuple[ast.Stmt, ...], env: Env,
          bind: Callable[[Env], None], var: str | None) -> None:
    entry = env.copy()
    entry.locks.update(_join_locks([env.locks, c.lock_effect(body, env.locks)]))
    inner = entry.copy()
    bind(inner)
    c.nested_block(body, inner)
    carried = names_read(body)
    for name in carried:
        symbol = inner.symbols.get(name)
        for d in symbol.definitions if symbol else []:
            d.used = True  # read again by the next iteration
    _join_into(c, env, [env.copy(), inner], loop_var=var)


def _check_repeat(c: _Checker, s: ast.Repeat, env: Env) -> None:
    c.expect_dim(s.count, env, DIMENSIONLESS, "the repeat count")
    count = _constant(c, s.count)
    if count is not None and count.dim.is_dimensionless and (
            not float(count.value).is_integer() or count.value < 0):
        c.error(f"the repeat count must be a whole number, not {count}", s.count.span)
    var = s.var

    def bind(inner: Env) -> None:
        if var is not None:
            c.define(var, t.NUMBER, s.span, inner, kind="loop")

    _loop(c, s.body, env, bind, var)


def _check_for(c: _Checker, s: ast.For, env: Env) -> None:
    ty = c.expect(s.iterable, env, t.ListT, "what 'for' runs over")
    item = ty.item if isinstance(ty, t.ListT) else t.UNKNOWN
    _loop(c, s.body, env, lambda inner: c.define(s.var, item, s.span, inner, kind="loop"),
          s.var)


def _check_if(c: _Checker, s: ast.If, env: Env) -> None:
    paths = []
    for branch in s.branches:
        c.expect(branch.condition, env, t.BoolT, "a condition")
        paths.append(c.nested_block(branch.body, env.copy()))
    paths.append(c.nested_block(s.orelse or (), env.copy()))
    _join_into(c, env, paths)


def _check_report(c: _Checker, s: ast.Report, env: Env) -> None:
    for item in s.items:
        ty = c.use(item.name, item.span, env)
        if item.uncertainty is None:
            continue
        if isinstance(ty, t.ListT):
            ty = ty.item
        if isinstance(ty, t.QuantityT | t.VectorT | t.Unknown):
            dim = None if isinstance(ty, t.Unknown) else ty.dim
            _check_expanded(c, item.uncertainty, env, item.name, dim, "uncertainty")
        else:
            c.error(f"only a quantity carries an uncertainty; '{item.name}' is "
                    f"{ty.describe()}", item.uncertainty.span)


def _named_quantity(c: _Checker, name: str, span: ast.Span, env: Env) -> Dimension | None:
    ty = c.use(name, span, env)
    if isinstance(ty, t.QuantityT):
        return ty.dim
    if not isinstance(ty, t.Unknown):
        c.error(f"'check' compares a quantity; '{name}' is {ty.describe()}", span)
    return None


def _check_bounds(c: _Checker, name: str, span: ast.Span, env: Env,
                  bounds: tuple[ast.Expr, ...]) -> Dimension | None:
    """The value and every limit (nominal, tolerance) share one dimension; the value's, if
    known."""
    dim = _named_quantity(c, name, span, env)
    first = None if dim is None else (dim, f"'{name}' is")
    for bound in bounds:
        ty = c.type_of(bound, env)
        if not isinstance(ty, t.QuantityT | t.Unknown):
            c.error(f"a limit must be a quantity, not {ty.describe()}", bound.span)
        if not isinstance(ty, t.QuantityT) or ty.dim is None:
            continue
        if first is None:
            first = (ty.dim, "the first limit is")
        elif ty.dim != first[0]:
            c.error(f"{first[1]} {in_unit(first[0])} but this limit is {in_unit(ty.dim)}",
                    bound.span)
    return dim


def _constant(c: _Checker, expr: ast.Expr) -> Quantity | None:
    try:
        value = constant_value(expr, c.params)
    except (NotConstant, LocatedError):
        return None
    return value if isinstance(value, Quantity) else None


def _check_within(c: _Checker, s: ast.CheckWithin, env: Env) -> None:
    dim = _check_bounds(c, s.name, s.span, env, (s.nominal, s.tolerance))
    tolerance = _constant(c, s.tolerance)
    if tolerance is not None and tolerance.value < 0:
        c.error(f"a tolerance must be positive, not {tolerance}", s.tolerance.span)
    if s.guard is not None:
        _check_expanded(c, s.guard, env, s.name, dim, "guard band")


def _check_between(c: _Checker, s: ast.CheckBetween, env: Env) -> None:
    dim = _check_bounds(c, s.name, s.span, env, (s.low, s.high))
    low, high = _constant(c, s.low), _constant(c, s.high)
    if low is not None and high is not None and low.dim == high.dim and low.value > high.value:
        c.error(f"the low limit {low} is above the high limit {high}", s.low.span)
    if s.guard is not None:
        _check_expanded(c, s.guard, env, s.name, dim, "guard band")


def _check_expanded(c: _Checker, expr: ast.Expr, env: Env, name: str, dim: Dimension | None,
                    noun: str) -> None:
    """A guard band or a reported uncertainty: a quantity of `name`'s dimension, or a budget
    (whose U it takes), and not negative."""
    ty = c.type_of(expr, env)
    if isinstance(ty, t.RecordT) and ty.kind == "budget":
        ty = ty.field("U") or t.UNKNOWN
    article = "an" if noun[0] in "aeiou" else "a"
    if isinstance(ty, t.QuantityT):
        if dim is not None and ty.dim is not None and ty.dim != dim:
            c.error(f"'{name}' is {t.QuantityT(dim).describe()} but its {noun} is "
                    f"{ty.describe()}", expr.span)
    elif not isinstance(ty, t.Unknown):
        c.error(f"{article} {noun} must be a quantity or a budget, not {ty.describe()}",
                expr.span)
    value = _constant(c, expr)
    if value is not None and value.value < 0:
        c.error(f"{article} {noun} cannot be negative ({value})", expr.span)


def _check_assert(c: _Checker, s: ast.Assert, env: Env) -> None:
    c.expect(s.condition, env, t.BoolT, "an assertion")


_SAVE_SHAPES = {"origin": t.VectorT(LENGTH), "direction": t.VectorT(DIMENSIONLESS)}


def _check_save(c: _Checker, s: ast.SaveCalibration, env: Env) -> None:
    seen: set[str] = set()
    for item in s.items:
        if item.name in seen:
            c.error(f"'{item.name}' is saved twice", item.span)
        seen.add(item.name)
        ty = c.type_of(item.value, env)
        want = _SAVE_SHAPES.get(item.name)
        if want is None:
            c.check_suffix(item.name, ty, item.span)
        if want is None or isinstance(ty, t.Unknown):
            continue
        if not isinstance(ty, t.VectorT) or (ty.dim is not None and ty.dim != want.dim):
            c.error(f"a calibration's {item.name} is {want.describe()}, not {ty.describe()}",
                    item.value.span)


def _component_dim(c: _Checker, comp: ast.BudgetComponent, env: Env) -> Dimension | None:
    """The dimension of a component's input (its values or its half-width)."""
    if comp.kind == "A":
        ty = c.expect(comp.value, env, t.ListT, f"type A '{comp.name}'")
        item = ty.item if isinstance(ty, t.ListT) else t.UNKNOWN
        if isinstance(item, t.QuantityT):
            return item.dim
        if not isinstance(item, t.Unknown):
            c.error(f"type A '{comp.name}' needs a list of quantities, not of "
                    f"{item.describe()}s", comp.value.span)
        return None
    ty = c.type_of(comp.value, env)
    if isinstance(ty, t.QuantityT):
        return ty.dim
    if not isinstance(ty, t.Unknown):
        c.error(f"type B '{comp.name}' needs a half-width, not {ty.describe()}",
                comp.value.span)
    return None


def _check_budget(c: _Checker, s: ast.Budget, env: Env) -> None:
    if not s.components:
        c.error(f"budget '{s.name}' has no components", s.span)
    output: tuple[Dimension, str] | None = None
    fields: list[tuple[str, t.Type]] = []
    for comp in s.components:
        if comp.name in dict(fields) or comp.name in BUDGET_FIELDS:
            c.error(f"budget '{s.name}' already has a '{comp.name}'", comp.span)
        dim = _component_dim(c, comp, env)
        fields.append((comp.name, t.QuantityT(dim)))
        sensitivity: Dimension | None = DIMENSIONLESS
        if comp.sensitivity is not None:
            ty = c.type_of(comp.sensitivity, env)
            if not isinstance(ty, t.QuantityT | t.Unknown):
                c.error(f"a sensitivity is a number or quantity, not {ty.describe()}",
                        comp.sensitivity.span)
            sensitivity = ty.dim if isinstance(ty, t.QuantityT) else None
        if dim is None or sensitivity is None:
            continue
        contribution = dim * sensitivity
        if output is None:
            output = (contribution, comp.name)
        elif output[0] != contribution:
            c.error(f"'{comp.name}' contributes {display_unit(contribution)} but "
                    f"'{output[1]}' contributes {display_unit(output[0])}", comp.span)
    for what, expr in (("coverage factor", s.coverage), ("number of trials", s.trials),
                       ("seed", s.seed)):
        if expr is not None:
            c.expect_dim(expr, env, DIMENSIONLESS, f"the {what}")
    result = t.QuantityT(None if output is None else output[0])
    c.check_suffix(s.name, result, s.span)  # `budget length_um` is of a length
    names = ["uc", "U", *(["uc_mc", "low_mc", "high_mc"] if s.trials is not None else [])]
    c.define(s.name, t.RecordT("budget", (*((n, result) for n in names), ("k", t.NUMBER),
                                          *fields)), s.span, env)


BUDGET_FIELDS = frozenset({"uc", "U", "k", "uc_mc", "low_mc", "high_mc"})


def _ignore(c: _Checker, s: ast.Stmt, env: Env) -> None:
    """Handled before the walk (header, parameters, procedures) or nothing to check."""


_STATEMENT_CHECKS: dict[type[Any], StatementCheck] = {
    ast.ProgramHeader: _ignore,
    ast.Param: _ignore,
    ast.Procedure: _ignore,
    ast.Capture: _check_capture,
    ast.Include: _check_include,
    ast.Return: _check_return,
    ast.Assign: _check_assign,
    ast.Append: _check_append,
    ast.Move: _check_move,
    ast.Rotate: _check_rotate,
    ast.Home: _check_home,
    ast.Lock: _check_lock,
    ast.Unlock: _check_lock,
    ast.ExprStmt: _check_expr_stmt,
    ast.Repeat: _check_repeat,
    ast.For: _check_for,
    ast.If: _check_if,
    ast.Report: _check_report,
    ast.CheckWithin: _check_within,
    ast.CheckBetween: _check_between,
    ast.Assert: _check_assert,
    ast.SaveCalibration: _check_save,
    ast.Budget: _check_budget,
}


# ---------------------------------------------------------------- expression types


ExpressionType = Callable[[_Checker, Any, Env], t.Type]


def _binary_type(c: _Checker, e: ast.Binary, env: Env) -> t.Type:
    left, right = c.type_of(e.left, env), c.type_of(e.right, env)
    if e.op in ("and", "or"):
        for side, ty in ((e.left, left), (e.right, right)):
            if not isinstance(ty, t.BoolT | t.Unknown):
                c.error(f"'{e.op}' joins truth values, not {ty.describe()}", side.span)
        return t.BOOL
    try:
        return _arithmetic(e, left, right)
    except (DimensionError, SignatureError) as exc:
        c.error(str(exc), e.span)
        return t.UNKNOWN


def _arithmetic(e: ast.Binary, a: t.Type, b: t.Type) -> t.Type:
    op = e.op
    if isinstance(a, t.Unknown) or isinstance(b, t.Unknown):
        return t.BOOL if op in ("==", "!=", "<", "<=", ">", ">=") else t.UNKNOWN
    if op in ("==", "!="):
        if isinstance(a, t.QuantityT | t.VectorT) and type(a) is type(b):
            _same(a.dim, b.dim, "compare")
        elif type(a) is not type(b):
            raise SignatureError(f"cannot compare {a.describe()} with {b.describe()}")
        differ = t.clash(a, b) if isinstance(a, t.ListT) else None
        if differ is not None:
            raise SignatureError(f"cannot compare a list of {differ.first} with one of "
                                 f"{differ.second}")
        return t.BOOL
    if op in ("<", "<=", ">", ">="):
        if not (isinstance(a, t.QuantityT) and isinstance(b, t.QuantityT)):
            raise SignatureError(f"cannot order {a.describe()} and {b.describe()}")
        _same(a.dim, b.dim, "compare")
        return t.BOOL
    if op in ("+", "-"):
        if isinstance(a, t.StringT) and isinstance(b, t.StringT) and op == "+":
            return t.STRING
        if type(a) is type(b) and isinstance(a, t.QuantityT | t.VectorT):
            dim = _same(a.dim, b.dim, op)  # type: ignore[attr-defined]
            return type(a)(dim)
        verb = "add" if op == "+" else "subtract"
        raise SignatureError(f"cannot {verb} {a.describe()} and {b.describe()}")
    if op == "^":
        if not isinstance(a, t.QuantityT) or not isinstance(b, t.QuantityT):
            raise SignatureError(f"'^' raises a quantity to a number, not {a.describe()} to "
                                 f"{b.describe()}")
        if b.dim is not None and not b.dim.is_dimensionless:
            raise SignatureError(f"an exponent must be a plain number, not {b.describe()}")
        if a.dim is None or a.dim.is_dimensionless:
            return a
        exponent = _literal_number(e.right)
        return t.QuantityT(None if exponent is None else power_dimension(a.dim, exponent))
    return _product(op, a, b)


def _product(op: str, a: t.Type, b: t.Type) -> t.Type:
    word = "multiply" if op == "*" else "divide"
    if isinstance(a, t.QuantityT) and isinstance(b, t.QuantityT):
        return t.QuantityT(_combine(op, a.dim, b.dim))
    if isinstance(a, t.VectorT) and isinstance(b, t.QuantityT):
        return t.VectorT(_combine(op, a.dim, b.dim))
    if op == "*" and isinstance(a, t.QuantityT) and isinstance(b, t.VectorT):
        return t.VectorT(_combine(op, a.dim, b.dim))
    raise SignatureError(f"cannot {word} {a.describe()} by {b.describe()}")


def _combine(op: str, a: Dimension | None, b: Dimension | None) -> Dimension | None:
    if a is None or b is None:
        return None
    return a * b if op == "*" else a / b


def _same(a: Dimension | None, b: Dimension | None, op: str) -> Dimension | None:
    if a is None or b is None:
        return None
    return add_dimension(a, b, op)


def _literal_number(e: ast.Expr) -> float | None:
    if isinstance(e, ast.Number) and e.unit is None:
        return e.value
    if isinstance(e, ast.Unary) and e.op == "-":
        inner = _literal_number(e.operand)
        return None if inner is None else -inner
    return None


def _unary_type(c: _Checker, e: ast.Unary, env: Env) -> t.Type:
    ty = c.type_of(e.operand, env)
    if e.op == "not":
        if not isinstance(ty, t.BoolT | t.Unknown):
            c.error(f"'not' takes a truth value, not {ty.describe()}", e.span)
        return t.BOOL
    if not isinstance(ty, t.QuantityT | t.VectorT | t.Unknown):
        c.error(f"'{e.op}' takes a quantity, not {ty.describe()}", e.span)
        return t.UNKNOWN
    return ty


def _vector_type(c: _Checker, e: ast.VectorExpr, env: Env) -> t.Type:
    dims: set[Dimension] = set()
    unknown = False
    for item in e.items:
        ty = c.type_of(item, env)
        if isinstance(ty, t.QuantityT) and ty.dim is not None:
            dims.add(ty.dim)
        elif isinstance(ty, t.QuantityT | t.Unknown):
            unknown = True
        else:
            c.error(f"a vector's components are quantities, not {ty.describe()}", item.span)
    if len(e.items) != 3:
        c.error(f"a vector has three components (x, y, z), not {len(e.items)}", e.span)
    if len(dims) > 1:
        units = " and ".join(sorted(display_unit(d) for d in dims))
        c.error(f"a vector's components share one unit, not {units}", e.span)
        return t.VectorT(None)
    return t.VectorT(None if unknown or not dims else dims.pop())


def _list_type(c: _Checker, e: ast.ListExpr, env: Env) -> t.Type:
    item: t.Type = t.UNKNOWN
    differ: t.Clash | None = None
    for i, x in enumerate(e.items):
        ty = c.type_of(x, env)
        differ = differ or t.clash(item, ty)
        item = ty if i == 0 else t.join(item, ty)
    if differ is not None and differ.in_unit:
        units = " and ".join(sorted((differ.first, differ.second)))
        c.error(f"a list's items share one unit, not {units}", e.span)
    elif differ is not None:
        c.error(f"a list's items are of one kind, not {differ.first} and {differ.second}", e.span)
    return t.ListT(item)


def _record_type(c: _Checker, e: ast.RecordExpr, env: Env) -> t.Type:
    fields = [(f.name, c.type_of(f.value, env)) for f in e.fields]
    repeated = e.repeated()
    if repeated is not None:
        c.error(repeated_field(repeated.name), repeated.span)
        return t.UNKNOWN
    for (_, ty), f in zip(fields, e.fields, strict=True):
        if isinstance(ty, t.NothingT):
            c.error("this procedure returns no value", f.value.span)
    return t.RecordT(RECORD_KIND, tuple(fields))


def _attribute_type(c: _Checker, e: ast.Attribute, env: Env) -> t.Type:
    target = c.type_of(e.target, env)
    if isinstance(target, t.VectorT):
        if e.name in ("x", "y", "z"):
            return t.QuantityT(target.dim)
        c.error(f"a vector has components .x, .y and .z, not .{e.name}", e.span)
    elif isinstance(target, t.RecordT):
        ty = target.field(e.name)
        if ty is not None:
            return ty
        if target.open:
            return t.UNKNOWN
        known = ", ".join(f".{k}" for k, _ in target.fields)
        c.error(f"{target.describe()} has no field .{e.name} (it has {known})", e.span)
    elif not isinstance(target, t.Unknown):
        c.error(f"{target.describe()} has no fields", e.span)
    return t.UNKNOWN


def _index_type(c: _Checker, e: ast.Index, env: Env) -> t.Type:
    target = c.type_of(e.target, env)
    c.expect_dim(e.index, env, DIMENSIONLESS, "an index")
    if isinstance(target, t.ListT):
        return target.item
    if isinstance(target, t.VectorT):
        return t.QuantityT(target.dim)
    if not isinstance(target, t.Unknown):
        c.error(f"cannot index {target.describe()}", e.span)
    return t.UNKNOWN


def _call_type(c: _Checker, e: ast.Call, env: Env) -> t.Type:
    args = [c.type_of(a, env) for a in e.args]
    builtin = BUILTINS.get(e.func)
    if builtin is not None:
        n = len(args)
        if n < builtin.min_args or (builtin.max_args is not None and n > builtin.max_args):
            c.error(f"{e.func}() takes {_arity(builtin.min_args, builtin.max_args)}, "
                    f"not {n}: {builtin.signature}", e.span)
            return t.UNKNOWN
        try:
            return builtin.type_rule(args)
        except (SignatureError, DimensionError) as exc:
            c.error(str(exc), e.span)
            return t.UNKNOWN
    runtime = RUNTIME_FUNCTIONS.get(e.func)
    if runtime is not None:
        if not runtime.min_args <= len(args) <= runtime.max_args:
            c.error(f"{e.func}() takes {_arity(runtime.min_args, runtime.max_args)}, not "
                    f"{len(args)}: {runtime.signature}", e.span)
            return t.UNKNOWN
        try:
            return runtime.type_rule(args)
        except SignatureError as exc:
            c.error(str(exc), e.span)
            return t.UNKNOWN
    procedure = c.procedures.get(e.func)
    if procedure is None:
        hint = _suggest(e.func, [*BUILTINS, *RUNTIME_FUNCTIONS, *c.procedures])
        c.error(f"unknown function or procedure '{e.func}'{hint}", e.span)
        return t.UNKNOWN
    if len(args) != len(procedure.params):
        c.error(f"procedure '{e.func}' takes {_arity(len(procedure.params))}, not "
                f"{len(args)}", e.span)
        return t.UNKNOWN
    result = c.call(procedure, args, e.span, env)
    env.locks.update(c.call_lock_effect(e.func, env.locks))
    return result


def _arity(low: int, high: int | None = -1) -> str:
    if high == -1 or high == low:
        return f"{low} argument{'s' if low != 1 else ''}"
    if high is None:
        return f"at least {low} argument{'s' if low != 1 else ''}"
    return f"{low} to {high} arguments"


def _reading_type(c: _Checker, e: ast.Reading, env: Env) -> t.Type:
    return t.ANGLE_T if e.axis == "table" else t.LENGTH_T


@dataclass(frozen=True)
class _TypeScope:
    """What a primitive's type rule may ask (primitives.base.TypeContext): the checker at
    one point of the program."""

    checker: _Checker
    env: Env

    def type_of(self, expr: ast.Expr) -> t.Type:
        return self.checker.type_of(expr, self.env)

    def expect_dim(self, expr: ast.Expr, dim: Dimension, what: str) -> None:
        self.checker.expect_dim(expr, self.env, dim, what)

    def axis_free(self, axis: str, span: ast.Span, doing: str) -> None:
        self.checker.check_axis_free(axis, span, self.env, doing)

    def constant(self, expr: ast.Expr) -> Quantity | None:
        return _constant(self.checker, expr)

    def error(self, message: str, span: ast.Span) -> None:
        self.checker.error(message, span)


def _primitive_type(c: _Checker, e: ast.Expr, env: Env) -> t.Type:
    return primitives.primitive_of(e).type_of(e, _TypeScope(c, env))


def _number_type(c: _Checker, e: ast.Number, env: Env) -> t.Type:
    if e.unit is None:
        return t.NUMBER
    try:
        return t.QuantityT(lookup_unit(e.unit).dimension)
    except DimensionError as exc:
        c.error(str(exc), e.span)
        return t.QuantityT(None)


_EXPRESSION_TYPES: dict[type[Any], ExpressionType] = {
    ast.Number: _number_type,
    ast.String: lambda c, e, env: t.STRING,
    ast.Bool: lambda c, e, env: t.BOOL,
    ast.Name: lambda c, e, env: c.use(e.id, e.span, env),
    ast.VectorExpr: _vector_type,
    ast.ListExpr: _list_type,
    ast.RecordExpr: _record_type,
    ast.Unary: _unary_type,
    ast.Binary: _binary_type,
    ast.Attribute: _attribute_type,
    ast.Index: _index_type,
    ast.Call: _call_type,
    ast.Reading: _reading_type,
    **dict.fromkeys(primitives.NODES, _primitive_type),
}


# ---------------------------------------------------------------- entry point


def _include_anchors(unit: ProgramUnit) -> dict[str, tuple[tuple[int, int], ...]]:
    """Where each file's text stands in the program: the chain of include positions."""
    anchors: dict[str, tuple[tuple[int, int], ...]] = {unit.root.span.file: ()}
    pending = [unit.root]
    while pending:
        program = pending.pop()
        for s in program.statements:
            included = unit.include_of(s) if isinstance(s, ast.Include) else None
            if included is not None and included.span.file not in anchors:
                anchors[included.span.file] = (*anchors[program.span.file],
                                               (s.span.line, s.span.column))
                pending.append(included)
    return anchors


def check(unit: ProgramUnit, overrides: Mapping[str, str] | None = None,
          limits: Mapping[str, AxisLimits] | None = None) -> CheckResult:
    """Check a loaded program; `overrides` are `--set` texts, `limits` the machine's travel."""
    checker = _Checker(unit, limits)
    try:
        name = checker.run(overrides or {})
    except RecursionError:  # deep expressions inside deep chains of checked calls
        checker.error("the program nests procedure calls and expressions too deeply to be "
                      "checked; split deep expressions or call chains", unit.root.span)
        name = unit.root_path.stem
    anchors = _include_anchors(unit)

    def program_order(d: Diagnostic) -> tuple[tuple[int, int], ...]:
        return (*anchors.get(d.span.file, ()), (d.span.line, d.span.column))

    diagnostics = sorted(checker.diagnostics, key=program_order)
    if any(d.is_error for d in diagnostics):
        return CheckResult(None, diagnostics, checker.definitions)
    program = CheckedProgram(unit, name, dict(checker.params), dict(checker.procedures))
    return CheckResult(program, diagnostics, checker.definitions)
