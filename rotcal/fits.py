"""Least-squares fits: a straight line, a circle in a plane, a line through 3D points.

Pure numerics over floats (any consistent unit), no knowledge of the language. Each fit
raises `FitError` (a message in a user's words) when its data cannot determine it.

Conventions, the same in every fit:
- `residual_rms` is the root mean square of the residuals (dividing by n): how far the data
  lie from the fitted shape, a property of the data;
- standard uncertainties (`u_...`) are the usual least-squares ones, from the residual
  variance with n − p degrees of freedom (p the number of fitted parameters), i.e. they
  assume independent residuals of one common spread (GUM Type A).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

Array = npt.NDArray[np.float64]

_CIRCLE_ITERATIONS = 50
_CIRCLE_TOLERANCE = 1e-13  # relative step size at which Gauss–Newton stops


class FitError(ValueError):
    """The data cannot determine the fit (too few points, all in a line, ...)."""


def _finite(values: Sequence[float] | Sequence[Sequence[float]] | Array, what: str) -> Array:
    out = np.asarray(values, dtype=np.float64)
    if not np.all(np.isfinite(out)):
        raise FitError(f"{what} must be finite numbers")
    return out


@dataclass(frozen=True)
class LineFit:
    """y = intercept + slope·x."""

    slope: float
    intercept: float
    residual_rms: float
    u_slope: float
    u_intercept: float
    n: int


def fit_line(xs: Sequence[float], ys: Sequence[float]) -> LineFit:
    """Ordinary least squares of ys on xs (errors in y only). Needs 3 points or more, so
    that the slope's uncertainty s/√Sxx (s² = SSR/(n − 2)) is defined."""
    x, y = _finite(xs, "the x values"), _finite(ys, "the y values")
    if x.shape != y.shape or x.ndim != 1:
        raise FitError(f"a line fit needs as many x values as y values, not {x.size} "
                       f"and {y.size}")
    n = int(x.size)
    if n < 3:
        raise FitError(f"a line fit needs at least 3 points, got {n}")
    x_mean, y_mean = float(x.mean()), float(y.mean())
    dx = x - x_mean
    sxx = float(dx @ dx)
    if sxx <= (1e-12 * max(abs(x_mean), float(np.abs(dx).max()), 1e-300)) ** 2 * n:
        raise FitError("a line fit needs x values that differ")
    slope = float(dx @ (y - y_mean)) / sxx
    intercept = y_mean - slope * x_mean
    residuals = y - (intercept + slope * x)
    ssr = float(residuals @ residuals)
    s2 = ssr / (n - 2)
    return LineFit(
        slope=slope, intercept=intercept, residual_rms=math.sqrt(ssr / n),
        u_slope=math.sqrt(s2 / sxx), u_intercept=math.sqrt(s2 * (1.0 / n + x_mean**2 / sxx)),
        n=n)


@dataclass(frozen=True)
class CircleFit:
    """A circle in the (x, y) plane, fitted geometrically (orthogonal distances)."""

    centre: tuple[float, float]
    radius: float
    residual_rms: float
    max_residual: float
    u_centre: tuple[float, float]  # standard uncertainty of each centre coordinate
    u_radius: float
    n: int


def _kasa(x: Array, y: Array) -> tuple[float, float, float]:
    """Algebraic start (Kåsa): x² + y² + D·x + E·y + F = 0 in the least-squares sense."""
    a = np.column_stack([x, y, np.ones_like(x)])
    (d, e, f), *_ = np.linalg.lstsq(a, -(x * x + y * y), rcond=None)
    cx, cy = -0.5 * float(d), -0.5 * float(e)
    r2 = cx * cx + cy * cy - float(f)
    if not r2 > 0.0:
        raise FitError("the points do not lie near a circle")
    return cx, cy, math.sqrt(r2)


