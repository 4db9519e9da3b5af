"""Exact pixel-area coverage and the convex-polygon operations under it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual import polygons as pg
from rotcal.drivers.virtual.coverage import Roi, bounding_roi, coverage

coords = st.floats(-20.0, 60.0)
points = st.lists(st.tuples(coords, coords), min_size=3, max_size=12)


def convex(pts: list[tuple[float, float]]) -> pg.Polygon:
    return pg.hull(np.array(pts, dtype=np.float64))


@given(points)
def test_coverage_sums_to_the_area(pts: list[tuple[float, float]]) -> None:
    poly = convex(pts)
    if pg.is_empty(poly):
        return
    cov = coverage(poly, bounding_roi(poly))
    assert cov.min() >= 0.0 and cov.max() <= 1.0
    assert math.isclose(float(cov.sum(dtype=np.float64)), abs(pg.signed_area(poly)),
                        rel_tol=1e-5, abs_tol=1e-4)


@given(st.floats(-10.0, 10.0), st.floats(0.0, 360.0), st.floats(2.0, 30.0))
def test_a_half_plane_edge_covers_each_pixel_by_its_exact_area(
        offset: float, angle_deg: float, size: float) -> None:
    """A square's pixels: exact areas from the analytic formula for axis-aligned edges, and
    an exact total for a turned one."""
    a = math.radians(angle_deg)
    c, s = math.cos(a), math.sin(a)
    square = np.array([[-size, -size], [size, -size], [size, size], [-size, size]]) / 2
    turned = square @ np.array([[c, s], [-s, c]]) + np.array([offset, -offset])
    cov = coverage(turned, bounding_roi(turned))
    assert math.isclose(float(cov.sum(dtype=np.float64)), size * size, rel_tol=1e-5)
    shifted = square + np.array([offset, 0.37 * offset])
    roi = Roi(-40, -40, 40, 40)
    got = coverage(shifted, roi)
    u = np.arange(-40, 40)
    lo, hi = shifted.min(axis=0), shifted.max(axis=0)
    cu = np.clip(np.minimum(u + 0.5, hi[0]) - np.maximum(u - 0.5, lo[0]), 0, 1)
    cv = np.clip(np.minimum(u + 0.5, hi[1]) - np.maximum(u - 0.5, lo[1]), 0, 1)
    assert np.allclose(got, np.outer(cv, cu), atol=2e-6)


def area_below(slope: float, at_zero: float, u: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The exact area of each pixel (u, v) below the line y = at_zero + slope·x: the
    integral of the line's height in the pixel, clipped to 0 … 1, split where it is 0 or 1
    (linear between, so the midpoint rule is exact on each piece)."""
    x0, y0 = u - 0.5, v - 0.5
    cuts = [x0, x0 + 1.0]
    for level in (0.0, 1.0):
        cuts.append(np.clip((y0 + level - at_zero) / slope, x0, x0 + 1.0))
    xs = np.sort(np.stack(cuts), axis=0)
    mid = 0.5 * (xs[1:] + xs[:-1])
    height = np.clip(at_zero + slope * mid - y0, 0.0, 1.0)
    out: np.ndarray = (height * np.diff(xs, axis=0)).sum(axis=0)
    return out


@pytest.mark.parametrize("width", [40, 4000])
def test_a_long_shallow_outline_is_exact_far_along_its_rows(width: int) -> None:
    """A right triangle whose long side falls 7.3 px over the width: it crosses a row in
    many pieces, and every pixel reads its exact area to 1e-6 however long the row (the
    sums between the outline's pixels are float64)."""
    height = 7.3
    slope = -height / width
    tri = np.array([[-0.5, -0.5], [width - 0.5, -0.5], [-0.5, height - 0.5]])
    cov = coverage(tri, Roi(0, 0, width, 8))
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(8, dtype=np.float64))
    exact = area_below(slope, height - 0.5 + slope * 0.5, u, v)
    assert float(np.abs(cov - exact).max()) < 1e-6


@given(points, points)
def test_subtraction_leaves_exactly_the_rest(a_pts: list[tuple[float, float]],
                                             b_pts: list[tuple[float, float]]) -> None:
    a, b = convex(a_pts), convex(b_pts)
    if pg.is_empty(a) or pg.is_empty(b):
        return
    pieces = pg.subtract(a, b)
    rest = sum(abs(pg.signed_area(p)) for p in pieces)
    both = abs(pg.signed_area(pg.intersect(a, b)))
    assert math.isclose(rest + both, abs(pg.signed_area(a)), rel_tol=1e-9, abs_tol=1e-7)
    for p in pieces:  # nothing of b is left in the pieces
        assert abs(pg.signed_area(pg.intersect(p, b))) < 1e-6


def test_clip_keeps_the_inside_in_order() -> None:
    square = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    half = pg.clip_halfplane(square, (1.0, 0.0), 1.0)  # u ≤ 1
    assert math.isclose(pg.signed_area(half), 4.0)
    assert np.allclose(np.sort(half[:, 0]), [0.0, 0.0, 1.0, 1.0])


def test_a_many_sided_rim_covers_nothing_outside_it() -> None:
    """A bore's rim (1611 sides, Ø1.2 mm at full resolution): the running sums leave
    float64 residue beside the outline (up to 1e-15 per pixel, before), which is no area;
    every pixel whose centre lies 1 px or more outside the circle has coverage 0 exactly,
    and the area is still the polygon's."""
    phi = np.linspace(0.0, 2.0 * math.pi, 1611, endpoint=False)
    rim = np.column_stack([527.3 + 525.7 * np.cos(phi), 527.9 + 525.7 * np.sin(phi)])
    roi = bounding_roi(rim)
    cov = coverage(rim, roi)
    u = np.arange(roi.u0, roi.u1)[None, :] - 527.3
    v = np.arange(roi.v0, roi.v1)[:, None] - 527.9
    outside = np.hypot(u, v) > 525.7 + 1.0
    assert outside.sum() > 200_000 and not cov[outside].any()
    assert math.isclose(float(cov.sum(dtype=np.float64)), abs(pg.signed_area(rim)),
                        rel_tol=1e-9)
