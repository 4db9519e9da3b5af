"""The focus curve's peak: where a focus measure is largest, to a fraction of the step.

Model (docs/vision.md, "Focus-curve peak"). A face with a broadband texture, blurred by a
Gaussian of width σ_b and measured by a Laplacian of Gaussian of width σ_s, has a Laplacian
energy ∝ (σ_b² + σ_s²)^−3; with a defocus blur that grows like a beam waist,
σ_b² = σ0²·(1 + (2Δx/DOF)²), the curve is

    M(x) = B + A · (1 + ((x − x0)/w)²)^−p                                            (F1)

with B the noise floor, p = 3 for white texture and other values for real textures and
lenses. (F1) is fitted by weighted least squares (each residual relative to its sample, as
the measure's noise is a near-constant fraction of it) over the samples on the peak's side
of the floor, A and B solved linearly for each trial (x0, w, p). The fit is symmetric about
x0, so it does not pull x0 towards the denser side of an uneven sampling, which a
three-point parabola through the top samples does.

Before a fit, the curve must show a peak: the largest sample must stand clear of the
others' floor (`min_peak_ratio`) and must not be the first or the last sample.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from rotcal.vision.types import FocusError

FloatArray = npt.NDArray[np.float64]

KEEP_FRACTION = 0.05
"""Samples above this fraction of the way from the floor to the top enter the fit."""
MIN_EXPLAINED = 0.85
"""A fit of (F1) must explain this share of the samples' relative scatter about a constant;
a curve of noise alone, 15 samples, stays under it but for about 1 in 1500 (docs/vision.md)."""
_FLAT = (
    "focus curve is flat: no sample is clearly sharper than the rest (is the face in view, "
    "textured and lit, and the range wide enough?)"
)


@dataclass(frozen=True)
class FocusPeak:
    """A fitted focus peak: position (mm), the half width at half height above the floor
    (mm), the model's name and how many samples it was fitted to."""

    position_mm: float
    half_width_mm: float
    model: str
    samples_used: int
    explained: float = math.nan  # share of the samples' relative scatter the fit explains


def _check_curve(x: FloatArray, m: FloatArray, min_peak_ratio: float) -> int:
    """The index of the curve's top; FocusError when the curve shows no interior peak."""
    if x.size < 3:
        raise FocusError(f"focus curve: {x.size} samples, at least 3 are needed")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(m))):
        raise FocusError("focus curve: a position or a measure is not a finite number")
    if np.any(np.diff(x) <= 0):
        raise FocusError("focus curve: two samples share a position")
    if np.any(m < 0):
        raise FocusError("focus curve: a focus measure is negative")
    top = int(np.argmax(m))
    floor = float(np.min(m))
    if m[top] <= floor * min_peak_ratio or m[top] <= 0:
        raise FocusError(_FLAT)
    if top in (0, x.size - 1):
        end = "lower" if top == 0 else "upper"
        raise FocusError(
            f"focus curve peaks at the {end} end of the range ({x[top]:.4f} mm): best focus "
            "lies outside it; widen or move the range"
        )
    return top


@dataclass(frozen=True)
class _Curve:
    """The samples a fit of (F1) sees: scaled positions `u`, each residual's weight, the
    weighted measures, and the unit vector along the weights (B's column of the design)."""

    u: FloatArray
    weights: FloatArray
    target: FloatArray
    floor_column: FloatArray

    @classmethod
    def of(cls, u: FloatArray, measures: FloatArray, weights: FloatArray) -> _Curve:
        return cls(u, weights, measures * weights, weights / math.sqrt(float(weights @ weights)))


@dataclass(frozen=True)
class _Trials:
    """(F1) at K parameter sets (x0, log w, log p) at once, A and B solved for each: half
    the sum of the squared weighted residuals, the residuals, A, and the residuals'
    Jacobian in (x0, log w, log p) with A and B held at their solution, projected off the
    design's columns (Kaufman's variable projection: the cost's gradient is exact, its
    Gauss-Newton matrix nearly so). Shapes (K, 3), (K,), (K, n), (K,), (K, n, 3)."""

    params: FloatArray
    cost: FloatArray
    residual: FloatArray
    a: FloatArray
    jacobian: FloatArray

    def where(self, mask: npt.NDArray[np.bool_], other: _Trials) -> _Trials:
        """`other`'s trials where `mask`, these elsewhere."""
        return _Trials(*(np.where(mask.reshape((-1,) + (1,) * (mine.ndim - 1)), theirs, mine)
                         for mine, theirs in zip(self.fields(), other.fields(), strict=True)))

    def fields(self) -> tuple[FloatArray, ...]:
        return self.params, self.cost, self.residual, self.a, self.jacobian


