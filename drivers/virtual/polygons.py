"""Convex polygons in the image plane: clipping, differences, hulls, areas.

Polygons are (N, 2) float arrays of (u, v) pixel coordinates, counter-clockwise or
clockwise (the coverage rasteriser does not care); an empty polygon has N = 0.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

Polygon = npt.NDArray[np.float64]
EMPTY: Polygon = np.zeros((0, 2))
_EPS_PX2 = 1e-12  # areas below this (px²) count as empty


def _sides(poly: Polygon, normals: npt.NDArray[np.float64], offsets: npt.NDArray[np.float64]
           ) -> npt.NDArray[np.float64]:
    """normal · p − offset for each vertex p (rows) and half-plane (columns)."""
    out: npt.NDArray[np.float64] = (poly[:, 0, None] * normals[:, 0]
                                    + poly[:, 1, None] * normals[:, 1] - offsets)
    return out


def _next(a: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Each vertex's successor round the polygon (np.roll(a, -1, axis=0), without its cost)."""
    return np.concatenate((a[1:], a[:1]))


def clip_halfplane(poly: Polygon, normal: tuple[float, float], offset: float) -> Polygon:
    """Keep the part of a convex polygon where normal · p ≤ offset (Sutherland–Hodgman)."""
    if len(poly) == 0:
        return EMPTY
    side = poly[:, 0] * normal[0] + poly[:, 1] * normal[1] - offset
    inside = side <= 0.0
    if inside.all():
        return poly
    if not inside.any():
        return EMPTY
    nxt = np.arange(1, len(poly) + 1)
    nxt[-1] = 0
    cross = np.flatnonzero(inside != inside[nxt])
    t = side[cross] / (side[cross] - side[nxt[cross]])
    cuts = poly[cross] + t[:, None] * (poly[nxt[cross]] - poly[cross])
    # vertex i comes at 2i, the cut on edge i → i+1 at 2i + 1: the polygon's own order
    if len(cross) == 2:  # a convex polygon's kept vertices run on from one cut to the other
        first, last = int(cross[0]), int(cross[1])
        if inside[first]:  # kept: 0…first, then from last + 1 on
            out = np.concatenate([poly[:first + 1], cuts, poly[last + 1:]])
        else:  # kept: first + 1…last
            out = np.concatenate([cuts[:1], poly[first + 1:last + 1], cuts[1:]])
    else:
        keep = np.flatnonzero(inside)
        order = np.argsort(np.concatenate([2 * keep, 2 * cross + 1]), kind="stable")
        out = np.concatenate([poly[keep], cuts])[order]
    return out if len(out) >= 3 else EMPTY


def clip_rect(poly: Polygon, u0: float, v0: float, u1: float, v1: float) -> Polygon:
    """The part of a convex polygon inside the rectangle u0 ≤ u ≤ u1, v0 ≤ v ≤ v1.

    A side the polygon lies within is skipped (its clip would keep the polygon as it is),
    after a test of one pass over one coordinate rather than the clip's test."""
    if len(poly) and poly[:, 0].max() > u1:
        poly = clip_halfplane(poly, (1.0, 0.0), u1)
    if len(poly) and poly[:, 0].min() < u0:
        poly = clip_halfplane(poly, (-1.0, 0.0), -u0)
    if len(poly) and poly[:, 1].max() > v1:
        poly = clip_halfplane(poly, (0.0, 1.0), v1)
    if len(poly) and poly[:, 1].min() < v0:
        poly = clip_halfplane(poly, (0.0, -1.0), -v0)
    return poly


def signed_area(poly: Polygon) -> float:
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, _next(y)) - np.dot(_next(x), y))


def centroid(poly: Polygon) -> npt.NDArray[np.float64]:
    """Area centroid of a non-degenerate polygon."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = _next(x), _next(y)
    cross = x * yn - xn * y
    area = 0.5 * cross.sum()
    out: npt.NDArray[np.float64] = np.array([((x + xn) * cross).sum(),
                                             ((y + yn) * cross).sum()]) / (6.0 * area)
    return out


def is_empty(poly: Polygon) -> bool:
    return len(poly) < 3 or abs(signed_area(poly)) < _EPS_PX2


def ccw(poly: Polygon) -> Polygon:
    """The same polygon, counter-clockwise in (u, v)."""
    return poly if signed_area(poly) >= 0.0 else poly[::-1].copy()


def _edge_halfplanes(poly: Polygon) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """(normals, offsets) of a counter-clockwise polygon's edges: inside is n · p ≤ offset."""
    edge = _next(poly) - poly
    normals = np.column_stack([edge[:, 1], -edge[:, 0]])  # outward
    return normals, normals[:, 0] * poly[:, 0] + normals[:, 1] * poly[:, 1]


