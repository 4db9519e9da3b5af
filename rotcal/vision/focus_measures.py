"""Focus measures: how sharp an image (or a region of it) is, one number per image.

Both measures are computed in float32 arithmetic (nothing is clipped or rounded to 8 bits)
and scaled by the image's full scale, so that 8- and 16-bit captures of one scene give the same
figure. Shot and read noise add a constant to either measure (a noise floor); the peak model
in `focus_peak` fits over the top of the curve, where the texture term dominates.
"""

from __future__ import annotations

from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.vision.images import as_grey_2d, crop, integer_full_scale
from rotcal.vision.types import FocusError, Region


class FocusMeasure(Protocol):
    """A sharpness figure of an image (or its region), after a Gaussian of σ smoothing_px."""

    def __call__(self, image: npt.NDArray[Any], region: Region | None = None, *,
                 smoothing_px: float = ...) -> float: ...


SMOOTHING_PX = 1.5
"""Default width σ_s (px) of the Gaussian taken before the derivatives. The bare 3×3
Laplacian of a frame whose in-focus blur is ~1.5 px sees mostly shot and read noise (the
noise floor is then ~95 % of the peak); a Gaussian of about the optics' own blur keeps the
texture and suppresses the noise (floor ~5 % of the peak, docs/vision.md)."""


def _prepared(image: npt.NDArray[Any], region: Region | None, smoothing_px: float) -> Any:
    """The region as float32, smoothed by a Gaussian of σ = smoothing_px (none for 0)."""
    patch = crop(as_grey_2d(image, "focus measure"), region, "focus measure")
    if min(patch.shape) < 3:
        raise FocusError("focus measure: the region must be at least 3 x 3 pixels")
    if smoothing_px < 0:
        raise FocusError(f"focus measure: smoothing {smoothing_px} px must not be negative")
    work: Any = patch.astype(np.float32, copy=False)
    if smoothing_px > 0:
        size = 2 * int(np.ceil(3.0 * smoothing_px)) + 1
        work = cv2.GaussianBlur(work, (size, size), smoothing_px, borderType=cv2.BORDER_REFLECT)
    return work


def laplacian_measure(
    image: npt.NDArray[Any], region: Region | None = None, *, smoothing_px: float = SMOOTHING_PX
) -> float:
    """The paper's Laplacian-based measure: the variance of the 4-neighbour Laplacian of the
    image smoothed by a Gaussian of σ = smoothing_px (a Laplacian of Gaussian; 0 for the
    bare Laplacian), over the region, in units of (full scale)². Subtracting the mean makes
    a uniform brightness change along the focus axis invisible to it."""
    work = _prepared(image, region, smoothing_px)
    lap = cv2.Laplacian(work, cv2.CV_32F, ksize=1)
    _, std = cv2.meanStdDev(lap)
    scale = integer_full_scale(np.asarray(image))
    return float(std[0, 0] ** 2) / (scale * scale)


def tenengrad_measure(
    image: npt.NDArray[Any], region: Region | None = None, *, smoothing_px: float = SMOOTHING_PX
) -> float:
    """Tenengrad: the mean squared 3×3 Sobel gradient magnitude of the image smoothed by a
    Gaussian of σ = smoothing_px, over the region, in units of (full scale)²."""
    work = _prepared(image, region, smoothing_px)
    gu = cv2.Sobel(work, cv2.CV_32F, 1, 0, ksize=3)
    gv = cv2.Sobel(work, cv2.CV_32F, 0, 1, ksize=3)
    energy = float(cv2.mean(cv2.multiply(gu, gu))[0] + cv2.mean(cv2.multiply(gv, gv))[0])
    scale = integer_full_scale(np.asarray(image))
    return energy / (scale * scale)


MEASURES: dict[str, FocusMeasure] = {
    "laplacian": laplacian_measure,
    "tenengrad": tenengrad_measure,
}


def get_measure(name: str) -> FocusMeasure:
    """The focus measure called `name` (a key of MEASURES); FocusError for another name."""
    try:
        return MEASURES[name]
    except KeyError:
        known = ", ".join(sorted(MEASURES))
        raise FocusError(f"unknown focus measure {name!r} (known: {known})") from None


def saturated_fraction(image: npt.NDArray[Any], region: Region | None = None,
                       full_scale_level: float | None = None) -> float:
    """The fraction of the region's pixels at full scale: `full_scale_level` when given
    (4095 for a Mono12 frame in 16-bit words), else the top of an integer image's pixel
    type (0 for a float image, whose scale is its own maximum)."""
    patch = crop(as_grey_2d(image, "saturation"), region, "saturation")
    if full_scale_level is not None:
        top = full_scale_level
    elif np.issubdtype(patch.dtype, np.integer):
        top = np.iinfo(patch.dtype).max
    else:
        return 0.0
    if patch.max() < top:  # the usual frame: one fast pass, no mask to count
        return 0.0
    return float(np.count_nonzero(patch >= top)) / patch.size
