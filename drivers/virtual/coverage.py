"""Exact pixel-area coverage of a polygon (signed-area accumulation, as font rasterisers do).

Each polygon edge is cut where it crosses a pixel boundary; every piece lies in one pixel
and adds its signed height times the part of that pixel to its right, and its full height
to every pixel further right (a running sum along the row). The result is the exact area
of polygon ∩ pixel for every pixel, so a straight silhouette edge is placed to floating
point precision, not to a supersampling grid.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rotcal.drivers.virtual.polygons import Polygon, signed_area


@dataclass(frozen=True)
class Roi:
    """Pixels u0 ≤ u < u1, v0 ≤ v < v1 of a (possibly padded) image grid."""

    u0: int
    v0: int
    u1: int
    v1: int

    @property
    def shape(self) -> tuple[int, int]:
        return (self.v1 - self.v0, self.u1 - self.u0)


def bounding_roi(poly: Polygon) -> Roi:
    """The smallest pixel block holding every pixel the polygon touches."""
    lo = np.floor(poly.min(axis=0) + 0.5).astype(int) - 1
    hi = np.floor(poly.max(axis=0) + 0.5).astype(int) + 2
    return Roi(int(lo[0]), int(lo[1]), int(hi[0]), int(hi[1]))


def _crossings(a: npt.NDArray[np.float64], b: npt.NDArray[np.float64]
               ) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.float64]]:
    """(edge index, t) for every integer that the coordinate crosses between a and b."""
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    first = np.floor(lo) + 1.0
    count = np.maximum(np.ceil(hi) - first, 0.0).astype(np.intp)
    edge = np.repeat(np.arange(len(a)), count)
    starts = np.cumsum(count) - count
    k = first[edge] + (np.arange(edge.size) - starts[edge])
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (k - a[edge]) / (b[edge] - a[edge])
    return edge, t


def _axis_coverage(lo: float, hi: float, first: int, n: int) -> npt.NDArray[np.float32]:
    """Overlap of [lo, hi] with the pixels first … first + n − 1 along one axis."""
    centres = np.arange(first, first + n, dtype=np.float64)
    out = np.minimum(centres + 0.5, hi) - np.maximum(centres - 0.5, lo)
    share: npt.NDArray[np.float32] = np.clip(out, 0.0, 1.0).astype(np.float32)
    return share


def coverage(poly: Polygon, roi: Roi) -> npt.NDArray[np.float32]:
    """Fraction of each pixel of `roi` covered by the polygon (pixel centres at integers)."""
    rows, cols = roi.shape
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    if abs(abs(signed_area(poly)) - float(np.prod(hi - lo))) <= 1e-9 * float(np.prod(hi - lo)):
        # a convex polygon as large as its bounding box is that box: separable, exact
        box: npt.NDArray[np.float32] = np.outer(_axis_coverage(lo[1], hi[1], roi.v0, rows),
                                                _axis_coverage(lo[0], hi[0], roi.u0, cols))
        return box
    # cell coordinates: pixel (u, v) spans [u - u0, u - u0 + 1) × [v - v0, v - v0 + 1)
    p = poly - np.array([roi.u0 - 0.5, roi.v0 - 0.5])
    x0, y0 = p[:, 0], p[:, 1]
    x1, y1 = np.roll(x0, -1), np.roll(y0, -1)
    n = len(p)
    ex, tx = _crossings(x0, x1)
    ey, ty = _crossings(y0, y1)
    edge = np.concatenate([np.arange(n), np.arange(n), ex, ey])
    t = np.concatenate([np.zeros(n), np.ones(n), tx, ty])
    order = np.lexsort((t, edge))
    edge, t = edge[order], t[order]
    same = edge[1:] == edge[:-1]
    e = edge[1:][same]
    ta, tb = t[:-1][same], t[1:][same]
    dx, dy = x1 - x0, y1 - y0
    xa, xb = x0[e] + ta * dx[e], x0[e] + tb * dx[e]
    ya, yb = y0[e] + ta * dy[e], y0[e] + tb * dy[e]
    h = yb - ya
    xm, ym = 0.5 * (xa + xb), 0.5 * (ya + yb)
    j = np.clip(np.floor(xm), 0, cols).astype(np.intp)
    i = np.clip(np.floor(ym), 0, rows - 1).astype(np.intp)
    frac = np.clip(xm - j, 0.0, 1.0)
    return _running_sums(np.concatenate([i * cols + np.minimum(j, cols),
                                         i * cols + np.minimum(j + 1, cols)]),
                         np.concatenate([h * (1.0 - frac), h * frac]), rows, cols)


_RESIDUE = 1e-9
"""A running sum below this (px²) is cancellation residue, not area: a row's pieces sum to
zero past the outline only to float64 rounding (up to about 1e-15 seen), which left a
Ø1.2 mm mouth's whole box covered (235 000 pixels outside the rim at 1e-16 each: traced
into the bore, and each blur level of the bore spread over the box)."""


def _running_sums(at: npt.NDArray[np.intp], weights: npt.NDArray[np.float64], rows: int,
                  cols: int) -> npt.NDArray[np.float32]:
    """|running sum| along each row of the pieces' weights, at most 1, as an image.

    The pieces fall on the pixels along the outline only, so the sums are constant
    between them: summed where they fall (in float64), then each constant written over
    its run of pixels. A piece beyond a row's last pixel is the next row's first: a closed
    outline's pieces in one row add up to 0, so each row starts from 0.
    """
    n = rows * cols
    if at.size == 0:
        return np.zeros((rows, cols), dtype=np.float32)
    order = np.argsort(at, kind="stable")
    at, weights = at[order], weights[order]
    first = np.flatnonzero(np.concatenate([[True], at[1:] != at[:-1]]))
    starts, level = at[first], np.cumsum(np.add.reduceat(weights, first))
    inside = starts < n
    starts, level = starts[inside], level[inside]
    values = np.minimum(np.abs(np.concatenate([[0.0], level])), 1.0)
    values[values < _RESIDUE] = 0.0  # what the sums leave beside the outline: no area
    values = values.astype(np.float32)
    runs = np.diff(np.concatenate([[0], starts, [n]]))
    return np.repeat(values, runs).reshape(rows, cols)
