"""What a machine expression registers: one class that holds its whole definition.

A machine expression (an image primitive: `edge vertical in R`, `focus along X within
± 1 mm`, …) is defined once, by a `Primitive` in its own module of this package, listed in
`registry.PRIMITIVES`. Like a template engine's extension or a plan engine's registered
command, it carries everything the core needs of it:

- `node`: its syntax-tree node (a frozen pydantic node, as rotcal.ast's are);
- `grammar`: its lark rules, the first named `name`, composed into the language at load;
  `build` makes its node from that rule's parts, `parts` the values of its other rules;
- `type_of`: its static type rule, through what the checker offers (`TypeContext`);
- `run`: its action, through what the interpreter offers (`RunContext`): moves and
  captures of the run's own (journaled, lock-checked), images measured by `Vision`;
- `unparse`: its text again, through an `Unparser`;
- `statement`: whether it may stand on a line of its own, its value unused;
- `uses_machine`: whether a run of it needs a machine (rotcal.walk).

The core (syntax, check, evaluate, interpreter, unparse, walk) dispatches through the
registry and names no primitive. Errors of an action are `LocatedError`s at its span.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Mapping
from types import MappingProxyType
from typing import Any, Generic, Protocol, TypeVar

from rotcal import ast
from rotcal import types as t
from rotcal.diagnostics import LocatedError
from rotcal.machine import Frame, LensData, Window
from rotcal.units import Dimension, Quantity
from rotcal.values import Value, kind_of
from rotcal.vision.contracts import Vision
from rotcal.vision.types import Polarity, Region

Builder = Callable[[ast.Span, list[Any]], Any]
"""A grammar rule's value from its span and its parts (tokens as text, punctuation gone)."""


class TypeContext(Protocol):
    """What a type rule may ask of the checker, at the point of the program checked."""

    def type_of(self, expr: ast.Expr) -> t.Type: ...

    def expect_dim(self, expr: ast.Expr, dim: Dimension, what: str) -> None:
        """An error unless `expr` may be a quantity of `dim` (`what` names it)."""
        ...

    def axis_free(self, axis: str, span: ast.Span, doing: str) -> None:
        """An error where `axis` is known to be locked here ("unlock it before {doing}")."""
        ...

    def constant(self, expr: ast.Expr) -> Quantity | None:
        """`expr`'s value when it is a constant quantity (literals and parameters)."""
        ...

    def error(self, message: str, span: ast.Span) -> None: ...


class RunContext(Protocol):
    """What an action may ask of the run: no machine but through these, so every move is
    lock-checked and journaled, and no image code but `vision`'s."""

    @property
    def vision(self) -> Vision: ...

    @property
    def lens(self) -> LensData:
        """The camera's lens data (machine.lens_data)."""
        ...

    @property
    def sensor(self) -> tuple[int, int]:
        """(rows, columns) of the camera's whole sensor (machine.Camera.shape)."""
        ...

    @property
    def last_image(self) -> str | None:
        """Where the last frame taken was saved in the run record (None if it was not)."""
        ...

    def evaluate(self, expr: ast.Expr) -> Value: ...

    def length(self, expr: ast.Expr, what: str) -> float:
        """`expr` as a length, mm (an error at `expr` otherwise)."""
        ...

    def reading(self, axis: str) -> float:
        """The axis's scale reading, mm."""
        ...

    def is_locked(self, axis: str) -> bool: ...

    def move(self, axis: str, position_mm: float, span: ast.Span) -> None:
        """Move one axis, journaled at `span` (an error if it is locked)."""
        ...

    def grab(self, span: ast.Span, save: bool, window: Window | None = None) -> Frame:
        """A frame from the camera (of `window` only, if given), journaled at `span` with
        the window it is; saved as an image if `save`."""
        ...

    @property
    def last_frame(self) -> Frame | None:
        """The last frame taken (None before the first)."""
        ...

    def keep(self, frame: Frame) -> str:
        """Save `frame` as an image of the run record; it becomes the `last_image`."""
        ...

    def log(self, event: str, span: ast.Span, **fields: Any) -> None:
        """A journal line for something done at `span`."""
        ...


class Unparser(Protocol):
    """A sub-expression as text, for a primitive's `unparse`."""

    def expr(self, e: ast.Expr) -> str:
        """As the grammar's `expr` admits it."""
        ...

    def sum(self, e: ast.Expr) -> str:
        """As the grammar's `sum` admits it (parenthesised when it binds more loosely)."""
        ...


N = TypeVar("N", bound=ast.Expr)


