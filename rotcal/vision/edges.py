"""Sub-pixel straight edges: offset and angle of one edge in an image, per conventions.md.

How (docs/vision.md, "Edges"); the code works on "lines" of the image across the edge (rows
for a vertical edge, columns for a horizontal one, by transposing):
1. Find: lines are averaged in bands of `BAND_LINES`, a step detector (mean of the next
   `STEP_PX` pixels minus the previous `STEP_PX`) marks each band's strongest step of the
   asked polarity, and a line through the band positions is chosen by two-point consensus
   (pairs of up to `CONSENSUS_POINTS` positions propose, all vote). Too weak a step in
   every band is "no edge"; a second step at least half as strong, in most bands, is "two
   competing edges".
2. Locate, per line, by the area (first moment) method: within a window of ±w pixels about
   the predicted edge, with the dark and bright levels L, H taken just outside it,
   e = (H·(b + ½) − L·(a − ½) − Σ I) / (H − L)                                         (E1)
   for the window a..b. (E1) is exact for a pixel-integrated step blurred by any
   symmetric PSF whose tails end inside the window; it is the centroid of the line's
   first differences. A first pass (w = 10 px) gives the blur, a second uses
   w = ⌈3.5·σ + 1.5⌉.
3. Fit: a straight line through the per-line positions by least squares with iterative
   rejection of points beyond 3 robust standard deviations (MAD) — dust, chips, texture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.vision.images import as_grey_2d, crop, full_scale, image_centre, scale_words
from rotcal.vision.types import (
    CompetingEdgesError,
    EdgeMeasurement,
    NoEdgeError,
    Orientation,
    Polarity,
    Region,
    VisionError,
)

FloatArray = npt.NDArray[np.float64]
Float32Array = npt.NDArray[np.float32]
IntArray = npt.NDArray[np.intp]

BAND_LINES = 16  # lines averaged per band when finding the edge
STEP_PX = 6  # half-length of the step detector, px
PLATEAU_PX = 6  # pixels each side of the window that give the levels L and H
FIRST_WINDOW_PX = 10  # half-width w of the first locating pass, px
CONSENSUS_POINTS = 24  # band positions that propose lines in the consensus
MAX_ANGLE_DEG = 15.0  # steeper edges: measure them in the other orientation
COMPETING_RATIO = 0.5  # a second step this strong (in most bands) is a competing edge
EDGE_TO_TEXTURE = 4.0  # the step must be this many times the plateaus' roughness (std)


@dataclass(frozen=True)
class _Line:
    """across = intercept + slope · (along − along_ref), in patch coordinates."""

    intercept: float
    slope: float
    along_ref: float

    def at(self, along: FloatArray) -> FloatArray:
        result: FloatArray = self.intercept + self.slope * (along - self.along_ref)
        return result


def _step_response(bands: Float32Array) -> Float32Array:
    """D[k, j] = mean(P[j .. j+s−1]) − mean(P[j−s .. j−1]) for each band profile P (step at
    the boundary between pixel j−1 and j); zero where the detector leaves the band."""
    s = STEP_PX
    kernel = np.concatenate([-np.ones(s), np.ones(s)]).astype(np.float32)[None, :] / s
    response = np.asarray(
        cv2.filter2D(bands, cv2.CV_32F, kernel, anchor=(s, 0), borderType=cv2.BORDER_CONSTANT),
        dtype=np.float32,
    )
    response[:, :s] = 0.0
    response[:, bands.shape[1] - s + 1 :] = 0.0
    return response


def _band_means(patch: npt.NDArray[Any], n_bands: int, height: int) -> Float32Array:
    """Means of `height` consecutive lines, `n_bands` times (float32, any input dtype). A
    transposed (horizontal-edge) view is averaged in its own memory order, without a copy."""
    lines = patch[: n_bands * height]
    if lines.flags.c_contiguous:
        means = lines.reshape(n_bands, height, -1).mean(axis=1, dtype=np.float32)
    else:
        means = lines.T.reshape(-1, n_bands, height).mean(axis=2, dtype=np.float32).T
    return np.ascontiguousarray(means, dtype=np.float32)


def _strongest(response: Float32Array) -> tuple[IntArray, Float32Array]:
    """Per band: the position of the largest response and its value."""
    where = np.argmax(response, axis=1)
    return where, response[np.arange(response.shape[0]), where]


def _competitor(response: Float32Array, where: IntArray) -> Float32Array:
    """Per band: the largest response farther than two detector lengths from `where`."""
    columns = np.arange(response.shape[1])[None, :]
    near = np.abs(columns - where[:, None]) <= 2 * STEP_PX
    result: Float32Array = np.where(near, -np.inf, response).max(axis=1)
    return result


def _consensus_line(along: FloatArray, across: FloatArray, tolerance_px: float) -> _Line:
    """The line through two of the points that most others lie near (then least squares)."""
    ref = float(np.mean(along))
    if along.size == 1:
        return _Line(float(across[0]), 0.0, ref)
    # Lines through pairs of up to CONSENSUS_POINTS points spread along the edge; every
    # point votes.
    pick = np.unique(np.linspace(0, along.size - 1, min(along.size, CONSENSUS_POINTS)).round())
    i, j = (pick[k].astype(np.intp) for k in np.triu_indices(pick.size, k=1))
    slopes = (across[j] - across[i]) / (along[j] - along[i])
    allowed = np.abs(slopes) <= math.tan(math.radians(MAX_ANGLE_DEG))
    if not np.any(allowed):
        return _Line(float(np.median(across)), 0.0, ref)
    i, j, slopes = i[allowed], j[allowed], slopes[allowed]
    predicted = across[i][:, None] + slopes[:, None] * (along[None, :] - along[i][:, None])
    near = np.abs(predicted - across[None, :]) <= tolerance_px
    best = int(np.argmax(near.sum(axis=1)))
    inliers = near[best]
    if inliers.sum() < 2:
        return _Line(float(across[i[best]]), 0.0, ref)
    slope, intercept = np.polyfit(along[inliers] - ref, across[inliers], 1)
    return _Line(float(intercept), float(slope), ref)


@dataclass(frozen=True)
class _Found:
    line: _Line
    sign: float  # +1 rising, −1 falling
    competing: bool  # a second step at least COMPETING_RATIO as strong in most bands
    lines_on_edge: int  # lines in the bands whose step lies on the line


def _find(patch: npt.NDArray[Any], polarity: Polarity | None, threshold: float,
          scale: float) -> _Found:
    """Step 1: the edge's rough line, its polarity; NoEdgeError / VisionError. `scale` is
    the full scale `threshold` was taken from, for the message."""
    lines, width = patch.shape
    if width < 2 * (STEP_PX + PLATEAU_PX) + 2:
        raise VisionError(f"the region is {width} px across the edge; too narrow to find it")
    n_bands = max(1, lines // BAND_LINES)
    height = lines // n_bands
    response = _step_response(_band_means(patch, n_bands, height))
    centres = (np.arange(n_bands) + 0.5) * height - 0.5
    signs = [1.0, -1.0] if polarity is None else [1.0 if polarity == "rising" else -1.0]
    candidates: list[tuple[float, float, IntArray, Float32Array, npt.NDArray[np.bool_]]] = []
    for sign in signs:
        where, strength = _strongest(sign * response)
        ok = strength >= threshold
        total = float(np.sum(strength[ok]))
        candidates.append((total, sign, where, strength, ok))
    candidates.sort(key=lambda c: c[0], reverse=True)
    total, sign, where, strength, ok = candidates[0]
    if total <= 0:
        wanted = "" if polarity is None else f" {polarity}"
        raise NoEdgeError(
            f"no{wanted} edge in view: no step reaches half the minimum contrast "
            f"({threshold:.4g} grey levels; {scale_words(scale)})"
        )
    line = _consensus_line(centres[ok], where[ok].astype(np.float64) - 0.5, 2.0)
    on_line = ok & (np.abs(line.at(centres) - (where - 0.5)) <= 2.0)
    if not np.any(on_line):
        raise NoEdgeError("no edge in view: the steps found do not line up")
    rival_response = np.abs(response) if polarity is None else sign * response
    rival = _competitor(rival_response, where)[on_line]
    strong_rival = rival >= np.maximum(COMPETING_RATIO * strength[on_line], threshold)
    competing = bool(np.mean(strong_rival) > 0.5)
    return _Found(line, sign, competing, int(on_line.sum()) * height)


@dataclass(frozen=True)
class _Located:
    along: FloatArray  # line index of each located point
    across: FloatArray  # sub-pixel edge position on that line
    contrast: FloatArray  # H − L (signed) on that line
    spread_px: FloatArray  # second moment of the first differences about the edge
    roughness: FloatArray  # standard deviation of the plateau pixels about their levels


def _locate(
    patch: npt.NDArray[Any], line: _Line, half_window_px: int, sign: float, threshold: float
) -> _Located:
    """Step 2: eq. (E1) on every line whose window fits inside the patch."""
    lines, width = patch.shape
    w, p = half_window_px, PLATEAU_PX
    along = np.arange(lines, dtype=np.float64)
    centre = np.rint(line.at(along)).astype(np.intp)
    fits = (centre - w - p >= 0) & (centre + w + p < width)
    rows = np.flatnonzero(fits)
    offsets = np.arange(-w - p, w + p + 1)
    values = patch[rows[:, None], centre[rows][:, None] + offsets[None, :]].astype(np.float64)
    low = values[:, :p].mean(axis=1)
    high = values[:, -p:].mean(axis=1)
    rough = np.sqrt(
        (values[:, :p].var(axis=1) + values[:, -p:].var(axis=1)) / 2.0 * p / (p - 1.0)
    )
    window = values[:, p:-p]
    step = high - low
    good = (sign * step >= threshold) & (np.abs(step) > 0)
    a = centre[rows] - w
    b = centre[rows] + w
    safe = np.where(good, step, 1.0)
    edge = (high * (b + 0.5) - low * (a - 0.5) - window.sum(axis=1)) / safe  # eq. (E1)
    inside = good & (edge > a) & (edge < b)
    diffs = np.diff(window, axis=1) / safe[:, None]
    mids = a[:, None] + 0.5 + np.arange(2 * w)[None, :]
    spread = np.sum(diffs * (mids - edge[:, None]) ** 2, axis=1)
    k = inside
    return _Located(along[rows][k], edge[k], step[k], spread[k], rough[k])


def _robust_line(along: FloatArray, across: FloatArray, start: _Line) -> tuple[_Line, Any]:
    """Step 3: least squares with iterative 3-MAD rejection; the line and the mask used."""
    line = start
    used = np.ones(along.size, dtype=bool)
    for _ in range(10):
        residual = across - line.at(along)
        centre = float(np.median(residual[used]))  # the start line may sit off the points
        mad = float(np.median(np.abs(residual[used] - centre)))
        limit = max(3.0 * 1.4826 * mad, 0.02)
        new_used = np.abs(residual - centre) <= limit
        if new_used.sum() < 2:
            break
        slope, intercept = np.polyfit(along[new_used] - line.along_ref, across[new_used], 1)
        line = _Line(float(intercept), float(slope), line.along_ref)
        if np.array_equal(new_used, used):
            break
        used = new_used
    residual = across - line.at(along)
    centre = float(np.median(residual[used]))
    mad = float(np.median(np.abs(residual[used] - centre)))
    used = np.abs(residual - centre) <= max(3.0 * 1.4826 * mad, 0.02)
    return line, used


def measure_edge(
    image: npt.NDArray[Any],
    orientation: Orientation,
    *,
    region: Region | None = None,
    polarity: Polarity | None = None,
    min_contrast: float = 0.1,
    min_points: int = 20,
    full_scale_level: float | None = None,
    centre: tuple[float, float] | None = None,
) -> EdgeMeasurement:
    """Measure one straight edge: offset from the image centre and angle (conventions.md).

    `image`: 2-D uint8/uint16/float array of any size. `min_contrast`: the smallest step
    accepted (median over the lines), as a fraction of full scale — the dtype's maximum for
    integers, the image's maximum for floats, or `full_scale_level` when given (e.g. 4095
    for 12-bit pixels in 16-bit words). `polarity` None takes the stronger of the two. An
    edge that crosses only some lines is measured on those (at least `min_points` of them).
    `centre` (u, v), in the image's pixels, is where the offset is measured from (on its row
    or column) in place of the image centre: the full sensor's centre when the image is a
    window of it (machine.Window.centre_px), so the offset is the whole frame's.

    Raises NoEdgeError when no edge of the orientation (and polarity) is in view, and
    VisionError for two competing edges or a region too small.
    """
    if orientation not in ("vertical", "horizontal"):
        raise VisionError(f"orientation {orientation!r}: vertical or horizontal expected")
    if polarity not in (None, "rising", "falling"):
        raise VisionError(f"polarity {polarity!r}: rising or falling expected")
    grey = as_grey_2d(image, "edge")
    scale = full_scale_level if full_scale_level is not None else full_scale(grey)
    patch_raw = crop(grey, region, "edge")
    u0, v0 = (region.u0, region.v0) if region is not None else (0, 0)
    u_c, v_c = image_centre(grey) if centre is None else centre
    if orientation == "vertical":
        patch = patch_raw
        across0, along0 = u0, v0
        across_c, along_c = u_c, v_c
    else:
        patch = patch_raw.T  # a view: lines are the image's columns
        across0, along0 = v0, u0
        across_c, along_c = v_c, u_c
    threshold = min_contrast * scale
    found = _find(patch, polarity, 0.5 * threshold, scale)
    first = _locate(patch, found.line, FIRST_WINDOW_PX, found.sign, 0.5 * threshold)
    needed = max(min_points, 2, found.lines_on_edge // 2)
    if first.along.size < needed:
        raise NoEdgeError(
            f"no edge in view: a step of {min_contrast / 2:.0%} contrast ({scale_words(scale)}) "
            f"runs along only "
            f"{first.along.size} lines ({needed} needed; texture, or an edge at the border "
            "of the region?)"
        )
    line, used = _robust_line(first.along, first.across, found.line)
    spread_px = float(np.median(first.spread_px[used]))
    if not math.isfinite(spread_px):
        raise NoEdgeError("no sharp edge: the step's width cannot be measured (far out of "
                          "focus, or flat?)")
    sigma_px = math.sqrt(max(spread_px - 1.0 / 6.0, 0.25))
    window = min(FIRST_WINDOW_PX + 4, math.ceil(3.5 * min(sigma_px, 4.0) + 1.5))
    final = _locate(patch, line, window, found.sign, 0.5 * threshold)
    if final.along.size < max(min_points, 2):
        final = first
    line, used = _robust_line(final.along, final.across, line)
    if used.sum() < max(min_points, 2):
        raise NoEdgeError(
            f"no straight edge: only {int(used.sum())} lines agree on a line "
            f"(at least {min_points} needed)"
        )
    step = float(np.median(np.abs(final.contrast[used])))
    roughness = float(np.median(final.roughness[used]))
    if step < threshold or step < EDGE_TO_TEXTURE * roughness:
        raise NoEdgeError(
            f"no edge in view: the strongest straight step ({step / scale:.1%} of "
            f"{scale_words(scale)}) "
            f"is under the minimum contrast ({min_contrast:.0%}) or not clear of the "
            f"face's texture and noise ({roughness / scale:.1%} rms)"
        )
    if found.competing:
        raise CompetingEdgesError(
            "two competing edges in view (a second step at least half as strong as the "
            "first): narrow the region or give the polarity"
        )
    along = final.along[used] + along0
    across = final.across[used] + across0
    slope = line.slope
    along_ref_image = line.along_ref + along0
    intercept_image = line.intercept + across0
    offset = intercept_image + slope * (along_c - along_ref_image) - across_c
    residual = (across - (intercept_image + slope * (along - along_ref_image))) / math.hypot(
        1.0, slope
    )
    if orientation == "vertical":
        points = tuple(zip(across.tolist(), along.tolist(), strict=True))
    else:
        points = tuple(zip(along.tolist(), across.tolist(), strict=True))
    return EdgeMeasurement(
        orientation=orientation,
        offset_px=float(offset),
        angle_deg=math.degrees(math.atan(slope)),
        contrast=step / scale,
        polarity="rising" if found.sign > 0 else "falling",
        residual_px=float(np.sqrt(np.mean(residual**2))),
        points_used=int(used.sum()),
        points_found=int(final.along.size),
        points=points,
    )
