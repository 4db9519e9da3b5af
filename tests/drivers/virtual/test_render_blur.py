"""The lens blur as the renderer lays a layer on the image (render._add_blurred): a strip a
few pixels across (a face seen edge-on) is blurred by the same truncated Gaussian as the
separable filter gives over the padded layer, at any width; so is a wide layer below the
coarse grid's width, and above it to within the coarse grid's approximation."""

from __future__ import annotations

import cv2
import numpy as np
import numpy.typing as npt
import pytest

from rotcal.drivers.virtual import render
from rotcal.drivers.virtual.coverage import Roi
from rotcal.drivers.virtual.optics import blur_radius_px, gaussian_kernel

SHAPE = (120, 160)  # the image, rows × columns
BACKLIGHT = 0.04


def direct(layer: npt.NDArray[np.float32], roi: Roi, sigma_px: float
           ) -> npt.NDArray[np.float32]:
    """The backlight plus the layer blurred by the full filter on a canvas holding the
    image and the layer, zeros beyond, cut to the image."""
    r = blur_radius_px(sigma_px)
    pad = r + max(0, -roi.u0, -roi.v0, roi.u1 - SHAPE[1], roi.v1 - SHAPE[0])
    canvas = np.zeros((SHAPE[0] + 2 * pad, SHAPE[1] + 2 * pad), dtype=np.float32)
    canvas[roi.v0 + pad:roi.v1 + pad, roi.u0 + pad:roi.u1 + pad] = layer
    k = gaussian_kernel(sigma_px)
    out = cv2.sepFilter2D(canvas, cv2.CV_32F, k, k, borderType=cv2.BORDER_CONSTANT)
    image: npt.NDArray[np.float32] = out[pad:pad + SHAPE[0], pad:pad + SHAPE[1]] + BACKLIGHT
    return image


def laid(layer: npt.NDArray[np.float32], roi: Roi, sigma_px: float, first: bool
         ) -> npt.NDArray[np.float32]:
    image = None if first else np.full(SHAPE, BACKLIGHT, dtype=np.float32)
    out = render._add_blurred(image, SHAPE, BACKLIGHT, layer, roi, sigma_px)
    assert out is not None
    return out


@pytest.mark.parametrize("sigma_px", [0.8, 2.7, 7.9, 12.0, 40.0])
@pytest.mark.parametrize("roi", [Roi(70, -30, 75, 150),  # a column strip through the image
                                 Roi(-20, 50, 200, 53),  # a row strip
                                 Roi(150, 100, 166, 116)])  # a small square at the corner
@pytest.mark.parametrize("first", [True, False])
def test_a_strip_is_blurred_by_the_same_gaussian_at_any_width(
        sigma_px: float, roi: Roi, first: bool) -> None:
    layer = np.random.default_rng(3).uniform(0.0, 0.8, roi.shape).astype(np.float32)
    got = laid(layer, roi, sigma_px, first)
    assert float(np.abs(got - direct(layer, roi, sigma_px)).max()) < 1e-6


@pytest.mark.parametrize(("sigma_px", "tol"), [(2.7, 1e-6), (7.9, 1e-6), (12.0, 2e-3)])
def test_a_wide_layer_is_blurred_by_the_gaussian(sigma_px: float, tol: float) -> None:
    """Wider than 8 px the blur runs on a coarser grid: the same flux and spread."""
    roi = Roi(-40, -40, 200, 160)
    layer = np.full(roi.shape, 0.7, dtype=np.float32)
    layer[:, 80:] = 0.2  # an edge across the image
    got = laid(layer, roi, sigma_px, first=True)
    assert float(np.abs(got - direct(layer, roi, sigma_px)).max()) < tol


@pytest.mark.parametrize("sigma_px", [0.8, 2.7, 7.9])
@pytest.mark.parametrize("clipped", [False, True])
def test_a_sparse_layer_is_blurred_box_by_box_as_whole(sigma_px: float, clipped: bool
                                                       ) -> None:
    """A layer whose light lies in a thin arc and a far speck (a bore's blur level: the
    wall seen at one depth along its rim) is blurred in boxes round its light
    (render._sparse_boxes), each alone and kept to an opening's share if it has one: the
    sum is the whole layer's blur (times the share)."""
    shape = (400, 520)
    roi = Roi(-30, -20, 490, 380)
    layer = np.zeros(roi.shape, dtype=np.float32)
    v, u = np.mgrid[0:roi.shape[0], 0:roi.shape[1]]
    radius = np.hypot(u - 260.0, v - 150.0)
    layer[(radius > 200.0) & (radius < 203.0) & (v > 150)] = 0.3  # the lower half-ring
    layer[30:32, 480:483] = -0.2  # a speck in the far corner (light below the backlight)
    image = np.full(shape, BACKLIGHT, dtype=np.float32)
    r = blur_radius_px(sigma_px)
    boxes = render._sparse_boxes(layer, r)
    assert boxes is not None and len(boxes) >= 2  # the speck apart from the arc
    assert sum((v1 - v0) * (u1 - u0) for v0, v1, u0, u1 in boxes) < layer.size / 2
    share_roi = Roi(100, 50, 600, 300)  # an opening's share, zero beyond its ROI
    share = np.random.default_rng(4).uniform(0.0, 1.0, share_roi.shape).astype(np.float32)
    clip = (share_roi, share) if clipped else None
    out = render._add_blurred(image, shape, BACKLIGHT, layer, roi, sigma_px, clip)
    src = render._cut(layer, roi, Roi(-r, -r, shape[1] + r, shape[0] + r))
    assert out is not None
    k = gaussian_kernel(sigma_px)
    whole = cv2.sepFilter2D(src, cv2.CV_32F, k, k, borderType=cv2.BORDER_CONSTANT)[r:-r, r:-r]
    if clipped:
        whole = whole * render._cut(share, share_roi, Roi(0, 0, shape[1], shape[0]))
    assert float(np.abs(out - (whole + BACKLIGHT)).max()) < 1e-7


def test_a_dense_layer_is_blurred_whole() -> None:
    src = np.random.default_rng(5).uniform(0.0, 1.0, (300, 300)).astype(np.float32)
    src[:, :100] = 0.0  # a third dark: dense all the same
    assert render._sparse_boxes(src, 12) is None
