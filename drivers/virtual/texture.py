"""The faint machined texture of steel faces: one periodic tile, shared by every face.

A tile is white noise shaped in the Fourier domain by an anisotropic Gaussian (grinding
marks: long along the mark direction, short across it), normalised to unit RMS; each face
samples it at its own offset, through the affine map from pixels to face coordinates, so
the texture is fixed to the face and turns with it. The tile is the same for every scene
(a property of the material); where each face samples it follows from the machine seed.
"""

from __future__ import annotations

import math
from functools import lru_cache

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.drivers.virtual.coverage import Roi

_TILE_SEED = 0x7E7
TEXEL_MM = 1.0e-3
TILE_TEXELS = 2048  # period 2.048 mm, about one field of view
MARK_LENGTH_MM = 60e-3  # correlation length along the grinding marks (assumption)
MARK_WIDTH_MM = 5e-3  # across the marks (assumption)


@lru_cache(maxsize=4)
def tile(pixel_mm: float) -> npt.NDArray[np.float32]:
    """The periodic texture tile as pixels of `pixel_mm` see it.

    Rows run across the marks. The texture has unit RMS before the pixel's area is
    integrated (a box of `pixel_mm`, applied as its sinc in the Fourier domain), so a
    point sample of this tile is what a whole pixel collects.
    """
    rng = np.random.default_rng(_TILE_SEED)
    noise = rng.standard_normal((TILE_TEXELS, TILE_TEXELS))
    two_pi = 2.0 * np.pi
    # the filter is a product of one factor per axis (rows across the marks, columns
    # along), real and even: the half spectrum of a real transform holds it all
    f_rows = np.fft.fftfreq(TILE_TEXELS, d=TEXEL_MM)  # cycles per mm
    f_cols = np.fft.rfftfreq(TILE_TEXELS, d=TEXEL_MM)
    across = np.exp(-0.5 * (two_pi * f_rows * MARK_WIDTH_MM) ** 2)
    along = np.exp(-0.5 * (two_pi * f_cols * MARK_LENGTH_MM) ** 2)
    # unit RMS before the pixel's box: the whole spectrum's mean square, axis by axis
    rms = np.sqrt(np.mean(across ** 2)
                  * np.mean(np.exp(-(two_pi * f_rows * MARK_LENGTH_MM) ** 2)))
    spectrum = np.outer(across * np.sinc(f_rows * pixel_mm),
                        along * np.sinc(f_cols * pixel_mm)) / rms
    shaped = np.fft.rfft2(noise)
    shaped *= spectrum  # in place: a 33 MB temporary less
    return np.fft.irfft2(shaped, s=noise.shape).astype(np.float32)


@lru_cache(maxsize=4096)
def face_offset_texels(machine_seed: int, artifact_index: int,
                       face_index: int) -> tuple[float, float]:
    """Where in the tile a face starts, so faces do not share a visible pattern. Kept: a
    scene's artifacts are posed anew at each table angle, and a generator costs more to
    seed (60 µs) than its two draws."""
    rng = np.random.default_rng([machine_seed, _TILE_SEED, artifact_index, face_index])
    u, v = rng.uniform(0.0, TILE_TEXELS, size=2)
    return float(u), float(v)


Affine = npt.NDArray[np.float64]  # 2×3: texel (s1, s2) = A · (u, v, 1)


def _warp_periodic(tile: npt.NDArray[np.float32], affine: Affine, rows: int, cols: int
                   ) -> npt.NDArray[np.float32]:
    """The periodic tile at affine · (c, r, 1) for c < cols, r < rows, bilinear.

    In pieces, each reading one period of the tile: cv2 takes a slow path for every pixel
    whose source lies outside the image, wrapping border or not, and a field of view spans
    more than one period (2355 texels of a 2048-texel tile at full resolution).
    """
    n_rows, n_cols = tile.shape
    out = np.empty((rows, cols), dtype=np.float32)
    lin, off = affine[:, :2], affine[:, 2]
    corners = lin @ np.array([[0.0, cols, 0.0, cols], [0.0, 0.0, rows, rows]]) + off[:, None]
    back = np.linalg.inv(lin)  # texels → pixels
    periods_u = range(math.floor(corners[0].min() / n_cols),
                      math.floor(corners[0].max() / n_cols) + 1)
    periods_v = range(math.floor(corners[1].min() / n_rows),
                      math.floor(corners[1].max() / n_rows) + 1)
    for i in periods_u:
        for j in periods_v:
            period = np.array([i * n_cols, j * n_rows], dtype=np.float64)
            square = period[:, None] + np.array([[0.0, n_cols, 0.0, n_cols],
                                                 [0.0, 0.0, n_rows, n_rows]])
            pixels = back @ (square - off[:, None])
            c0, c1 = max(0, math.floor(pixels[0].min())), min(cols, math.ceil(pixels[0].max()))
            r0, r1 = max(0, math.floor(pixels[1].min())), min(rows, math.ceil(pixels[1].max()))
            if c0 >= c1 or r0 >= r1:
                continue
            piece = np.column_stack([lin, off + lin @ np.array([c0, r0]) - period])
            out[r0:r1, c0:c1] = cv2.warpAffine(
                tile, piece, (c1 - c0, r1 - r0), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
                borderMode=cv2.BORDER_WRAP)
    return out


def _from(texel: Affine, u0: int, v0: int) -> Affine:
    """The map with pixel (u0, v0) as its origin, its offset folded into one period."""
    m = texel.copy()
    m[:, 2] += m[:, 0] * u0 + m[:, 1] * v0
    m[:, 2] = np.mod(m[:, 2], TILE_TEXELS)
    return m


def sample_plane(tile: npt.NDArray[np.float32], texel: Affine, roi: Roi, half_grid: bool
                 ) -> npt.NDArray[np.float32]:
    """The tile at texel · (u, v, 1) over the ROI's pixels (bilinear, the tile repeating).

    On the half grid the tile is sampled at every other pixel, at (2i + ½, 2j + ½) of the
    view, and interpolated back (cv2.resize puts coarse sample j at fine pixel 2j + ½): the
    texture has no detail finer than ~2 px (its spectrum is < 0.3 % at the half grid's
    Nyquist limit) and the lens blurs away finer still. The half grid is the view's and
    reaches a sample beyond the ROI on every side, so a pixel reads the same in every ROI
    that holds it (so the renderer may cut a held layer, render.LayerCache).
    """
    if not half_grid:
        return _warp_periodic(tile, _from(texel, roi.u0, roi.v0), *roi.shape)
    u0, v0 = roi.u0 - roi.u0 % 2 - 2, roi.v0 - roi.v0 % 2 - 2
    rows, cols = -(-(roi.v1 + 2 - v0) // 2), -(-(roi.u1 + 2 - u0) // 2)
    half = _from(texel, u0, v0) @ np.array([[2.0, 0.0, 0.5], [0.0, 2.0, 0.5], [0.0, 0.0, 1.0]])
    fine = np.asarray(cv2.resize(_warp_periodic(tile, half, rows, cols), (2 * cols, 2 * rows),
                                 interpolation=cv2.INTER_LINEAR), dtype=np.float32)
    return fine[roi.v0 - v0:roi.v1 - v0, roi.u0 - u0:roi.u1 - u0]