def _trials(curve: _Curve, params: FloatArray) -> _Trials:
    """A and B by a two-column Gram-Schmidt (stable where the shape is nearly constant over
    the samples, as a wide trial peak makes it), for every row of `params` at once."""
    width_power = np.exp(params[:, 1:])
    w, p = width_power[:, :1], width_power[:, 1:]
    t = (curve.u - params[:, :1]) / w
    q = 1.0 + t * t
    shape = q ** (-p)
    e1 = curve.floor_column
    column = curve.weights * shape
    v = column - (column @ e1)[:, None] * e1
    vv = np.einsum("kn,kn->k", v, v)
    usable = vv > 0
    vv_or_one = np.where(usable, vv, 1.0)
    a = usable * (v @ curve.target) / vv_or_one
    residual = a[:, None] * v + float(curve.target @ e1) * e1 - curve.target
    slope = 2.0 * p * shape / q  # −2 ∂shape/∂q
    weighted = np.empty((*shape.shape, 3))
    weighted[:, :, 0] = slope * t / w
    weighted[:, :, 1] = slope * t * t
    weighted[:, :, 2] = -p * np.log(q) * shape
    weighted *= curve.weights[:, None]
    weighted -= e1[:, None] * np.einsum("n,kni->ki", e1, weighted)[:, None, :]
    weighted -= v[:, :, None] * (np.einsum("kn,kni->ki", v, weighted) / vv_or_one[:, None])[
        :, None, :]
    cost = 0.5 * np.einsum("kn,kn->k", residual, residual)
    return _Trials(params, cost, residual, a, a[:, None, None] * weighted)


MAX_ITERATIONS = 200
"""Trust-region steps before a start counts as not converged."""
_STEP_TOLERANCE = 1e-10  # relative step in the scaled parameters that ends a start
_COST_TOLERANCE = 1e-14  # relative fall of the cost that ends it
_SECULAR_ITERATIONS = 8  # Newton steps on the trust region's secular equation, at most
_RELATIVE_EIGENVALUE_FLOOR = 1e-15  # the least eigenvalue a step divides by, of the largest
_TINY = 1e-300  # and of any


def _lengths(rows: FloatArray) -> FloatArray:
    """The Euclidean length of each row."""
    lengths: FloatArray = np.sqrt(np.einsum("ki,ki->k", rows, rows))
    return lengths


def _trust_region_steps(normal: FloatArray, gradient: FloatArray, radius: FloatArray
                        ) -> tuple[FloatArray, FloatArray]:
    """The steps δ minimising gᵀδ + ½ δᵀNδ with |δ| ≤ radius, one per row: the Gauss-Newton
    step where it fits, else −(N + λI)⁻¹g with λ from Newton's method on the secular
    equation 1/|δ(λ)| = 1/radius (Moré and Sorensen), in N's eigenvectors. And the fall of
    the cost the Gauss-Newton step itself promises, ½ gᵀN⁻¹g."""
    values, vectors = np.linalg.eigh(normal)
    floor = _RELATIVE_EIGENVALUE_FLOOR * values[:, -1:] + _TINY  # eigh sorts them up
    along = np.einsum("kji,kj->ki", vectors, gradient)
    promised = 0.5 * np.einsum("ki,ki->k", along, along / np.maximum(values, floor))
    shift = np.zeros(radius.shape)
    for _ in range(_SECULAR_ITERATIONS):
        denominator = np.maximum(values + shift[:, None], floor)
        scaled = along / denominator
        norm_squared = np.einsum("ki,ki->k", scaled, scaled)
        outside = norm_squared > (radius * (1.0 + 1e-3)) ** 2
        if not np.any(outside):
            break
        norm = np.sqrt(norm_squared)
        slope = np.einsum("ki,ki->k", scaled, scaled / denominator)
        shift = np.where(outside, shift + (norm / radius - 1.0) * norm_squared
                         / np.where(outside, slope, 1.0), shift)
    step: FloatArray = -np.einsum("kij,kj->ki", vectors, scaled)
    return step, promised