def intersect(a: Polygon, b: Polygon) -> Polygon:
    """Intersection of two convex polygons.

    a is clipped by each edge of b in turn. All of a's vertices are first tested against
    all of b's edges at once: an edge with every vertex inside cannot cut what is left of a
    (a subset of a), and one with every vertex outside leaves nothing.
    """
    if len(a) == 0 or len(b) == 0:
        return a
    normals, offsets = _edge_halfplanes(ccw(b))
    outside = _sides(a, normals, offsets) > 0.0
    if outside.all(axis=0).any():
        return EMPTY
    for i in np.flatnonzero(outside.any(axis=0)):
        a = clip_halfplane(a, (float(normals[i, 0]), float(normals[i, 1])), float(offsets[i]))
        if len(a) == 0:
            break
    return a


def subtract(a: Polygon, b: Polygon) -> list[Polygon]:
    """Convex pieces whose union is a − b (a and b convex); disjoint, exact.

    Each edge of b that a reaches past cuts off the piece of what is left beyond it.
    """
    if len(b) < 3 or is_empty(intersect(a, b)):
        return [a]
    normals, offsets = _edge_halfplanes(ccw(b))
    pieces: list[Polygon] = []
    rest = a
    for i in np.flatnonzero((_sides(a, normals, offsets) >= 0.0).any(axis=0)):
        normal, offset = (float(normals[i, 0]), float(normals[i, 1])), float(offsets[i])
        outside = clip_halfplane(rest, (-normal[0], -normal[1]), -offset)
        if not is_empty(outside):
            pieces.append(outside)
        rest = clip_halfplane(rest, normal, offset)
        if is_empty(rest):
            break
    return pieces


def subtract_all(a: Polygon, others: list[Polygon]) -> list[Polygon]:
    pieces = [a]
    for b in others:
        pieces = [p for piece in pieces for p in subtract(piece, b)]
    return pieces


def hull(points: npt.NDArray[np.float64]) -> Polygon:
    """Convex hull (Andrew's monotone chain), counter-clockwise; EMPTY when degenerate."""
    pts = np.unique(points, axis=0)  # sorted by u, then v
    if len(pts) < 3:
        return EMPTY
    p = _drop_interior(pts).tolist()

    def half(seq: list[list[float]]) -> list[list[float]]:
        out: list[list[float]] = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0:
                out.pop()
            out.append(q)
        return out

    chain = half(p)[:-1] + half(p[::-1])[:-1]
    poly = np.array(chain, dtype=np.float64)
    return EMPTY if is_empty(poly) else ccw(poly)


# directions in counter-clockwise order: their extreme points go round the hull in order
_DIRECTIONS = np.array([[-1.0, 0.0], [-1.0, -1.0], [0.0, -1.0], [1.0, -1.0],
                        [1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [-1.0, 1.0]])
_INTERIOR_MARGIN = 1e-9  # × extent²: how far inside (as a cross product) a point is dropped


def _drop_interior(pts: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """The points less those well inside the polygon of the extremes in eight directions
    (Akl–Toussaint): they cannot be hull vertices, and a cylinder's rims are half such."""
    extremes = list(dict.fromkeys(int(i) for i in np.argmax(pts @ _DIRECTIONS.T, axis=0)))
    if len(extremes) < 3:
        return pts
    corners = pts[extremes]
    edge = _next(corners) - corners
    rel = pts[:, None, :] - corners[None, :, :]  # (points, edges, 2)
    cross = edge[:, 0] * rel[:, :, 1] - edge[:, 1] * rel[:, :, 0]
    extent = float(np.ptp(pts, axis=0).max())
    inside = (cross > _INTERIOR_MARGIN * extent ** 2).all(axis=1)
    return pts[~inside]
