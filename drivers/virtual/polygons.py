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


def clip_halfplane(poly: Polygon, normal: tuple[float, float], offset: float) -> Polygon:
    """Keep the part of a convex polygon where normal · p ≤ offset (Sutherland–Hodgman)."""
    if len(poly) == 0:
        return EMPTY
    side = poly @ np.asarray(normal) - offset
    inside = side <= 0.0
    if inside.all():
        return poly
    if not inside.any():
        return EMPTY
    nxt = np.roll(np.arange(len(poly)), -1)
    cross = np.flatnonzero(inside != inside[nxt])
    t = side[cross] / (side[cross] - side[nxt[cross]])
    cuts = poly[cross] + t[:, None] * (poly[nxt[cross]] - poly[cross])
    keep = np.flatnonzero(inside)
    # vertex i sorts at 2i, the cut on edge i → i+1 at 2i + 1: the polygon's own order
    order = np.argsort(np.concatenate([2 * keep, 2 * cross + 1]), kind="stable")
    out = np.concatenate([poly[keep], cuts])[order]
    return out if len(out) >= 3 else EMPTY


def clip_rect(poly: Polygon, u0: float, v0: float, u1: float, v1: float) -> Polygon:
    """The part of a convex polygon inside the rectangle u0 ≤ u ≤ u1, v0 ≤ v ≤ v1."""
    for normal, offset in (((1.0, 0.0), u1), ((-1.0, 0.0), -u0),
                           ((0.0, 1.0), v1), ((0.0, -1.0), -v0)):
        poly = clip_halfplane(poly, normal, offset)
    return poly


def signed_area(poly: Polygon) -> float:
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(np.roll(x, -1), y))


def centroid(poly: Polygon) -> npt.NDArray[np.float64]:
    """Area centroid of a non-degenerate polygon."""
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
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


def intersect(a: Polygon, b: Polygon) -> Polygon:
    """Intersection of two convex polygons."""
    b = ccw(b)
    for i in range(len(b)):
        if len(a) == 0:
            break
        p, q = b[i], b[(i + 1) % len(b)]
        edge = q - p
        normal = (edge[1], -edge[0])  # outward for a counter-clockwise polygon
        a = clip_halfplane(a, normal, float(np.dot(normal, p)))
    return a


def subtract(a: Polygon, b: Polygon) -> list[Polygon]:
    """Convex pieces whose union is a − b (a and b convex); disjoint, exact."""
    if is_empty(intersect(a, b)):
        return [a]
    b = ccw(b)
    pieces: list[Polygon] = []
    rest = a
    for i in range(len(b)):
        p, q = b[i], b[(i + 1) % len(b)]
        edge = q - p
        normal = (float(edge[1]), float(-edge[0]))
        offset = float(np.dot(normal, p))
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
    p = pts.tolist()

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
