"""Convex polygons: intersections and differences against clipping by every edge, hulls
against the points they must enclose."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual import polygons as pg


@st.composite
def convex_polygons(draw: st.DrawFn) -> pg.Polygon:
    """A convex polygon: points on an ellipse, turned, somewhere in a 2000 px field."""
    n = draw(st.integers(3, 60))
    centre = np.array([draw(st.floats(-1000, 1000)), draw(st.floats(-1000, 1000))])
    axes = np.array([draw(st.floats(1, 800)), draw(st.floats(0.05, 800))])
    turn = draw(st.floats(0, math.pi))
    start = draw(st.floats(0, 2 * math.pi))
    jitter = np.array(draw(st.lists(st.floats(0, 0.8), min_size=n, max_size=n)))
    phi = start + 2 * math.pi * (np.arange(n) + jitter) / n  # distinct vertices, in turn
    local = np.column_stack([axes[0] * np.cos(phi), axes[1] * np.sin(phi)])
    c, s = math.cos(turn), math.sin(turn)
    poly: pg.Polygon = centre + local @ np.array([[c, s], [-s, c]])
    return poly if draw(st.booleans()) else poly[::-1].copy()


def _clipped_by_every_edge(a: pg.Polygon, b: pg.Polygon) -> pg.Polygon:
    """The plain definition: a clipped by each of b's edges in turn."""
    b = pg.ccw(b)
    for i in range(len(b)):
        p, q = b[i], b[(i + 1) % len(b)]
        normal = (float(q[1] - p[1]), float(p[0] - q[0]))
        a = pg.clip_halfplane(a, normal, normal[0] * float(p[0]) + normal[1] * float(p[1]))
    return a


def _area(poly: pg.Polygon) -> float:
    return abs(pg.signed_area(poly))


@given(convex_polygons(), convex_polygons())
def test_intersect_is_clipping_by_every_edge(a: pg.Polygon, b: pg.Polygon) -> None:
    got, want = pg.intersect(a, b), _clipped_by_every_edge(a, b)
    scale = max(_area(a), _area(b), 1.0)
    assert abs(_area(got) - _area(want)) <= 1e-9 * scale
    if _area(want) > 1e-6 * scale:  # a sliver's centroid is rounding noise
        assert np.allclose(pg.centroid(got), pg.centroid(want), atol=1e-6)


@given(convex_polygons(), convex_polygons())
def test_subtract_leaves_what_the_intersection_does_not_hold(a: pg.Polygon, b: pg.Polygon
                                                              ) -> None:
    pieces = pg.subtract(a, b)
    scale = max(_area(a), 1.0)
    # a shoelace area far from the origin rounds by about eps·|x|²·n (|x| ~ 1000 px here)
    rounding = 1e-14 * float(np.abs(a).max()) ** 2 * len(a)
    rest = sum(_area(p) for p in pieces)
    assert abs(rest + _area(pg.intersect(a, b)) - _area(a)) <= 1e-8 * scale + rounding
    for p in pieces:  # each piece lies in a and meets b in no area
        assert _area(pg.intersect(p, a)) >= _area(p) * (1 - 1e-9) - 1e-9 * scale - rounding
        assert _area(pg.intersect(p, b)) <= 1e-8 * scale + rounding


def test_disjoint_or_empty_polygons_take_nothing_away() -> None:
    square = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]])
    assert len(pg.intersect(square, square + 1.5)) == 0
    assert len(pg.subtract(square, square + 1.5)) == 1
    (rest,) = pg.subtract(square, pg.EMPTY)
    assert _area(rest) == 1.0


def _edges(poly: pg.Polygon) -> pg.Polygon:
    """Each vertex's edge to the next, as vectors."""
    return np.roll(poly, -1, axis=0) - poly


def _is_convex_ccw(poly: pg.Polygon, extent: float) -> bool:
    """Every turn to the left, but for rounding (nearly collinear points far out)."""
    edge = _edges(poly)
    turn = edge[:, 0] * np.roll(edge[:, 1], -1) - edge[:, 1] * np.roll(edge[:, 0], -1)
    return bool((turn > -1e-9 * extent ** 2).all()) and pg.signed_area(poly) > 0


@given(st.lists(st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)), min_size=3,
                max_size=300))
def test_hull_encloses_its_points_with_points_for_vertices(raw: list[tuple[float, float]]
                                                           ) -> None:
    points = np.array(raw)
    poly = pg.hull(points)
    if pg.is_empty(poly):
        return  # all on a line
    extent = float(np.ptp(points, axis=0).max())
    assert _is_convex_ccw(poly, extent)
    assert {tuple(p) for p in poly.tolist()} <= {tuple(p) for p in points.tolist()}
    edge = _edges(poly)
    rel = points[:, None, :] - poly[None, :, :]
    cross = edge[:, 0] * rel[:, :, 1] - edge[:, 1] * rel[:, :, 0]
    assert (cross >= -1e-9 * extent ** 2).all()


def test_hull_of_a_thin_ring_keeps_its_outer_half() -> None:
    """A cylinder's rim seen nearly edge-on: an ellipse 0.05 px tall; every sample on it
    is a hull vertex (strictly convex), whatever the shortcut for interior points does."""
    phi = np.linspace(0.0, 2 * np.pi, 360, endpoint=False)
    ring = np.column_stack([300.0 * np.cos(phi) + 2000.0, 0.025 * np.sin(phi) - 700.0])
    assert len(pg.hull(ring)) == 360
    both = np.vstack([ring, ring + np.array([0.0, 5400.0])])  # two rims: their outer halves remain
    assert len(pg.hull(both)) == 362
