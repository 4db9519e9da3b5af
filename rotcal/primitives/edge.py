"""`edge vertical [polarity rising] [in REGION]`: a straight edge in the last image taken,
per the conventions (its offset from the image centre and its angle; docs/vision.md). On a
frame read out of a window, the region and the offset are the whole sensor's all the same."""

from __future__ import annotations

import math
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
    polarity_text,
    region_of,
    region_text,
)
from rotcal.units import ANGLE, PIXEL, Quantity
from rotcal.values import Record, Value
from rotcal.vision.types import EdgeMeasurement, Orientation, Polarity, VisionError


class Edge(ast.Expr):
    """`edge vertical [polarity rising] [in REGION]` on the last capture."""

    orientation: Orientation
    polarity: Polarity | None = None
    region: ast.Expr | None = None


EDGE_T = t.RecordT(
    "edge",
    (
        ("offset", t.PIXEL_T),
        ("angle", t.ANGLE_T),
        ("contrast", t.NUMBER),
        ("residual", t.PIXEL_T),
        ("points", t.NUMBER),
        ("polarity", t.STRING),
    ),
)
"""An edge's result (also `seek`'s)."""


def edge_value(m: EdgeMeasurement, span: ast.Span, run: RunContext) -> Value:
    """An edge found, as the language's record, journaled at `span` with its image."""
    run.log("edge", span, image=run.last_image, orientation=m.orientation,
            offset_px=m.offset_px, angle_deg=m.angle_deg, contrast=m.contrast,
            residual_px=m.residual_px, points_used=m.points_used,
            points_found=m.points_found, polarity=m.polarity)
    return Record("edge", {
        "offset": Quantity(m.offset_px, PIXEL),
        "angle": Quantity(math.radians(m.angle_deg), ANGLE),
        "contrast": Quantity(m.contrast),
        "residual": Quantity(m.residual_px, PIXEL),
        "points": Quantity(float(m.points_used)),
        "polarity": m.polarity,
    })


class EdgePrimitive(Primitive[Edge]):
    node = Edge
    name = "edge"
    grammar = 'edge: "edge" ORIENTATION [polarity] [in_region]'

    def build(self, span: ast.Span, parts: list[Any]) -> Edge:
        orientation, polarity, region = parts
        return ast.make(Edge, orientation=str(orientation), polarity=polarity, region=region,
                        span=span)

    def type_of(self, node: Edge, check: TypeContext) -> t.Type:
        check_region(check, node.region)
        return EDGE_T

    def run(self, node: Edge, run: RunContext) -> Value:
        frame = measured_frame(run, "edge", node.span)
        region = in_frame(frame, region_of(run, node.region), "edge", node.span)
        try:
            found = run.vision.measure_edge(frame.pixels, node.orientation, region=region,
                                            polarity=node.polarity,
                                            full_scale_level=frame.full_scale,
                                            centre=frame.sensor_window.centre_px)
        except VisionError as exc:
            raise LocatedError(f"edge {node.orientation}: {exc}", node.span) from None
        return edge_value(found, node.span, run)

    def unparse(self, node: Edge, text: Unparser) -> str:
        return (f"edge {node.orientation}{polarity_text(node.polarity)}"
                f"{region_text(text, node.region)}")