def _into_bounds(params: FloatArray, step: FloatArray, lower: FloatArray, upper: FloatArray
                 ) -> FloatArray:
    """`params` + `step`, the step shortened to the first bound it crosses: clipping it
    coordinate by coordinate instead would leave the floor of a valley that runs across the
    bounds (w and p together, towards a Gaussian-like peak). A row that would not move at all
    so (at a bound its step leaves, though its gradient points inside) is clipped."""
    with np.errstate(divide="ignore", invalid="ignore"):
        room = np.where(step > 0, (upper - params) / step,
                        np.where(step < 0, (lower - params) / step, np.inf))
    fraction = np.minimum(1.0, np.min(room, axis=1))
    fraction = np.where(fraction > 0, fraction, 1.0)
    shortened: FloatArray = np.clip(params + fraction[:, None] * step, lower, upper)
    return shortened


def _least_squares(
    curve: _Curve, starts: FloatArray, lower: FloatArray, upper: FloatArray
) -> tuple[_Trials, npt.NDArray[np.bool_]]:
    """The bounded least-squares minimum of (F1)'s cost from each row of `starts`, all
    iterated together, and whether each was reached: a trust-region Gauss-Newton method
    whose first radius is the start's own length, as scipy's `trf` takes it, so that a start
    walks into the nearest valley rather than leaping. A parameter at a bound its gradient
    pushes against is held there; the others take the step, shortened to the bounds."""
    best = _trials(curve, np.clip(starts, lower, upper))
    count = starts.shape[0]
    radius = _lengths(best.params)
    radius[radius == 0] = 1.0
    done = np.zeros(count, dtype=bool)
    identity = np.eye(starts.shape[1])
    for _ in range(MAX_ITERATIONS):
        gradient = np.einsum("kni,kn->ki", best.jacobian, best.residual)
        free = ~(((best.params <= lower) & (gradient > 0))
                 | ((best.params >= upper) & (gradient < 0)))
        done |= ~np.any(free, axis=1)
        if np.all(done):
            return best, done
        pair = free[:, :, None] & free[:, None, :]
        normal = np.where(pair, np.einsum("kni,knj->kij", best.jacobian, best.jacobian), 0.0)
        gradient = np.where(free, gradient, 0.0)
        held = np.where(pair, 0.0, identity * ~free[:, None, :])  # 1 on a held diagonal
        step, promised = _trust_region_steps(normal + held, gradient, radius)
        done |= promised <= _COST_TOLERANCE * best.cost  # at the minimum, but for rounding
        candidate = _into_bounds(best.params, step, lower, upper)
        moved = np.where(done[:, None], 0.0, candidate - best.params)
        length = _lengths(moved)
        small = length <= _STEP_TOLERANCE * (1.0 + _lengths(best.params))
        trial = _trials(curve, candidate)
        predicted = (-np.einsum("ki,ki->k", gradient, moved)
                     - 0.5 * np.einsum("ki,kij,kj->k", moved, normal, moved))
        fall = best.cost - trial.cost
        accept = ~done & (fall > 0) & (predicted > 0)
        gain = fall / np.where(predicted > 0, predicted, 1.0)
        radius = np.where(~done & ((gain < 0.25) | ~accept), 0.25 * length,
                          np.where(accept & (gain > 0.75) & (length >= 0.95 * radius),
                                   2.0 * radius, radius))
        best = best.where(accept, trial)
        # done, too: a negligible step, or one whose gain, or promise, is only rounding
        rounding = _COST_TOLERANCE * best.cost
        idle = (predicted > 0) & (predicted <= rounding)
        done |= small | ((accept | idle) & (fall <= rounding))
    return best, done