def fit_circle(xs: Sequence[float], ys: Sequence[float]) -> CircleFit:
    """The circle minimising the sum of squared distances of the points from it: the
    algebraic (Kåsa) circle refined by Gauss–Newton. Needs 3 points or more, not in a line;
    its uncertainties need 4 or more (n − 3 degrees of freedom; 0 with exactly 3)."""
    x, y = _finite(xs, "the x values"), _finite(ys, "the y values")
    if x.shape != y.shape or x.ndim != 1:
        raise FitError("a circle fit needs as many x values as y values")
    n = int(x.size)
    if n < 3:
        raise FitError(f"a circle fit needs at least 3 points, got {n}")
    # work about the centroid, scaled to the spread: far-off coordinates lose no digits
    x0, y0 = float(x.mean()), float(y.mean())
    scale = float(np.hypot(x - x0, y - y0).max())
    if scale == 0.0:
        raise FitError("a circle fit needs points that differ")
    u, v = (x - x0) / scale, (y - y0) / scale
    if np.linalg.matrix_rank(np.column_stack([u, v]), tol=1e-9) < 2:
        raise FitError("the points lie on a line: no circle fits them")
    cu, cv, r = _kasa(u, v)
    jac = np.empty((n, 3))
    for _ in range(_CIRCLE_ITERATIONS):
        du, dv = u - cu, v - cv
        dist = np.hypot(du, dv)
        if np.any(dist == 0.0):
            raise FitError("a point lies at the fitted circle's centre")
        res = dist - r
        jac[:, 0], jac[:, 1], jac[:, 2] = -du / dist, -dv / dist, -1.0
        step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
        cu, cv, r = cu + float(step[0]), cv + float(step[1]), r + float(step[2])
        if float(np.abs(step).max()) <= _CIRCLE_TOLERANCE * max(r, 1.0):
            break
    else:
        raise FitError("the circle fit did not converge (are the points near a circle?)")
    du, dv = u - cu, v - cv
    dist = np.hypot(du, dv)
    res = (dist - r) * scale
    jac[:, 0], jac[:, 1], jac[:, 2] = -du / dist, -dv / dist, -1.0
    ssr = float(res @ res)
    s2 = ssr / (n - 3) if n > 3 else 0.0
    cov = s2 * np.linalg.pinv(jac.T @ jac)
    return CircleFit(
        centre=(x0 + cu * scale, y0 + cv * scale), radius=r * scale,
        residual_rms=math.sqrt(ssr / n), max_residual=float(np.abs(res).max()),
        u_centre=(math.sqrt(max(float(cov[0, 0]), 0.0)),
                  math.sqrt(max(float(cov[1, 1]), 0.0))),
        u_radius=math.sqrt(max(float(cov[2, 2]), 0.0)), n=n)


@dataclass(frozen=True)
class AxisFit:
    """A straight line in space through `origin` along the unit `direction`."""

    origin: tuple[float, float, float]  # the centroid of the points
    direction: tuple[float, float, float]  # unit; its z component is ≥ 0
    residual_rms: float  # of the points' distances from the line
    max_residual: float
    n: int

    def point_at_z(self, z: float) -> tuple[float, float, float]:
        """Where the line crosses the plane at height z."""
        dz = self.direction[2]
        if abs(dz) < 1e-12:
            raise FitError("the fitted line is horizontal: it crosses no height")
        t = (z - self.origin[2]) / dz
        return (self.origin[0] + t * self.direction[0], self.origin[1] + t * self.direction[1],
                z)


def fit_axis(points: Sequence[Sequence[float]]) -> AxisFit:
    """The total-least-squares line through 3D points: their centroid and the principal
    direction of their spread (the first right singular vector). Two points give the line
    through them."""
    p = _finite(points, "the points")
    if p.ndim != 2 or p.shape[1] != 3:
        raise FitError("an axis fit needs points with three coordinates each")
    n = int(p.shape[0])
    if n < 2:
        raise FitError(f"an axis fit needs at least 2 points, got {n}")
    centroid = p.mean(axis=0)
    centred = p - centroid
    _, singular, vt = np.linalg.svd(centred, full_matrices=False)
    if singular[0] <= 1e-12 * max(float(np.abs(p).max()), 1e-300):
        raise FitError("an axis fit needs points that differ")
    d = vt[0]
    if d[2] < 0 or (d[2] == 0 and (d[1] < 0 or (d[1] == 0 and d[0] < 0))):
        d = -d
    along = centred @ d
    dist = np.linalg.norm(centred - np.outer(along, d), axis=1)
    return AxisFit(
        origin=(float(centroid[0]), float(centroid[1]), float(centroid[2])),
        direction=(float(d[0]), float(d[1]), float(d[2])),
        residual_rms=float(math.sqrt(float(np.mean(dist * dist)))),
        max_residual=float(dist.max()), n=n)
