"""`focus along X within ± 0.5 mm [in REGION] [captures N]`: move one axis to best focus;
its value is that position, fitted on the axis's own scale (docs/vision.md, "Autofocus").

With a region, the camera reads out only the window about it (`focus_window`): the region
itself, its edges rounded out to FOCUS_WINDOW_STEP_PX. No margin is added for the focus
measure's Gaussian and Laplacian: the measure cuts the region out first and reflects at its
border (vision.focus_measures), so it reads no pixel outside the region, and a window's
focus curve is the whole frame's to the bit (docs/language.md, "Windows")."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy.typing as npt

from rotcal import ast
from rotcal import types as t
from rotcal.diagnostics import LocatedError
from rotcal.machine import Window
from rotcal.primitives.base import (
    Builder,
    Primitive,
    RunContext,
    TypeContext,
    Unparser,
    check_region,
    in_window,
    region_text,
    region_value,
    window_of,
)
from rotcal.units import DIMENSIONLESS, LENGTH, Quantity
from rotcal.values import Value
from rotcal.vision.types import DEFAULT_FOCUS_CAPTURES, MIN_FOCUS_CAPTURES, Region, VisionError


class AroundHere(ast.Node):
    """`± HALF_WIDTH`: a span centred on the axis's reading when the statement starts."""

    half_width: ast.Expr


class Between(ast.Node):
    low: ast.Expr
    high: ast.Expr


class Focus(ast.Expr):
    """`focus along X within ± 0.5 mm`: ends at best focus; its value is that reading."""

    axis: ast.Axis
    within: AroundHere | Between
    region: ast.Expr | None = None
    captures: ast.Expr | None = None  # `captures N`: how many images the search may take


def _enough_captures(count: Quantity) -> bool:
    return (count.dim.is_dimensionless and float(count.value).is_integer()
            and count.value >= MIN_FOCUS_CAPTURES)


def _captures_message(count: Value) -> str:
    return (f"a focus's capture count must be a whole number of at least "
            f"{MIN_FOCUS_CAPTURES}, not {count}")


FOCUS_WINDOW_STEP_PX = 8
"""A focus window's edges lie on multiples of 8 px (or on the sensor's edges): the steps in
which industrial cameras commonly set OffsetX, Width, OffsetY and Height (the IMX252's
width goes in 8 or 16 px, its height in 4, docs/virtual-machine.md); a driver whose device
steps coarser reads the window about it and cuts it out (docs/drivers.md)."""


def focus_window(region: Region, sensor: tuple[int, int], span: ast.Span) -> Window:
    """The window a focus in `region` reads out: the region rounded out to the steps."""
    return window_of(region, sensor, span).aligned(FOCUS_WINDOW_STEP_PX)


class _AxisStage:
    """One axis and the camera (reading `window` only, if given), as the autofocus search
    sees them; every action journaled."""

    def __init__(self, run: RunContext, axis: str, span: ast.Span,
                 window: Window | None) -> None:
        self.run, self.axis, self.span, self.window = run, axis, span, window

    def move_to(self, position_mm: float) -> float:
        self.run.move(self.axis, position_mm, self.span)
        return self.run.reading(self.axis)

    def capture(self) -> npt.NDArray[Any]:
        return self.run.grab(self.span, save=False, window=self.window).pixels


