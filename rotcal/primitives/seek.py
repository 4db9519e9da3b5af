"""`seek Y by STEP until edge vertical within TRAVEL`: step an axis, capturing, until an
edge comes into view; its value is the edge found (in the frame it was found in, saved)."""

from __future__ import annotations

from typing import Any

from rotcal import ast
from rotcal import types as t
from rotcal.diagnostics import LocatedError
from rotcal.primitives.base import Primitive, RunContext, TypeContext, Unparser, polarity_text
from rotcal.primitives.edge import EDGE_T, edge_value
from rotcal.units import LENGTH
from rotcal.values import Value
from rotcal.vision.types import (
    CompetingEdgesError,
    NoEdgeError,
    Orientation,
    Polarity,
    VisionError,
)

MAX_SEEK_STEPS = 10_000


class Seek(ast.Expr):
    """`seek Y by STEP until edge vertical within TRAVEL`: its value is the edge found."""

    axis: ast.Axis
    step: ast.Expr
    orientation: Orientation
    polarity: Polarity | None = None
    travel: ast.Expr


class SeekPrimitive(Primitive[Seek]):
    node = Seek
    name = "seek"
    grammar = 'seek: "seek" AXIS "by" expr "until" "edge" ORIENTATION [polarity] "within" expr'
    statement = True

    def build(self, span: ast.Span, parts: list[Any]) -> Seek:
        axis, step, orientation, polarity, travel = parts
        return ast.make(Seek, axis=str(axis), step=step, orientation=str(orientation),
                        polarity=polarity, travel=travel, span=span)

    def type_of(self, node: Seek, check: TypeContext) -> t.Type:
        check.axis_free(node.axis, node.span, "seeking along it")
        check.expect_dim(node.step, LENGTH, "a seek step")
        check.expect_dim(node.travel, LENGTH, "a seek travel")
        return EDGE_T

    def run(self, node: Seek, run: RunContext) -> Value:
        if run.is_locked(node.axis):
            raise LocatedError(f"axis {node.axis} is locked; seek needs it free", node.span)
        step = run.length(node.step, "a seek step")
        travel = abs(run.length(node.travel, "a seek travel"))
        if step == 0:
            raise LocatedError("a seek step cannot be zero", node.step.span)
        start = run.reading(node.axis)
        steps = 0
        while True:
            frame = run.grab(node.span, save=False)
            try:
                found = run.vision.measure_edge(frame.pixels, node.orientation,
                                                polarity=node.polarity,
                                                full_scale_level=frame.full_scale,
                                                centre=frame.sensor_window.centre_px)
            except (NoEdgeError, CompetingEdgesError) as exc:
                run.log("seek_step", node.span, reason=str(exc))
                found = None
            except VisionError as exc:
                raise LocatedError(f"seek: {exc}", node.span) from None
            if found is not None:
                run.keep(frame)
                run.log("seek_found", node.span, image=run.last_image, steps=steps)
                return edge_value(found, node.span, run)
            steps += 1
            if steps * abs(step) > travel + 1e-9 or steps > MAX_SEEK_STEPS:
                raise LocatedError(
                    f"seek {node.axis}: no {node.orientation} edge within {travel:g} mm of "
                    f"{start:.4f} mm (stepped {steps - 1} time(s) by {step:g} mm)", node.span)
            run.move(node.axis, start + steps * step, node.span)

    def unparse(self, node: Seek, text: Unparser) -> str:
        return (f"seek {node.axis} by {text.expr(node.step)} until edge {node.orientation}"
                f"{polarity_text(node.polarity)} within {text.expr(node.travel)}")
