"""The syntax tree of a measurement program: frozen pydantic nodes.

Every node carries its source span, but spans are kept out of equality and hashing, so
two programs that differ only in layout compare equal (the unparser relies on this).
"""

from __future__ import annotations

from typing import Any, Literal, TypeVar

from pydantic import BaseModel, ConfigDict, Field


class Span(BaseModel):
    """Where a node stands in its file: 1-based lines and columns, end exclusive."""

    model_config = ConfigDict(frozen=True)

    file: str = "<text>"
    line: int = 0
    column: int = 0
    end_line: int = 0
    end_column: int = 0

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}"


NO_SPAN = Span()


class Node(BaseModel):
    """Base of every node. Equality and hash look at the fields other than `span`."""

    model_config = ConfigDict(frozen=True, extra="forbid")

    span: Span = Field(default=NO_SPAN, repr=False)

    def _key(self) -> tuple[Any, ...]:
        return tuple(getattr(self, name) for name in type(self).model_fields if name != "span")

    def __eq__(self, other: object) -> bool:
        return isinstance(other, Node) and type(self) is type(other) and self._key() == other._key()

    def __hash__(self) -> int:
        return hash((type(self).__name__, self._key()))


_N = TypeVar("_N", bound=Node | Span)
_LAYOUTS: dict[type, tuple[tuple[str, ...], dict[str, Any]]] = {}
"""Per node class: its field names in declaration order, and the defaults of the optional."""
_FIELDS_SETS: dict[tuple[type, tuple[str, ...]], set[str]] = {}


def make(cls: type[_N], **given: Any) -> _N:
    """`cls(**given)` without pydantic's validation, for values the parser already made
    of the right types (plain `str`, `float`, tuples of nodes): the parser makes tens of
    thousands of nodes, and validating each would be most of a parse.

    The instance holds what validation would give it: every field in declaration order,
    defaults filled in, `model_fields_set` the given names. That set is shared by every
    node made with the same names (a frozen model never changes it; `model_copy` copies
    it first), which keeps two objects per node away from the garbage collector.
    """
    layout = _LAYOUTS.get(cls)
    if layout is None:
        fields = cls.model_fields
        assert not any(f.default_factory for f in fields.values())  # defaults are shared
        layout = _LAYOUTS[cls] = (tuple(fields), {n: f.default for n, f in fields.items()
                                                  if not f.is_required()})
    names, defaults = layout
    key = (cls, tuple(given))
    fields_set = _FIELDS_SETS.get(key)
    if fields_set is None:
        fields_set = _FIELDS_SETS[key] = set(given)
    if len(given) != len(names):
        given = {**defaults, **given}
    node = object.__new__(cls)
    _set_attribute(node, "__dict__", {name: given[name] for name in names})
    _set_attribute(node, "__pydantic_fields_set__", fields_set)
    _set_attribute(node, "__pydantic_extra__", None)
    _set_attribute(node, "__pydantic_private__", None)
    return node


_set_attribute = object.__setattr__


# ---------------------------------------------------------------- expressions


class Expr(Node):
    pass


class Number(Expr):
    value: float
    unit: str | None = None  # as written: "mm", "um/px"; None for a plain number


class String(Expr):
    value: str


class Bool(Expr):
    value: bool


class Name(Expr):
    id: str


class VectorExpr(Expr):
    items: tuple[Expr, ...]


class ListExpr(Expr):
    items: tuple[Expr, ...]


class RecordField(Node):
    """`name: value` in a record literal."""

    name: str
    value: Expr


class RecordExpr(Expr):
    """`{name: "H1", diameter: d}`: a record the program builds, its fields in order."""

    fields: tuple[RecordField, ...]

    def repeated(self) -> RecordField | None:
        """The first field whose name an earlier field of the record already has."""
        seen: set[str] = set()
        for item in self.fields:
            if item.name in seen:
                return item
            seen.add(item.name)
        return None


UnaryOp = Literal["-", "+", "not"]
BinaryOp = Literal["+", "-", "*", "/", "^", "and", "or", "==", "!=", "<", "<=", ">", ">="]


class Unary(Expr):
    op: UnaryOp
    operand: Expr


class Binary(Expr):
    op: BinaryOp
    left: Expr
    right: Expr