class FocusPrimitive(Primitive[Focus]):
    node = Focus
    name = "focus"
    grammar = '''focus: "focus" "along" AXIS "within" focus_span [in_region] [focus_captures]
focus_captures: "captures" expr
focus_span: PLUSMINUS sum               -> around_here
          | "between" sum "and" sum     -> between'''
    statement = True

    def parts(self) -> Mapping[str, Builder]:
        return {
            "focus_captures": lambda span, c: c[0],
            "around_here": lambda span, c: ast.make(AroundHere, half_width=c[1], span=span),
            "between": lambda span, c: ast.make(Between, low=c[0], high=c[1], span=span),
        }

    def build(self, span: ast.Span, parts: list[Any]) -> Focus:
        axis, within, region, captures = parts
        return ast.make(Focus, axis=str(axis), within=within, region=region,
                        captures=captures, span=span)

    def type_of(self, node: Focus, check: TypeContext) -> t.Type:
        check.axis_free(node.axis, node.span, "focusing along it")
        if isinstance(node.within, AroundHere):
            check.expect_dim(node.within.half_width, LENGTH, "a focus range")
        else:
            check.expect_dim(node.within.low, LENGTH, "a focus range")
            check.expect_dim(node.within.high, LENGTH, "a focus range")
        check_region(check, node.region)
        if node.captures is not None:
            check.expect_dim(node.captures, DIMENSIONLESS, "a focus's capture count")
            count = check.constant(node.captures)
            if count is not None and count.dim.is_dimensionless and not (
                    _enough_captures(count)):
                check.error(_captures_message(count), node.captures.span)
        return t.LENGTH_T

    def run(self, node: Focus, run: RunContext) -> Value:
        if run.is_locked(node.axis):
            raise LocatedError(f"axis {node.axis} is locked; focus needs it free", node.span)
        lower, upper = self._range(node, run)
        region, window = None, None
        if node.region is not None:
            in_sensor = region_value(run, node.region)
            window = focus_window(in_sensor, run.sensor, node.region.span)
            region = in_window(in_sensor, window)  # in the window's own pixels
        captures = self._captures(node.captures, run)
        try:
            # the lens data, if the camera offers them: the depth of field spaces the
            # search, the in-focus blur sets the focus measure's smoothing
            lens = run.lens
            result = run.vision.autofocus(
                _AxisStage(run, node.axis, node.span, window), lower, upper, region=region,
                depth_of_field_mm=lens.depth_of_field_mm,
                in_focus_blur_px=lens.in_focus_blur_px, max_captures=captures)
        except VisionError as exc:
            raise LocatedError(f"focus along {node.axis}: {exc}", node.span) from None
        run.log("focus", node.span, axis=node.axis, lower_mm=lower, upper_mm=upper,
                best_mm=result.best_position_mm, reading_mm=result.final_reading_mm,
                captures=result.captures, model=result.model,
                window=None if window is None else window.record(),
                samples=[[s.position_mm, s.measure] for s in result.samples])
        # the fitted peak on the axis's scale: the reading at rest would add the axis's
        # settling scatter and its 0.5 µm steps to every focused position
        return Quantity(result.best_position_mm, LENGTH)

    @staticmethod
    def _range(node: Focus, run: RunContext) -> tuple[float, float]:
        """The range searched, mm, low end first."""
        if isinstance(node.within, AroundHere):
            half = run.length(node.within.half_width, "a focus range")
            centre = run.reading(node.axis)
            lower, upper = centre - abs(half), centre + abs(half)
        else:
            ends = (run.length(node.within.low, "a focus range"),
                    run.length(node.within.high, "a focus range"))
            lower, upper = min(ends), max(ends)
        if upper <= lower:
            raise LocatedError("a focus range must have a positive width", node.span)
        return lower, upper

    @staticmethod
    def _captures(expr: ast.Expr | None, run: RunContext) -> int:
        if expr is None:
            return DEFAULT_FOCUS_CAPTURES
        value = run.evaluate(expr)
        if not (isinstance(value, Quantity) and _enough_captures(value)):
            raise LocatedError(_captures_message(value), expr.span)
        return int(value.value)

    def unparse(self, node: Focus, text: Unparser) -> str:
        if isinstance(node.within, AroundHere):
            span = f"± {text.sum(node.within.half_width)}"
        else:
            span = f"between {text.sum(node.within.low)} and {text.sum(node.within.high)}"
        captures = "" if node.captures is None else f" captures {text.expr(node.captures)}"
        return (f"focus along {node.axis} within {span}{region_text(text, node.region)}"
                f"{captures}")
