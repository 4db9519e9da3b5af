"""`shadow [in REGION]`: the dark part of the last image taken, its share and centroid
(finding a backlit part before it is in focus; docs/vision.md, "Shadows")."""

from __future__ import annotations

from typing import Any

from rotcal import ast
from rotcal import types as t
from rotcal.diagnostics import LocatedError
from rotcal.primitives.base import (
    Primitive,
    RunContext,
    TypeContext,
    Unparser,
    check_region,
    in_frame,
    measured_frame,
    region_of,
    region_text,
)
from rotcal.units import PIXEL, Quantity
from rotcal.values import Record, Value
from rotcal.vision.types import VisionError


class Shadow(ast.Expr):
    """`shadow [in REGION]` on the last capture: the share and centroid of its dark pixels."""

    region: ast.Expr | None = None


SHADOW_T = t.RecordT("shadow", (("fraction", t.NUMBER), ("u", t.PIXEL_T), ("v", t.PIXEL_T)))


class ShadowPrimitive(Primitive[Shadow]):
    node = Shadow
    name = "shadow"
    grammar = 'shadow: "shadow" [in_region]'

    def build(self, span: ast.Span, parts: list[Any]) -> Shadow:
        (region,) = parts
        return ast.make(Shadow, region=region, span=span)

    def type_of(self, node: Shadow, check: TypeContext) -> t.Type:
        check_region(check, node.region)
        return SHADOW_T

    def run(self, node: Shadow, run: RunContext) -> Value:
        frame = measured_frame(run, "shadow", node.span)
        region = in_frame(frame, region_of(run, node.region), "shadow", node.span)
        try:
            found = run.vision.measure_shadow(frame.pixels, region=region,
                                              full_scale_level=frame.full_scale,
                                              centre=frame.sensor_window.centre_px)
        except VisionError as exc:
            raise LocatedError(f"shadow: {exc}", node.span) from None
        run.log("shadow", node.span, image=run.last_image, fraction=found.fraction,
                u_px=found.u_px, v_px=found.v_px, pixels=found.pixels)
        return Record("shadow", {"fraction": Quantity(found.fraction),
                                 "u": Quantity(found.u_px, PIXEL),
                                 "v": Quantity(found.v_px, PIXEL)})

    def unparse(self, node: Shadow, text: Unparser) -> str:
        return f"shadow{region_text(text, node.region)}"
