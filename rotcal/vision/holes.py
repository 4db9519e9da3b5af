"""A hole's rim in an image: its centre, its diameter (or its axes, inclined), its roundness.

How (docs/vision.md, "Holes"):
1. Start: the given centre, else the largest dark or bright blob clear of the image's
   border after an Otsu threshold of the smoothed image (a bore on a lit face is a dark
   blob, a backlit through-hole a bright one); its area gives the rim's radius roughly.
2. Rays: `rays` rays from the start. On each, the rim is the strongest step of the hole's
   sign (mean of the next `STEP_PX` minus the previous `STEP_PX`), within a band about the
   expected radius, on profiles sampled every 2·`SAMPLE_PX` by OpenCV's remap (bilinear;
   OpenCV 4 rounds positions to 1/32 px; one set of profiles for both signs). Step 3's
   windows are sampled every `SAMPLE_PX` by exact bilinear interpolation.
3. Locate, on each ray, by the polar area method: with the levels L inside and H outside
   the means over `PLATEAU_PX` just beyond a window r_a..r_b about the step, and
   f = (H − I)/(H − L) (1 in the bore, 0 on the face),
       r_e² = r_a² + 2 ∫_{r_a}^{r_b} f(r) r dr                                        (H1)
   (H1) is the radius of the disc whose area the blurred profile holds: exact for a
   circle seen from its centre, whatever the (symmetric) blur. A first pass with a
   `FIRST_WINDOW_PX` window measures the blur, a second uses ±(3.5σ + 1.5) px.
4. Fit: an ellipse, algebraic (direct least squares) then geometric (orthogonal distances,
   Levenberg–Marquardt), rejecting points beyond 3 robust standard deviations (MAD, at
   least `REJECT_FLOOR_PX`) and refitting until no point changes side: burrs, dust.
5. Again from the fitted centre, in a band about the fitted rim; then each point is moved by
   the blur's curvature bias (below) and refitted; a circle, fitted robustly on its own,
   is kept unless the ellipse explains the points significantly better (an F-test on the
   residuals); and the rays beside each run of rejected ones are dropped too.

Where the rim bends (curvature κ, the point at ρ from the rays' origin, the ray at ψ to the
rim's normal), a blur of variance σ² moves (H1) by (σ²/2ρ)·(1/cos²ψ − ρκ/cosψ): zero for a
circle seen from its centre, and for an ellipse it shrinks the major axis and grows the
minor one (−0.2 px and +0.15 px for axes 40 and 28 px at σ = 2 px) unless corrected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.vision.images import as_grey_2d, crop, full_scale, image_centre, scale_words
from rotcal.vision.types import (
    Hole,
    HolePolarity,
    HoleShape,
    NoHoleError,
    Region,
    VisionError,
)

FloatArray = npt.NDArray[np.float64]
BoolArray = npt.NDArray[np.bool_]

RAYS = 360  # rays from the start, evenly spread
SAMPLE_PX = 0.25  # sample spacing along a ray
STEP_PX = 2.0  # half-length of the step detector along a ray
PLATEAU_PX = 3.0  # length beyond the window whose mean is the level inside / outside
FIRST_WINDOW_PX = 8.0  # half-width of the first locating window
MAX_WINDOW_PX = 14.0  # the widest second window (blur σ ≈ 3.6 px)
BAND_PX = 4.0  # half-width of the second search band about the fitted rim (at least)
MIN_RIM_SHARE = 0.5  # this share of the rays must find the rim, and the fit must keep
MIN_BLOB_PX = 20  # a blob of fewer pixels is a speck, not a hole
BLOB_SMOOTHING_PX = 1.5  # Gaussian before the Otsu threshold that finds the start
REJECT_SIGMAS = 3.0
REJECT_FLOOR_PX = 0.05  # never reject closer to the fit than this
TROUGH_SHARE = 0.05  # a trough inside the rim this much of the step below the plateau
TREND_PX = 5.0  # the inside level's fall towards such a trough: a parabola over this length
FIRST_GAP_PX = 2.0  # the rim's blur σ assumed before the first window measures it
SHOULDER_PX = 1.5  # and reject this much of the rim either side of a rejected point
ELLIPSE_SIGNIFICANCE = 1e-3  # the F-test's level for keeping an ellipse over a circle
CIRCLE_KEEPS = 0.9  # a circle keeping fewer of the points than this share of the ellipse's
MIN_AXES_DIFFERENCE_PX = 0.05  # and its axes must differ by this (a circle's diameter is then
# within half of it of the major axis)
MIN_WIDTH_BLURS, MIN_WIDTH_PX = 5.0, 8.0  # a hole less than 5σ + 8 px across: refused
NEWTON_STEPS = 8  # for the closest point on an ellipse (points lie within a few px)
REMAP_LIMIT = 32767  # OpenCV's remap takes images and maps under this many px a side


@dataclass(frozen=True)
class _Ellipse:
    """Centre (u, v), semi-axes a, b (a along `angle`), angle in radians from +u to +v."""

    u: float
    v: float
    a: float
    b: float
    angle: float

    @property
    def params(self) -> FloatArray:
        return np.array([self.u, self.v, self.a, self.b, self.angle])

    def normalised(self) -> _Ellipse:
        """a ≥ b > 0 and the angle in (−π/2, π/2]."""
        a, b, angle = abs(self.a), abs(self.b), self.angle
        if b > a:
            a, b, angle = b, a, angle + math.pi / 2
        angle = math.remainder(angle, math.pi)
        if angle <= -math.pi / 2:
            angle += math.pi
        return _Ellipse(self.u, self.v, a, b, angle)

    def radius_towards(self, u0: float, v0: float, theta: FloatArray) -> FloatArray:
        """Distance from (u0, v0), inside, to the rim along each direction `theta`."""
        c, s = math.cos(self.angle), math.sin(self.angle)
        du, dv = u0 - self.u, v0 - self.v
        x0, y0 = c * du + s * dv, -s * du + c * dv
        dx = c * np.cos(theta) + s * np.sin(theta)
        dy = -s * np.cos(theta) + c * np.sin(theta)
        qa = (dx / self.a) ** 2 + (dy / self.b) ** 2
        qb = 2 * (x0 * dx / self.a**2 + y0 * dy / self.b**2)
        qc = (x0 / self.a) ** 2 + (y0 / self.b) ** 2 - 1.0
        result: FloatArray = (-qb + np.sqrt(np.maximum(qb * qb - 4 * qa * qc, 0.0))) / (2 * qa)
        return result


@dataclass(frozen=True)
class _Closest:
    """For each point: its signed distance from the ellipse (+ outside), the closest rim
    point's parameter t, and the outward unit normal there in the ellipse's frame."""

    distance: FloatArray
    t: FloatArray
    nx: FloatArray
    ny: FloatArray
    x: FloatArray  # the point in the ellipse's frame
    y: FloatArray


def _closest(e: _Ellipse, u: FloatArray, v: FloatArray) -> _Closest:
    """Orthogonal distances to the ellipse, by Newton's method on the rim parameter."""
    c, s = math.cos(e.angle), math.sin(e.angle)
    x = c * (u - e.u) + s * (v - e.v)
    y = -s * (u - e.u) + c * (v - e.v)
    a, b = e.a, e.b
    t = np.arctan2(a * y, b * x)
    for _ in range(NEWTON_STEPS):
        st, ct = np.sin(t), np.cos(t)
        g = a * x * st - b * y * ct - (a * a - b * b) * st * ct
        dg = a * x * ct + b * y * st - (a * a - b * b) * (ct * ct - st * st)
        t = t - g / np.where(np.abs(dg) > 1e-12, dg, 1e-12)
    nx, ny = b * np.cos(t), a * np.sin(t)
    norm = np.hypot(nx, ny)
    nx, ny = nx / norm, ny / norm
    distance = nx * (x - a * np.cos(t)) + ny * (y - b * np.sin(t))
    return _Closest(distance, t, nx, ny, x, y)