def _gaussian_vertex(x: FloatArray, m: FloatArray, top: int) -> tuple[float, float]:
    """Vertex and half width at half height of a parabola in log M through the top and its
    two neighbours (the vertex kept between the neighbours)."""
    xs, ys = x[top - 1 : top + 2], np.log(np.maximum(m[top - 1 : top + 2], 1e-300))
    c2, c1, _ = np.polyfit(xs - x[top], ys, 2)
    if c2 >= 0:
        return float(x[top]), float(x[top + 1] - x[top - 1]) / 2.0
    vertex = min(max(float(x[top] - c1 / (2 * c2)), float(x[top - 1])), float(x[top + 1]))
    return vertex, math.sqrt(math.log(2.0) / -c2)


def fit_focus_peak(
    positions_mm: Sequence[float],
    measures: Sequence[float],
    *,
    min_peak_ratio: float = 1.02,
) -> FocusPeak:
    """The best-focus position of a focus curve (samples in any order), by model (F1).

    Uses the samples whose measure stands above KEEP_FRACTION of the way from the floor to
    the top (at least the top and its two neighbours). With fewer than 5 such samples it
    takes the Gaussian through the top three instead (`model` says which). Raises FocusError
    for a curve without an interior peak: flat, peaking at an end, or one the model cannot
    fit with its top among the samples.
    """
    x = np.asarray(positions_mm, dtype=np.float64)
    m = np.asarray(measures, dtype=np.float64)
    if x.shape != m.shape or x.ndim != 1:
        raise FocusError("focus curve: positions and measures must be two lists of one length")
    order = np.argsort(x, kind="stable")
    x, m = x[order], m[order]
    top = _check_curve(x, m, min_peak_ratio)
    guess_x0, guess_hw = _gaussian_vertex(x, m, top)
    floor = float(np.min(m))
    keep = m >= floor + KEEP_FRACTION * (m[top] - floor)
    keep[top - 1 : top + 2] = True
    xs, ms = x[keep], m[keep]
    if xs.size < 5:
        return FocusPeak(guess_x0, guess_hw, "gaussian-3", 3)
    # Scale positions by the curve's spread (an RMS width above the floor), so that the
    # optimiser sees numbers near one whatever the units and the sampling.
    lift = ms - floor
    scale = max(math.sqrt(float(np.sum(lift * (xs - x[top]) ** 2) / np.sum(lift))), 1e-9)
    u = (xs - x[top]) / scale
    weights = 1.0 / ms
    curve = _Curve.of(u, ms, weights)
    # A few starts over the shape exponent p (a wide, soft peak and a narrow, Gaussian-like
    # one can fit a short stretch of curve about equally); the best cost wins.
    lower = np.array([u[0], math.log(0.05), math.log(0.3)])
    upper = np.array([u[-1], math.log(50.0), math.log(30.0)])
    x0_start = min(max((guess_x0 - x[top]) / scale, u[0] + 1e-9), u[-1] - 1e-9)
    starts = np.array([[x0_start, math.log(math.sqrt(p0)), math.log(p0)]
                       for p0 in (1.0, 3.0, 10.0)])
    fits, converged = _least_squares(curve, starts, lower, upper)
    best = int(np.argmin(fits.cost))
    x0 = float(fits.params[best, 0]) * scale + float(x[top])
    w, p = math.exp(float(fits.params[best, 1])), math.exp(float(fits.params[best, 2]))
    a, cost = float(fits.a[best]), float(fits.cost[best])
    # The fitted top must lie among the samples it was fitted to.
    if not (converged[best] and a > 0 and xs[0] < x0 < xs[-1]):
        raise FocusError(_FLAT + " (the focus curve's model finds no peak among the samples)")
    # Flat: the peak explains little more of the samples' scatter than a constant does.
    constant = float(np.sum(weights) / np.sum(weights**2))
    scatter = float(np.sum(((ms - constant) * weights) ** 2))
    explained = 1.0 - 2.0 * cost / scatter if scatter > 0 else 0.0
    if explained < MIN_EXPLAINED:
        raise FocusError(_FLAT + f" (a peak explains only {explained:.0%} of the scatter)")
    half_height = w * scale * math.sqrt(2.0 ** (1.0 / p) - 1.0)
    return FocusPeak(x0, half_height, "lorentzian-power", int(xs.size), explained)


def focus_peak(positions_mm: Sequence[float], measures: Sequence[float]) -> float:
    """The best-focus position (mm) of a focus curve; FocusError when there is no peak."""
    return fit_focus_peak(positions_mm, measures).position_mm
