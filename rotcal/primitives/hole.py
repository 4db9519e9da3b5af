"""`hole [dark|bright] [about D] [near U, V] [in REGION]`: a hole's rim in the last image taken, its
centre from the image centre, its diameter (or, seen inclined, its ellipse's axes), its tilt
to the view and its roundness (`rotcal.vision.find_hole`; docs/vision.md, "Holes")."""

from __future__ import annotations

import math
from collections.abc import Mapping
from types import MappingProxyType
from typing import Any

from rotcal import ast
from rotcal import types as t
from rotcal.diagnostics import LocatedError
from rotcal.primitives.base import (
    Builder,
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
from rotcal.units import ANGLE, PIXEL, Quantity
from rotcal.values import Record, Value
from rotcal.vision.types import Hole as Rim
from rotcal.vision.types import HolePolarity, VisionError


class Hole(ast.Expr):
    """`hole [dark|bright] [about D] [near U, V] [in REGION]` on the last capture."""

    polarity: HolePolarity | None = None  # None: what the image shows at the start
    about: ast.Expr | None = None  # the expected diameter, px: narrows the first search
    near: tuple[ast.Expr, ast.Expr] | None = None  # the start, px from the image centre
    region: ast.Expr | None = None


HOLE_T = t.RecordT("hole", (
    ("u", t.PIXEL_T), ("v", t.PIXEL_T), ("diameter", t.PIXEL_T), ("major", t.PIXEL_T),
    ("minor", t.PIXEL_T), ("orientation", t.ANGLE_T), ("tilt", t.ANGLE_T),
    ("shape", t.STRING), ("polarity", t.STRING), ("contrast", t.NUMBER),
    ("roundness", t.PIXEL_T), ("points", t.NUMBER),
))
"""A rim's result: `u`, `v` its centre from the image centre along +u and +v (px, as an
edge's offset), `diameter` a circle's or an ellipse's major axis, `tilt` acos(minor/major),
`roundness` the RMS distance of the points used from the fit."""


def _rim_value(rim: Rim, span: ast.Span, run: RunContext) -> Value:
    run.log("hole", span, image=run.last_image, shape=rim.shape, polarity=rim.polarity,
            u_px=rim.offset_u_px, v_px=rim.offset_v_px, diameter_px=rim.diameter_px,
            major_px=rim.major_px, minor_px=rim.minor_px,
            orientation_deg=rim.orientation_deg, tilt_deg=rim.tilt_deg,
            roundness_rms_px=rim.roundness_rms_px, points_used=rim.points_used,
            points_found=rim.points_found, rays=rim.rays)
    return Record("hole", {
        "u": Quantity(rim.offset_u_px, PIXEL), "v": Quantity(rim.offset_v_px, PIXEL),
        "diameter": Quantity(rim.diameter_px, PIXEL), "major": Quantity(rim.major_px, PIXEL),
        "minor": Quantity(rim.minor_px, PIXEL),
        "orientation": Quantity(math.radians(rim.orientation_deg), ANGLE),
        "tilt": Quantity(math.radians(rim.tilt_deg), ANGLE),
        "shape": rim.shape, "polarity": rim.polarity, "contrast": Quantity(rim.contrast),
        "roundness": Quantity(rim.roundness_rms_px, PIXEL),
        "points": Quantity(float(rim.points_used)),
    })


class HolePrimitive(Primitive[Hole]):
    node = Hole
    name = "hole"
    grammar = '''hole: "hole" [HOLE_POLARITY] [hole_about] [hole_near] [in_region]
hole_about: "about" expr
hole_near: "near" sum "," sum
HOLE_POLARITY: "dark" | "bright"'''
    terminals = MappingProxyType({"HOLE_POLARITY": "dark or bright"})

    def parts(self) -> Mapping[str, Builder]:
        return {"hole_about": lambda span, c: c[0], "hole_near": lambda span, c: (c[0], c[1])}

    def build(self, span: ast.Span, parts: list[Any]) -> Hole:
        polarity, about, near, region = parts
        return ast.make(Hole, polarity=None if polarity is None else str(polarity),
                        about=about, near=near, region=region, span=span)

    def type_of(self, node: Hole, check: TypeContext) -> t.Type:
        if node.about is not None:
            check.expect_dim(node.about, PIXEL, "a hole's expected diameter")
        for offset in node.near or ():
            check.expect_dim(offset, PIXEL, "where a hole is looked for")
        check_region(check, node.region)
        return HOLE_T

    def run(self, node: Hole, run: RunContext) -> Value:
        frame = measured_frame(run, "hole", node.span)
        region = in_frame(frame, region_of(run, node.region), "hole", node.span)
        about = None if node.about is None else _px(run, node.about, "a hole's expected diameter")
        centre = frame.sensor_window.centre_px  # the sensor's centre, in the frame's pixels
        start = None
        if node.near is not None:
            start = (centre[0] + _px(run, node.near[0], "where a hole is looked for"),
                     centre[1] + _px(run, node.near[1], "where a hole is looked for"))
        try:
            rim = run.vision.find_hole(frame.pixels, start=start, polarity=node.polarity,
                                       region=region, expected_diameter_px=about,
                                       full_scale_level=frame.full_scale, centre=centre)
        except VisionError as exc:
            raise LocatedError(f"hole: {exc}", node.span) from None
        return _rim_value(rim, node.span, run)

    def unparse(self, node: Hole, text: Unparser) -> str:
        polarity = "" if node.polarity is None else f" {node.polarity}"
        about = "" if node.about is None else f" about {text.expr(node.about)}"
        near = ("" if node.near is None
                else f" near {text.sum(node.near[0])}, {text.sum(node.near[1])}")
        return f"hole{polarity}{about}{near}{region_text(text, node.region)}"


def _px(run: RunContext, expr: ast.Expr, what: str) -> float:
    value = run.evaluate(expr)
    if not (isinstance(value, Quantity) and value.dim == PIXEL):
        raise LocatedError(f"{what} is in px", expr.span)
    return value.value