def _ellipse_residuals(p: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
    return _closest(_Ellipse(*p), u, v).distance


def _ellipse_jacobian(p: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
    """∂d/∂(u, v, a, b, angle) at the closest points held fixed (their own derivative is
    along the rim, normal to the distance)."""
    e = _Ellipse(*p)
    k = _closest(e, u, v)
    c, s = math.cos(e.angle), math.sin(e.angle)
    return np.column_stack([
        k.nx * -c + k.ny * s,
        k.nx * -s + k.ny * -c,
        -k.nx * np.cos(k.t),
        -k.ny * np.sin(k.t),
        k.nx * k.y - k.ny * k.x,
    ])


def _circle_residuals(p: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
    result: FloatArray = np.hypot(u - p[0], v - p[1]) - p[2]
    return result


def _circle_jacobian(p: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
    r = np.maximum(np.hypot(u - p[0], v - p[1]), 1e-12)
    return np.column_stack([-(u - p[0]) / r, -(v - p[1]) / r, -np.ones_like(u)])


def _algebraic_ellipse(u: FloatArray, v: FloatArray) -> _Ellipse | None:
    """The direct least-squares ellipse (Fitzgibbon et al., in Halíř and Flusser's stable
    form), in coordinates centred and scaled on the points; None when no ellipse fits."""
    mu, mv = float(np.mean(u)), float(np.mean(v))
    scale = float(np.sqrt(np.mean((u - mu) ** 2 + (v - mv) ** 2))) or 1.0
    x, y = (u - mu) / scale, (v - mv) / scale
    d1 = np.column_stack([x * x, x * y, y * y])
    d2 = np.column_stack([x, y, np.ones_like(x)])
    s1, s2, s3 = d1.T @ d1, d1.T @ d2, d2.T @ d2
    try:
        t = -np.linalg.solve(s3, s2.T)
    except np.linalg.LinAlgError:
        return None
    m = s1 + s2 @ t
    m = np.array([m[2] / 2, -m[1], m[0] / 2])
    vectors = np.real(np.linalg.eig(m)[1])
    condition = 4 * vectors[0] * vectors[2] - vectors[1] ** 2
    if not np.any(condition > 0):
        return None
    a1 = vectors[:, int(np.argmax(condition > 0))]
    A, B, C = a1
    D, E, F = t @ a1
    det = B * B - 4 * A * C
    if det >= 0:
        return None
    x0 = (2 * C * D - B * E) / det
    y0 = (2 * A * E - B * D) / det
    value = A * x0 * x0 + B * x0 * y0 + C * y0 * y0 + D * x0 + E * y0 + F
    angle = 0.5 * math.atan2(B, A - C)  # a principal axis
    c, s = math.cos(angle), math.sin(angle)
    along = A * c * c + B * c * s + C * s * s  # the quadratic form along each axis
    across = A * s * s - B * c * s + C * c * c
    if not (-value / along > 0 and -value / across > 0):
        return None
    a, b = math.sqrt(-value / along) * scale, math.sqrt(-value / across) * scale
    e = _Ellipse(x0 * scale + mu, y0 * scale + mv, a, b, angle)
    return e.normalised()


def _geometric(model: str, start: FloatArray, u: FloatArray, v: FloatArray) -> FloatArray:
    residuals = _ellipse_residuals if model == "ellipse" else _circle_residuals
    jacobian = _ellipse_jacobian if model == "ellipse" else _circle_jacobian
    if u.size <= start.size:
        return start
    from scipy import optimize  # imported only when a hole is measured: start-up time

    fit = optimize.least_squares(residuals, start, jac=jacobian, args=(u, v), method="lm",
                                 xtol=1e-10, ftol=1e-10)
    result: FloatArray = fit.x
    return result


@dataclass(frozen=True)
class _Fit:
    model: HoleShape
    params: FloatArray  # (u, v, a, b, angle) for an ellipse, (u, v, r) for a circle
    residual: FloatArray  # signed orthogonal distance of every point, px (+ outside)
    used: BoolArray

    def ellipse(self) -> _Ellipse:
        if self.model == "circle":
            u, v, r = self.params
            return _Ellipse(float(u), float(v), abs(float(r)), abs(float(r)), 0.0)
        return _Ellipse(*(float(p) for p in self.params)).normalised()

    def rss(self) -> float:
        return float(np.sum(self.residual[self.used] ** 2))


def _reject(residual: FloatArray, used: BoolArray) -> BoolArray:
    centre = float(np.median(residual[used]))
    mad = float(np.median(np.abs(residual[used] - centre)))
    limit = max(REJECT_SIGMAS * 1.4826 * mad, REJECT_FLOOR_PX)
    result: BoolArray = np.abs(residual - centre) <= limit
    return result


def _robust(model: HoleShape, start: FloatArray, u: FloatArray, v: FloatArray,
            used: BoolArray) -> _Fit:
    """Geometric fit with iterative 3-MAD rejection, from `start` on the points `used`."""
    residuals = _ellipse_residuals if model == "ellipse" else _circle_residuals
    params = _geometric(model, start, u[used], v[used])
    for _ in range(10):
        new_used = _reject(residuals(params, u, v), used)
        if np.array_equal(new_used, used) or new_used.sum() <= start.size:
            break
        used = new_used
        params = _geometric(model, params, u[used], v[used])
    return _Fit(model, params, residuals(params, u, v), used)


def _without_shoulders(fit: _Fit, theta: FloatArray, u: FloatArray, v: FloatArray,
                       variance: float) -> _Fit:
    """The fit again without the rays beside each run of three or more rejected ones,
    SHOULDER_PX of rim (or two blurs) either side: a burr or a speck spoils a run of rays
    whose ends stray too little to be rejected, and all lean one way. Short runs (noise)
    are left as they are, and so is the fit when it would keep under MIN_RIM_SHARE of the
    rays."""
    e = fit.ellipse()
    reach = max(SHOULDER_PX, 2 * math.sqrt(variance)) / max(math.sqrt(e.a * e.b), 1.0)
    rejected = ~fit.used
    in_run = rejected & np.roll(rejected, 1) & np.roll(rejected, -1)
    if not np.any(in_run):
        return fit
    gap = np.abs(np.angle(np.exp(1j * (theta[:, None] - theta[in_run][None, :]))))
    used = fit.used & (gap.min(axis=1) > reach)
    if used.sum() < MIN_RIM_SHARE * theta.size or np.array_equal(used, fit.used):
        return fit
    residuals = _ellipse_residuals if fit.model == "ellipse" else _circle_residuals
    params = _geometric(fit.model, fit.params, u[used], v[used])
    return _Fit(fit.model, params, residuals(params, u, v), used)


def _fit_ellipse(u: FloatArray, v: FloatArray, used: BoolArray | None = None) -> _Fit:
    """The robust geometric ellipse; from the algebraic one, or a circle's when none fits."""
    used = np.ones(u.size, dtype=bool) if used is None else used
    first = _algebraic_ellipse(u[used], v[used])
    if first is None or not math.isfinite(first.a) or first.a > 10 * np.ptp(u[used]) + 1:
        circle = _robust("circle", _kasa(u[used], v[used]), u, v, used)
        first = circle.ellipse()
        used = circle.used
    return _robust("ellipse", first.params, u, v, used)


def _kasa(u: FloatArray, v: FloatArray) -> FloatArray:
    """The algebraic (Kåsa) circle: (u, v, r) minimising Σ(ρ² − r²)²."""
    design = np.column_stack([u, v, np.ones_like(u)])
    (p, q, w), *_ = np.linalg.lstsq(design, u * u + v * v, rcond=None)
    cu, cv = p / 2, q / 2
    return np.array([cu, cv, math.sqrt(max(w + cu * cu + cv * cv, 0.0))])


def _independent(residual: FloatArray) -> float:
    """How many independent points `residual` (in order round the rim) amounts to: n·(1 − ρ)
    / (1 + ρ), ρ the correlation of neighbours. Neighbouring rays share pixels and noise,
    the more so the smaller the hole and the wider the blur."""
    n = residual.size
    centred = residual - residual.mean()
    denominator = float(np.sum(centred**2))
    rho = float(np.sum(centred * np.roll(centred, 1))) / denominator if denominator > 0 else 0.0
    rho = min(max(rho, 0.0), 0.99)
    return n * (1 - rho) / (1 + rho)


def _circle_or_ellipse(ellipse: _Fit, u: FloatArray, v: FloatArray) -> _Fit:
    """The circle unless the ellipse explains the points significantly better.

    Each is fitted robustly on its own (an ellipse bends to take in part of a burr that a
    circle rejects). The ellipse is kept when the circle keeps under CIRCLE_KEEPS of the
    ellipse's points, or when on the circle's points F = ((RSS_circle − RSS_ellipse)/2) /
    (RSS_ellipse/(n − 5)), n the independent points among them (`_independent`, F scaled to
    match), has a chance under a round rim below ELLIPSE_SIGNIFICANCE and the axes differ
    by MIN_AXES_DIFFERENCE_PX."""
    e = ellipse.ellipse()
    circle = _robust("circle", np.array([e.u, e.v, math.sqrt(e.a * e.b)]), u, v,
                     np.ones(u.size, dtype=bool))
    if circle.used.sum() < CIRCLE_KEEPS * ellipse.used.sum():
        return ellipse
    used = circle.used
    on_same = _geometric("ellipse", e.params, u[used], v[used])
    rss_e = float(np.sum(_ellipse_residuals(on_same, u[used], v[used]) ** 2))
    rss_c = circle.rss()
    n = int(used.sum())
    independent = _independent(circle.residual[used])
    if independent <= 6 or rss_e <= 0:
        significant = rss_c > rss_e
    else:
        from scipy.special import fdtrc  # the F distribution's tail; imported only here

        f = (rss_c - rss_e) / 2 / (rss_e / (n - 5)) * independent / n
        significant = bool(fdtrc(2, independent - 5, f) < ELLIPSE_SIGNIFICANCE)
    if significant and 2 * (e.a - e.b) >= MIN_AXES_DIFFERENCE_PX:
        return ellipse
    return circle


@dataclass(frozen=True)
class _Rays:
    """Rays from (u0, v0) in the patch; `theta` from +u towards +v."""

    u0: float
    v0: float
    theta: FloatArray

    def sample(self, patch: npt.NDArray[np.float32], radii: FloatArray) -> FloatArray:
        """Bilinear samples at `radii` (rays × samples, or samples for all rays); NaN
        outside the patch. Exact: what (H1) integrates."""
        from scipy import ndimage  # imported only when a hole is measured: start-up time

        u, v = self._points(radii)
        values = ndimage.map_coordinates(patch, [v.ravel(), u.ravel()], order=1,
                                         mode="nearest").reshape(u.shape).astype(np.float64)
        return _outside_nan(values, patch, u, v)

    def glance(self, patch: npt.NDArray[np.float32], radii: FloatArray) -> FloatArray:
        """As `sample`, by OpenCV's remap on the samples' bounding box, in a tenth of the
        time: its positions in float32 (and in OpenCV 4 rounded to 1/32 px), good enough to
        find the step that (H1) then locates exactly. Pixel centres lie at integers for
        both. Beyond remap's 32767 px, `sample`."""
        u, v = self._points(radii)
        rows, cols = patch.shape
        seen = np.isfinite(u) & np.isfinite(v)
        if not np.any(seen):
            return np.full(u.shape, np.nan)
        u0 = max(math.floor(float(np.min(u[seen]))), 0)
        v0 = max(math.floor(float(np.min(v[seen]))), 0)
        u1 = min(math.ceil(float(np.max(u[seen]))) + 1, cols)
        v1 = min(math.ceil(float(np.max(v[seen]))) + 1, rows)
        if u1 <= u0 or v1 <= v0:  # every sample outside the patch
            return np.full(u.shape, np.nan)
        if max(u1 - u0, v1 - v0, *u.shape) >= REMAP_LIMIT:
            return self.sample(patch, radii)
        values = cv2.remap(patch[v0:v1, u0:u1], (u - u0).astype(np.float32),
                           (v - v0).astype(np.float32), cv2.INTER_LINEAR,
                           borderMode=cv2.BORDER_REPLICATE).astype(np.float64)
        return _outside_nan(values, patch, u, v)

    def _points(self, radii: FloatArray) -> tuple[FloatArray, FloatArray]:
        r = radii if radii.ndim == 2 else np.broadcast_to(radii, (self.theta.size, radii.size))
        return (self.u0 + r * np.cos(self.theta)[:, None],
                self.v0 + r * np.sin(self.theta)[:, None])


def _outside_nan(values: FloatArray, patch: npt.NDArray[np.float32], u: FloatArray,
                 v: FloatArray) -> FloatArray:
    """`values` with NaN where (u, v) lies outside the patch (pixel centres at integers)."""
    rows, cols = patch.shape
    values[~((u >= 0) & (u <= cols - 1) & (v >= 0) & (v <= rows - 1))] = np.nan
    return values


@dataclass(frozen=True)
class _Search:
    """Step 2's step detector along every ray of a band, for either sign: `rise` is the mean
    of the next `STEP_PX` of samples minus the previous, at the step between samples j − 1
    and j (`j`), `complete` where all of them lie inside the patch and the band. A hole whose
    polarity is unknown reads both signs from one search."""

    rays: _Rays
    low: FloatArray  # the band's inner radius, per ray: sample 0
    j: npt.NDArray[np.intp]
    rise: FloatArray
    complete: BoolArray

    def strongest(self, sign: float, threshold: float) -> tuple[FloatArray, FloatArray]:
        """Per ray: the radius of the strongest step of `sign`, NaN where none reaches
        `threshold`; and its size."""
        response = np.where(self.complete, sign * self.rise, -np.inf)
        rays = self.rays.theta.size
        if response.shape[1] == 0:
            return np.full(rays, np.nan), np.zeros(rays)
        best = np.argmax(response, axis=1)
        strength = response[np.arange(rays), best]
        where = np.where(strength >= threshold, self.j[best] - 0.5, np.nan)
        return self.low + where * 2 * SAMPLE_PX, np.where(np.isfinite(strength), strength, 0.0)


def _search(patch: npt.NDArray[np.float32], rays: _Rays, band: tuple[FloatArray, FloatArray]
            ) -> _Search:
    """The band's profiles, every 2·SAMPLE_PX from its inner radius (per ray) to its outer,
    and the step detector along them."""
    low, high = band
    length = float(np.max(high - low))
    count = max(math.ceil(length / (2 * SAMPLE_PX)) + 1, 2)
    radii = low[:, None] + np.arange(count)[None, :] * 2 * SAMPLE_PX
    profiles = rays.glance(patch, radii)
    profiles[radii > high[:, None]] = np.nan
    m = max(1, round(STEP_PX / (2 * SAMPLE_PX)))  # samples each side of a step
    valid = np.isfinite(profiles)
    zeros = np.zeros((profiles.shape[0], 1))
    total = np.concatenate([zeros, np.cumsum(np.where(valid, profiles, 0.0), axis=1)], axis=1)
    inside = np.concatenate([zeros, np.cumsum(valid, axis=1)], axis=1)
    j = np.arange(m, profiles.shape[1] - m + 1)
    rise = ((total[:, j + m] - total[:, j]) - (total[:, j] - total[:, j - m])) / m
    complete = (inside[:, j + m] - inside[:, j - m]) == 2 * m
    return _Search(rays, low, j, rise, complete)


@dataclass(frozen=True)
class _Located:
    radius: FloatArray  # (H1) along each ray, NaN where not located
    step: FloatArray  # H − L (signed, outward)
    spread: FloatArray  # second moment of −df/dr about the rim, px²


def _locate(patch: npt.NDArray[np.float32], rays: _Rays, centre_r: FloatArray,
            half_window: float, sign: float, threshold: float, gap_px: float) -> _Located:
    """Step 3: (H1) on every ray whose window and plateaus lie inside the patch. Towards the
    centre the window stops short of it (a small hole's bore is narrower than the window)."""
    p = round(PLATEAU_PX / SAMPLE_PX)
    n_out = round(half_window / SAMPLE_PX)
    finite = centre_r[np.isfinite(centre_r)]
    room = float(np.quantile(finite, 0.1)) - PLATEAU_PX - 0.5 if finite.size else 0.0
    n_in = max(min(n_out, int(room / SAMPLE_PX)), 4)
    w_in, w_out = n_in * SAMPLE_PX, n_out * SAMPLE_PX
    offsets = np.arange(-n_in - p, n_out + p + 1) * SAMPLE_PX
    ok = np.isfinite(centre_r) & (centre_r - w_in - PLATEAU_PX >= 0)
    r0 = np.where(ok, centre_r, w_in + PLATEAU_PX + 1.0)
    radii = r0[:, None] + offsets[None, :]
    values = rays.sample(patch, radii)
    inner = values[:, :p].mean(axis=1)
    outer = values[:, -p:].mean(axis=1)
    r = radii[:, p:-p]
    ra = r0 - w_in
    leak = np.zeros_like(values)
    for _ in range(2):  # a trough's second time: the face's blur inside it taken out
        inside = _inside_level(values, radii, inner, outer, sign, p, n_in, gap_px, leak)
        step = outer - inside.foot
        good = ok & np.isfinite(step) & (sign * step >= threshold)
        span = outer[:, None] - inside.level
        safe = np.where(good[:, None] & (sign * span > 0), span, 1.0)
        f = (outer[:, None] - values[:, p:-p]) / safe
        f = np.where(np.arange(f.shape[1])[None, :] < inside.start[:, None], 1.0, f)
        # trapezoid rule for ∫ f r dr over the window
        integral = np.sum((f[:, 1:] * r[:, 1:] + f[:, :-1] * r[:, :-1]) / 2,
                          axis=1) * SAMPLE_PX
        squared = ra * ra + 2 * integral
        located = np.sqrt(np.where(squared > 0, squared, np.nan))
        if not np.any(good & inside.trough):
            break
        leak = _mirrored(f, r, radii, located)
    ok = good & np.isfinite(located) & (located > ra) & (located < r0 + w_out)
    drop = -np.diff(f, axis=1)
    mids = (r[:, 1:] + r[:, :-1]) / 2
    weight = np.sum(drop, axis=1)
    spread = np.sum(drop * (mids - located[:, None]) ** 2, axis=1) / np.where(
        np.abs(weight) > 1e-9, weight, np.nan)
    return _Located(np.where(ok, located, np.nan), step, spread)


class _Inside(NamedTuple):
    foot: FloatArray  # the level inside at the step's foot (the plateau's, or a trough's)
    level: FloatArray  # the level inside under each window sample
    start: npt.NDArray[np.intp]  # the window sample (H1) integrates from (f = 1 before it)
    trough: BoolArray  # the rays whose inside dips into a trough


def _inside_level(values: FloatArray, radii: FloatArray, inner: FloatArray,
                  outer: FloatArray, sign: float, p: int, n_in: int, gap_px: float,
                  leak: FloatArray) -> _Inside:
    """The level inside the rim, per ray.

    A blind hole's lit bottom, seen through the mouth, is clipped by it: the bottom's
    blurred light falls towards the rim (to about half at the rim: the share of each
    pixel's cone that the wall does not take), so just inside it lies a trough, where that
    fall meets the face's own blurred edge, and the inner plateau reads neither. Where the
    inner side's extreme of the hole's sign lies beyond the plateau by more than
    `TROUGH_SHARE` of the step, the level inside follows the fall (`_fall`) across the rim,
    and the window starts where the fall was read; the trough's own level, from the trough
    on, where the inside does not fall towards the face. Elsewhere (a step between two
    plateaus) the level is the plateau's."""
    side = sign * values[:, p:p + n_in + 1]  # the inner window, the hole's side low
    filled = np.where(np.isfinite(side), side, np.inf)
    at = np.argmin(filled, axis=1)
    rows = np.arange(filled.shape[0])
    low = filled[rows, at]
    trough = (sign * inner - low) > TROUGH_SHARE * (sign * outer - low)
    trough &= np.isfinite(low)
    end = np.maximum(p + at - round(gap_px / SAMPLE_PX), round(TREND_PX / SAMPLE_PX))
    fall, falls = _fall(values, radii, outer, sign, p, end, leak)
    level = np.where(trough[:, None],
                     sign * np.where(falls[:, None], fall, low[:, None]), inner[:, None])
    start = np.where(falls, np.maximum(end - p, 0), at)
    return _Inside(np.where(trough, sign * low, inner), level,
                   np.where(trough, start, 0), trough)


def _fall(values: FloatArray, radii: FloatArray, outer: FloatArray, sign: float, p: int,
          end: npt.NDArray[np.intp], leak: FloatArray) -> tuple[FloatArray, BoolArray]:
    """The inside light's fall towards the rim (the hole's sign low) under each window
    sample from `end` (a column of `values`, the rim's blur σ inside the trough) on, and
    the rays where it falls: a parabola through the `TREND_PX` of samples that end there
    (clear of most of the face's blur; what that blur still lends them, `leak`, taken
    out), carried on outwards and never rising (the light the wall lets pass only wanes)."""
    rows = np.arange(values.shape[0])
    cols = end[:, None] - np.arange(round(TREND_PX / SAMPLE_PX) + 1)[None, :]
    x = radii[rows[:, None], cols] - radii[rows, end][:, None]  # ≤ 0, from the segment's end
    kept = 1.0 - leak[rows[:, None], cols]  # the share of each cone the face does not take
    y = sign * (outer[:, None] - (outer[:, None] - values[rows[:, None], cols]) / kept)
    powers = x[:, :, None] ** np.arange(3)[None, None, :]  # 1, x, x²
    normal = np.einsum("rki,rkj->rij", powers, powers)
    fine = np.all(np.isfinite(y), axis=1)
    rhs = np.einsum("rki,rk->ri", powers, np.where(fine[:, None], y, 0.0))
    coef = np.linalg.solve(normal, rhs[:, :, None])[:, :, 0]
    xr = radii[:, p:-p] - radii[rows, end][:, None]
    fall = coef[:, :1] + coef[:, 1:2] * xr + coef[:, 2:] * xr**2
    fall = np.minimum.accumulate(np.where(xr >= 0, fall, np.inf), axis=1)
    return fall, fine & (coef[:, 1] < 0)


def _mirrored(f: FloatArray, r: FloatArray, radii: FloatArray, located: FloatArray
              ) -> FloatArray:
    """The face's blurred share inside the rim under each of `radii` (per ray; `f` sampled
    at `r`): f at the mirror image about the rim located (a blurred edge is symmetric:
    what the face lacks at r_e + x, its blur lends at r_e − x); 0 from the rim out and
    where none is located, and at most a half."""
    at = (2 * located[:, None] - radii - r[:, :1]) / SAMPLE_PX
    at = np.where(np.isfinite(at), np.clip(at, 0, f.shape[1] - 1), f.shape[1] - 1)
    i = np.minimum(at.astype(np.intp), f.shape[1] - 2)
    w = at - i
    rows = np.arange(f.shape[0])[:, None]
    mirror = (1 - w) * f[rows, i] + w * f[rows, i + 1]
    inside = radii < located[:, None]
    return np.where(inside & np.isfinite(mirror), np.clip(mirror, 0.0, 0.5), 0.0)


def _second_window(spread: FloatArray) -> tuple[float, float]:
    """The blur σ (px) from the spreads, and the window it asks for: ±(3.5σ + 1.5) px."""
    finite = spread[np.isfinite(spread)]
    sigma = math.sqrt(max(float(np.median(finite)), 0.25)) if finite.size else 2.0
    return sigma, min(MAX_WINDOW_PX, 3.5 * sigma + 1.5)


def _rim_geometry(e: _Ellipse, rays: _Rays, radius: FloatArray) -> tuple[FloatArray,
                                                                         FloatArray]:
    """Where each ray meets the ellipse at `radius`: the cosine of its angle ψ to the rim's
    normal (at least 0.2), and the rim's curvature κ (1/px)."""
    k = _closest(e, rays.u0 + radius * np.cos(rays.theta), rays.v0 + radius * np.sin(rays.theta))
    c, s = math.cos(e.angle), math.sin(e.angle)
    cos_psi = np.clip((c * k.nx - s * k.ny) * np.cos(rays.theta)
                      + (s * k.nx + c * k.ny) * np.sin(rays.theta), 0.2, 1.0)
    st, ct = np.sin(k.t), np.cos(k.t)
    curvature = e.a * e.b / (e.a**2 * st**2 + e.b**2 * ct**2) ** 1.5
    return cos_psi, curvature


@dataclass(frozen=True)
class _Start:
    u: float
    v: float
    polarity: HolePolarity
    radius: float | None  # about the rim's, when known


def _otsu(smooth: npt.NDArray[np.float32]) -> float:
    low, high = float(smooth.min()), float(smooth.max())
    work = np.subtract(smooth, np.float32(low))  # as (smooth − low) / (high − low) · 255,
    np.divide(work, np.float32(high - low), out=work)  # float32, without the temporaries
    np.multiply(work, np.float32(255), out=work)
    scaled = np.rint(work, out=work).astype(np.uint8)
    level, _ = cv2.threshold(scaled, 0, 255, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return low + (float(level) + 0.5) / 255 * (high - low)


def _find_start(patch: npt.NDArray[np.float32], start: tuple[float, float] | None,
                polarity: HolePolarity | None, radius: float | None, threshold: float,
                scale: float) -> _Start:
    """Step 1: where the rays start, the polarity, and about how far the rim is."""
    smooth = np.asarray(cv2.GaussianBlur(patch, (0, 0), BLOB_SMOOTHING_PX), dtype=np.float32)
    spread = float(smooth.max() - smooth.min())
    if spread < threshold:
        raise NoHoleError(
            f"no hole in view: the image's grey levels span {spread:.4g} grey levels, under "
            f"the {threshold:.4g} a rim needs ({scale_words(scale)})")
    if start is not None:
        return _start_at(smooth, start, polarity, radius)
    cut = _otsu(smooth)
    rows, cols = patch.shape
    wanted: tuple[HolePolarity, ...] = ("dark", "bright") if polarity is None else (polarity,)
    best: tuple[int, float, float, HolePolarity] | None = None
    for kind in wanted:
        mask = smooth < cut if kind == "dark" else smooth >= cut
        count, _, blob_stats, centroids = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
        for label in range(1, count):
            area = int(blob_stats[label, cv2.CC_STAT_AREA])
            if area < MIN_BLOB_PX or _touches_border(blob_stats[label], rows, cols):
                continue
            if best is None or area > best[0]:
                best = (area, float(centroids[label][0]), float(centroids[label][1]), kind)
    if best is None:
        which = "" if polarity is None else f" {polarity}"
        raise NoHoleError(
            f"no{which} hole in view: no{which} blob of {MIN_BLOB_PX} px or more stands "
            "clear of the image's border (give the start, or a region around the hole)")
    area, u, v, kind = best
    return _Start(u, v, kind, radius if radius is not None else math.sqrt(area / math.pi))


def _start_at(smooth: npt.NDArray[np.float32], start: tuple[float, float],
              polarity: HolePolarity | None, radius: float | None) -> _Start:
    """Step 1 from a given start: the polarity its pixel shows (unless given) and the
    radius of the blob it lies in (unless known); the threshold and the blobs only where
    one of them is needed."""
    if polarity is not None and radius is not None:
        return _Start(float(start[0]), float(start[1]), polarity, radius)
    cut = _otsu(smooth)
    iu, iv = round(start[0]), round(start[1])
    if polarity is None:
        polarity = "dark" if smooth[iv, iu] < cut else "bright"
    if radius is None:
        mask = smooth < cut if polarity == "dark" else smooth >= cut
        _, labels, blob_stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8))
        label = labels[iv, iu]
        if label > 0 and not _touches_border(blob_stats[label], *smooth.shape):
            radius = math.sqrt(blob_stats[label, cv2.CC_STAT_AREA] / math.pi)
    return _Start(float(start[0]), float(start[1]), polarity, radius)


def _touches_border(blob: npt.NDArray[Any], rows: int, cols: int) -> bool:
    left, top = blob[cv2.CC_STAT_LEFT], blob[cv2.CC_STAT_TOP]
    return bool(left == 0 or top == 0 or left + blob[cv2.CC_STAT_WIDTH] == cols
                or top + blob[cv2.CC_STAT_HEIGHT] == rows)


@dataclass(frozen=True)
class _Pass:
    rays: _Rays
    located: _Located
    sigma: float


def _ray_pass(patch: npt.NDArray[np.float32], search: _Search, sign: float, threshold: float,
              scale: float, whole: bool = True) -> _Pass:
    """Steps 2 and 3 from one origin: the strongest step of `sign` along the `search`'s
    rays, then (H1) twice (the second window from the first's blur). `whole`: NoHoleError
    unless the step shows on MIN_RIM_SHARE of the rays (else any share)."""
    rays = search.rays
    centre_r, strength = search.strongest(sign, threshold)
    missing = int(np.sum(~np.isfinite(centre_r)))
    if whole and missing > (1 - MIN_RIM_SHARE) * rays.theta.size:
        finite = strength[strength > 0]
        typical = float(np.median(finite)) if finite.size else 0.0
        raise NoHoleError(
            f"no rim found on {missing} of {rays.theta.size} rays: is the hole in view? "
            f"(the steps along the rays are {typical:.4g} grey levels at the median, "
            f"{threshold:.4g} needed; {scale_words(scale)})")
    first = _locate(patch, rays, centre_r, FIRST_WINDOW_PX, sign, threshold, FIRST_GAP_PX)
    sigma, window = _second_window(first.spread[np.isfinite(first.radius)])
    guide = np.where(np.isfinite(first.radius), first.radius, centre_r)
    final = _locate(patch, rays, guide, window, sign, threshold, sigma)
    return _Pass(rays, final, sigma)


_OTHER: dict[HolePolarity, HolePolarity] = {"dark": "bright", "bright": "dark"}


def _sign(kind: HolePolarity) -> float:
    """+1 for a dark bore on a lit face, −1 for a bright (backlit) one: the step's sign."""
    return 1.0 if kind == "dark" else -1.0


Polarities = tuple[HolePolarity, ...]
"""The rim's step signs: one polarity, or both, each on its own part of the rim."""


def _outer_rim(patch: npt.NDArray[np.float32], search: _Search, kinds: Polarities,
               threshold: float, scale: float) -> tuple[HolePolarity, _Pass]:
    """The first pass of each polarity in `kinds` that finds a rim; the outermost (by the
    median radius) when both do. The rim bounds the lit face: a blind hole's bottom, lit
    and seen through the mouth, may be brighter than the face around it (it faces the
    coaxial light squarer), so the start shows "bright" and the bottom's own edge, inside
    the rim, is a bright-to-dark step; the mouth's edge is the dark-to-face step beyond it."""
    passes: list[tuple[float, HolePolarity, _Pass]] = []
    error: NoHoleError | None = None
    for kind in kinds:
        try:
            p = _ray_pass(patch, search, _sign(kind), threshold, scale)
        except NoHoleError as e:
            error = error or e
            continue
        radius = p.located.radius[np.isfinite(p.located.radius)]
        if radius.size >= max(MIN_RIM_SHARE * search.rays.theta.size, 6):
            passes.append((float(np.median(radius)), kind, p))
    if not passes:
        raise error if error is not None else _too_few(0, search.rays.theta.size,
                                                         "the rim was located")
    _, kind, best = max(passes, key=lambda t: t[0])
    return kind, best


def _most_rays(p: _Pass) -> HolePolarity:
    """The polarity of most of a merged pass's rim (the sign of each ray's step, H − L)."""
    step = p.located.step[np.isfinite(p.located.radius)]
    return "dark" if np.sum(step > 0) >= np.sum(step < 0) else "bright"


def _signed_pass(patch: npt.NDArray[np.float32], search: _Search, kinds: Polarities,
                 threshold: float, scale: float) -> _Pass:
    """A pass with the step of the one polarity in `kinds`, or with both (`_merged`)."""
    if len(kinds) == 1:
        return _ray_pass(patch, search, _sign(kinds[0]), threshold, scale)
    return _merged([_ray_pass(patch, search, _sign(k), threshold, scale, whole=False)
                    for k in kinds])


def _merged(passes: list[_Pass]) -> _Pass:
    """Ray by ray, the outermost rim any of the passes located (the rim bounds the lit
    face). A blind hole's lit bottom on a face whose shading crosses the bottom's level
    (a face turned 30° from the view, on a tube that turns further away across the
    frame) is brighter than the face on one side of the rim and about as bright on the
    other, where only the dark trough inside the mouth shows: the step is "bright" on one
    part of the rim and "dark" on the other, neither on half the rays."""
    radius = np.stack([p.located.radius for p in passes])
    pick = np.argmax(np.where(np.isfinite(radius), radius, -np.inf), axis=0)
    rays = np.arange(radius.shape[1])

    def chosen(field: str) -> FloatArray:
        picked: FloatArray = np.stack([getattr(p.located, field) for p in passes])[pick, rays]
        return picked
    located = _Located(chosen("radius"), chosen("step"), chosen("spread"))
    return _Pass(passes[0].rays, located, max(p.sigma for p in passes))


def _points(p: _Pass, found: BoolArray) -> tuple[FloatArray, FloatArray]:
    """The rim points (patch pixels) on the rays that found the rim."""
    radius, theta = p.located.radius[found], p.rays.theta[found]
    return p.rays.u0 + radius * np.cos(theta), p.rays.v0 + radius * np.sin(theta)


def _enough(found: BoolArray, rays: int, what: str) -> None:
    if found.sum() < max(MIN_RIM_SHARE * rays, 6):
        raise _too_few(int(found.sum()), rays, what)


def _too_few(found: int, rays: int, what: str) -> NoHoleError:
    return NoHoleError(
        f"no round rim: {what} on only {found} of {rays} rays "
        f"({math.ceil(MIN_RIM_SHARE * rays)} needed; a hole at the image's border, or "
        "too small for its blur?)")


def find_hole(
    image: npt.NDArray[Any],
    *,
    start: tuple[float, float] | None = None,
    polarity: HolePolarity | None = None,
    region: Region | None = None,
    expected_diameter_px: float | None = None,
    min_contrast: float = 0.1,
    rays: int = RAYS,
    full_scale_level: float | None = None,
    centre: tuple[float, float] | None = None,
) -> Hole:
    """Find one hole's rim: its centre, diameter or axes, orientation and roundness.

    `image`: 2-D uint8/uint16/float array. `start`: a point inside the hole, (u, v) in the
    whole image's pixels; None finds the largest blob clear of the border. `polarity`:
    "dark" (a bore on a lit face), "bright" (a backlit hole), None to take what the start
    shows. `expected_diameter_px` narrows the first search to 0.4–2× its radius.
    `min_contrast`: the smallest rim step accepted (median), a fraction of full scale — the
    dtype's maximum for integers, the image's for floats, or `full_scale_level`.
    `centre` (u, v), in the image's pixels, is where the offsets are measured from in place
    of the image centre (a window's sensor centre, machine.Window.centre_px); positions
    and points stay in the image's own pixels.

    Raises NoHoleError when no rim is found (with what was missing), VisionError for a bad
    argument or region.
    """
    if polarity not in (None, "dark", "bright"):
        raise VisionError(f"polarity {polarity!r}: dark or bright expected")
    if rays < 12:
        raise VisionError(f"{rays} rays: at least 12 needed")
    if expected_diameter_px is not None and not expected_diameter_px > 0:
        raise VisionError(f"expected diameter {expected_diameter_px} px: must be positive")
    grey = as_grey_2d(image, "hole")
    scale = full_scale_level if full_scale_level is not None else full_scale(grey)
    patch = np.ascontiguousarray(crop(grey, region, "hole"), dtype=np.float32)
    u_off, v_off = (region.u0, region.v0) if region is not None else (0, 0)
    rows, cols = patch.shape
    local = None
    if start is not None:
        local = (start[0] - u_off, start[1] - v_off)
        if not (0 <= local[0] <= cols - 1 and 0 <= local[1] <= rows - 1):
            raise VisionError(f"start ({start[0]:g}, {start[1]:g}) px lies outside the "
                              f"{'region' if region is not None else 'image'}")
    threshold = min_contrast * scale
    radius = None if expected_diameter_px is None else expected_diameter_px / 2
    origin = _find_start(patch, local, polarity, radius, 0.5 * threshold, scale)
    theta = np.arange(rays, dtype=np.float64) * (2 * math.pi / rays)
    if origin.radius is not None:
        low = np.full(rays, max(0.0, 0.4 * origin.radius))
        high = np.full(rays, 2.0 * origin.radius + STEP_PX)
    else:
        low, high = np.zeros(rays), np.full(rays, math.hypot(rows, cols))
    search = _search(patch, _Rays(origin.u, origin.v, theta), (low, high))
    tried = ((origin.polarity,) if polarity is not None else
             (origin.polarity, _OTHER[origin.polarity]))
    image_c = image_centre(grey) if centre is None else centre
    try:
        kind, first = _outer_rim(patch, search, tried, 0.5 * threshold, scale)
        return _rim_from(patch, first, (kind,), threshold, scale, image_c, (u_off, v_off))
    except NoHoleError as error:
        if len(tried) == 1:
            raise
        # neither polarity alone: both together, ray by ray (_merged)
        merged = _signed_pass(patch, search, tried, 0.5 * threshold, scale)
        try:
            return _rim_from(patch, merged, tried, threshold, scale, image_c, (u_off, v_off))
        except NoHoleError:
            raise error from None


def _rim_from(patch: npt.NDArray[np.float32], first: _Pass, kinds: Polarities,
              threshold: float, scale: float, image_c: tuple[float, float],
              offset: tuple[int, int]) -> Hole:
    """Steps 4 and 5 from the first pass's rim, the step's signs `kinds`."""
    rays = first.rays.theta.size
    found = np.isfinite(first.located.radius)
    _enough(found, rays, "the rim was located")
    u, v = _points(first, found)
    fit = _fit_ellipse(u, v)
    e = fit.ellipse()
    # Step 5: again from the fitted centre, in a band about the fitted rim.
    again = _Rays(e.u, e.v, first.rays.theta)
    expected = e.radius_towards(e.u, e.v, first.rays.theta)
    margin = np.maximum(BAND_PX + 2 * first.sigma, 0.15 * expected)
    band = (np.maximum(expected - margin, 0.0), expected + margin)
    second = _signed_pass(patch, _search(patch, again, band), kinds, 0.5 * threshold, scale)
    kind = kinds[0] if len(kinds) == 1 else _most_rays(second)
    return _result(second, image_c, offset, kind, threshold, scale)


def _result(p: _Pass, image_c: tuple[float, float], offset: tuple[int, int],
            polarity: HolePolarity, threshold: float, scale: float) -> Hole:
    """Step 5's fits and the Hole: corrected for the blur's curvature bias, circle or ellipse."""
    rays = p.rays.theta.size
    found = np.isfinite(p.located.radius)
    _enough(found, rays, "the rim was located")
    radius = p.located.radius[found]
    u, v = _points(p, found)
    sub = _Rays(p.rays.u0, p.rays.v0, p.rays.theta[found])
    raw = _fit_ellipse(u, v)
    e = raw.ellipse()
    cos_psi, curvature = _rim_geometry(e, sub, radius)
    variance = max(float(np.median((p.located.spread[found] * cos_psi**2)[raw.used])), 0.0)
    rho = np.maximum(radius, 1.0)  # (H1)'s shift where the rim bends (module docstring)
    corrected = radius - variance / (2 * rho) * (1 / cos_psi**2 - rho * curvature / cos_psi)
    u, v = sub.u0 + corrected * np.cos(sub.theta), sub.v0 + corrected * np.sin(sub.theta)
    fit = _circle_or_ellipse(_fit_ellipse(u, v, raw.used), u, v)
    fit = _without_shoulders(fit, sub.theta, u, v, variance)
    _enough(fit.used, rays, "the points lie on one ellipse")
    step = float(np.median(np.abs(p.located.step[found][fit.used])))
    if step < threshold:
        raise NoHoleError(
            f"no hole in view: the rim's step ({step:.4g} grey levels, {step / scale:.1%} of "
            f"{scale_words(scale)}) is under the minimum contrast ({threshold / scale:.0%})")
    e = fit.ellipse()
    blur = math.sqrt(variance)
    narrowest = MIN_WIDTH_BLURS * blur + MIN_WIDTH_PX
    if 2 * e.b < narrowest:
        raise VisionError(
            f"the hole is too small for its blur: {2 * e.b:.1f} px across, with the rim "
            f"blurred by σ ≈ {blur:.2f} px; the bore's own level shows only in a hole at "
            f"least 5σ + 8 = {narrowest:.1f} px across (focus, or more pixels on the hole)")
    used_res = fit.residual[fit.used]
    u0, v0 = offset
    centre_u, centre_v = e.u + u0, e.v + v0
    circle = fit.model == "circle"
    return Hole(
        shape=fit.model,
        polarity=polarity,
        centre_u_px=centre_u,
        centre_v_px=centre_v,
        offset_u_px=centre_u - image_c[0],
        offset_v_px=centre_v - image_c[1],
        diameter_px=2 * e.a,
        major_px=2 * e.a,
        minor_px=2 * e.b,
        orientation_deg=0.0 if circle else math.degrees(e.angle),
        tilt_deg=0.0 if circle else math.degrees(math.acos(min(e.b / e.a, 1.0))),
        contrast=step / scale,
        blur_px=blur,
        roundness_rms_px=float(np.sqrt(np.mean(used_res**2))),
        roundness_pv_px=float(np.ptp(used_res)),
        rays=rays,
        points_found=int(found.sum()),
        points_used=int(fit.used.sum()),
        points=tuple(zip((u[fit.used] + u0).tolist(), (v[fit.used] + v0).tolist(),
                         strict=True)),
        rejected=tuple(zip((u[~fit.used] + u0).tolist(), (v[~fit.used] + v0).tolist(),
                           strict=True)),
    )