class Primitive(ABC, Generic[N]):
    """One machine expression: its node, grammar, type rule, action and unparser."""

    node: type[N]
    name: str
    """Its grammar rule, which `grammar` defines first."""
    grammar: str
    statement: bool = False
    uses_machine: bool = True
    terminals: Mapping[str, str] = MappingProxyType({})
    """Terminals its grammar declares whose text its node keeps, each in a user's words
    (for syntax errors: "expected an axis (X, Y or Z)")."""

    def parts(self) -> Mapping[str, Builder]:
        """Its grammar's other rules and what each makes (none unless it says)."""
        return {}

    @abstractmethod
    def build(self, span: ast.Span, parts: list[Any]) -> N:
        """Its node from its rule's span and parts, made with `ast.make`."""

    @abstractmethod
    def type_of(self, node: N, check: TypeContext) -> t.Type:
        """Its static type; errors found on the way go to `check.error`."""

    @abstractmethod
    def run(self, node: N, run: RunContext) -> Value:
        """Do it; its value."""

    @abstractmethod
    def unparse(self, node: N, text: Unparser) -> str:
        """Its program text, which parses back to `node`."""


# ---------------------------------------------------------------- shared pieces
# What several primitives do alike: measure the last frame; and `polarity` and
# `in REGION`, rules of the language's grammar (grammar/mprog.lark) that several use:
# their checks, values and text are here, once. A region is in the full sensor's pixels,
# whatever window the frame it is measured on was read out of (docs/language.md,
# "Windows").


def measured_frame(run: RunContext, what: str, span: ast.Span) -> Frame:
    """The last frame taken, for `what` to measure."""
    if run.last_frame is None:
        raise LocatedError(f"no image yet: 'capture' (or focus, or seek) before '{what}'",
                           span)
    return run.last_frame


def _region_words(region: Region) -> str:
    return f"u {region.u0}..{region.u1}, v {region.v0}..{region.v1} px"


def window_of(region: Region, sensor: tuple[int, int], span: ast.Span) -> Window:
    """`in REGION` as the window of the sensor (rows, columns) a camera reads out; an error
    at `span` where the region reaches outside the sensor."""
    rows, columns = sensor
    if not (region.u1 <= columns and region.v1 <= rows):
        raise LocatedError(f"the region {_region_words(region)} reaches outside the "
                           f"{columns} x {rows} px sensor", span)
    return Window(region.u0, region.v0, region.u1 - region.u0, region.v1 - region.v0, sensor)


def in_frame(frame: Frame, region: Region | None, what: str, span: ast.Span) -> Region | None:
    """`in REGION` (full-sensor px) in the pixels of `frame`, which may be a window of the
    sensor; an error at `span` where the region reaches outside what the frame holds."""
    if region is None:
        return None
    window = frame.sensor_window
    rows, columns = window.sensor
    if not (region.u1 <= columns and region.v1 <= rows):
        raise LocatedError(f"{what}: the region {_region_words(region)} reaches outside "
                           f"the {columns} x {rows} px sensor", span)
    if not (window.u0 <= region.u0 and region.u1 <= window.u1
            and window.v0 <= region.v0 and region.v1 <= window.v1):
        raise LocatedError(
            f"{what}: the region {_region_words(region)} reaches outside the last frame, "
            f"read out of the window u {window.u0}..{window.u1}, v {window.v0}..{window.v1} "
            "px: capture the whole frame, or in a region that holds this one, first", span)
    return in_window(region, window)


def in_window(region: Region, window: Window) -> Region:
    """A region of the sensor (inside `window`) in the pixels of the window's frame."""
    return Region(region.u0 - window.u0, region.v0 - window.v0,
                  region.u1 - window.u0, region.v1 - window.v0)


def check_region(check: TypeContext, region: ast.Expr | None) -> None:
    """`in REGION`: a region, if given."""
    if region is None:
        return
    ty = check.type_of(region)
    if not isinstance(ty, t.RegionT | t.Unknown):
        check.error(f"'in' takes a region(u0, v0, u1, v1), not {ty.describe()}", region.span)


def region_of(run: RunContext, region: ast.Expr | None) -> Region | None:
    """`in REGION` at run time: the region, if given."""
    return None if region is None else region_value(run, region)


def region_value(run: RunContext, region: ast.Expr) -> Region:
    """A region expression's value (an error at it for any other value)."""
    value = run.evaluate(region)
    if not isinstance(value, Region):
        raise LocatedError(f"a region is made with region(u0, v0, u1, v1), not "
                           f"{kind_of(value)}", region.span)
    return value


def region_text(text: Unparser, region: ast.Expr | None) -> str:
    return "" if region is None else f" in {text.expr(region)}"


def polarity_text(polarity: Polarity | None) -> str:
    return "" if polarity is None else f" polarity {polarity}"