class Attribute(Expr):
    """`target.name`: a vector component or a field of a result."""

    target: Expr
    name: str


class Index(Expr):
    target: Expr
    index: Expr


class Call(Expr):
    func: str
    args: tuple[Expr, ...]


class Reading(Expr):
    """`reading X` (an axis's scale reading, mm) or `reading table` (the angle, deg)."""

    axis: Literal["X", "Y", "Z", "table"]


Axis = Literal["X", "Y", "Z"]

# The machine expressions (`focus`, `edge`, …) are nodes too, each defined in its module of
# rotcal/primitives beside its grammar, type rule and action.


# ---------------------------------------------------------------- statements


class Stmt(Node):
    pass


class ProgramHeader(Stmt):
    name: str


class ParamRange(Node):
    """The values a parameter admits: `within (0 mm, 200 mm)`; `[`/`]` include an end."""

    low: Expr
    high: Expr
    low_included: bool = False
    high_included: bool = False


class Param(Stmt):
    name: str
    default: Expr
    description: str | None = None
    range: ParamRange | None = None


class Include(Stmt):
    path: str


class Procedure(Stmt):
    name: str
    params: tuple[str, ...]
    body: tuple[Stmt, ...]


class Return(Stmt):
    value: Expr | None = None


class Assign(Stmt):
    name: str
    value: Expr


class Append(Stmt):
    name: str
    value: Expr


class MoveTarget(Node):
    axis: Axis
    mode: Literal["to", "by"]
    value: Expr


class Move(Stmt):
    targets: tuple[MoveTarget, ...]


class Rotate(Stmt):
    mode: Literal["to", "by"]
    value: Expr


class Home(Stmt):
    pass


class Lock(Stmt):
    axes: tuple[Axis, ...]


class Unlock(Stmt):
    axes: tuple[Axis, ...]


class Capture(Stmt):
    """`capture [in REGION]`: a frame, saved; with a region, of that window of the sensor."""

    region: Expr | None = None


class ExprStmt(Stmt):
    """A machine expression (rotcal.primitives) or a procedure call whose value is not
    kept."""

    value: Expr


class Repeat(Stmt):
    count: Expr
    var: str | None = None
    body: tuple[Stmt, ...]


class For(Stmt):
    var: str
    iterable: Expr
    body: tuple[Stmt, ...]


class Branch(Node):
    condition: Expr
    body: tuple[Stmt, ...]


class If(Stmt):
    branches: tuple[Branch, ...]  # the `if` and each `elif`, in order
    orelse: tuple[Stmt, ...] | None = None


class ReportItem(Node):
    """`NAME [± UNCERTAINTY] ["description"]` in a `report`: the uncertainty is an expanded
    uncertainty (a quantity) or a budget (its U and k)."""

    name: str
    uncertainty: Expr | None = None
    description: str | None = None


class Report(Stmt):
    items: tuple[ReportItem, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(item.name for item in self.items)


class CheckWithin(Stmt):
    name: str
    nominal: Expr
    tolerance: Expr
    guard: Expr | None = None  # `guard U`: ISO 14253-1 acceptance, the zone narrowed by U


class CheckBetween(Stmt):
    name: str
    low: Expr
    high: Expr
    guard: Expr | None = None


class Assert(Stmt):
    condition: Expr
    message: str


class SaveItem(Node):
    name: str
    value: Expr


class SaveCalibration(Stmt):
    items: tuple[SaveItem, ...]


class BudgetComponent(Node):
    """`name = type A single|mean VALUES` or `name = type B DISTRIBUTION HALF_WIDTH`."""

    name: str
    kind: Literal["A", "B"]
    method: Literal["single", "mean", "uniform", "triangular", "normal"]
    value: Expr
    sensitivity: Expr | None = None


class Budget(Stmt):
    """An uncertainty budget; after it, `name` holds uc, U, k and each component's u."""

    name: str
    description: str | None = None
    components: tuple[BudgetComponent, ...]
    coverage: Expr | None = None
    trials: Expr | None = None
    seed: Expr | None = None


class Program(Node):
    """One parsed file. `includes` are resolved by the loader, not here."""

    statements: tuple[Stmt, ...]

    @property
    def file(self) -> str:
        return self.span.file
