"""The telecentric camera model: orthographic projection along +X and a defocus blur.

Projection (conventions.md): a point (x, y, z) seen with the focal point at (X, Y, Z) lands
at u = cu + (Y − y)/k, v = cv + (Z − z)/k, turned by the camera's roll about the optical axis
(zero unless the mounting error is on). Telecentric: the magnification does not change with
x, so defocus blurs but never scales.

Blur: a Gaussian point-spread function whose width adds, in quadrature, the diffraction spot
σ_d = 0.21·λ/NA (the Gaussian fitted to the Airy pattern) and the geometric blur circle of a
surface at distance Δ from the focal plane, radius NA·|Δ|, whose Gaussian equivalent has
σ_g = NA·|Δ|/2. The NA comes from the lens's 0.44 mm depth of field through the usual
microscope formula DOF = λ/NA² + e/(M·NA) (diffraction term plus the sensor's pixel term,
e = 3.45 µm pixel, M = 3), at λ = 0.55 µm: NA = 0.0367. See docs/virtual-machine.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

DOF_MM = 0.44  # MORITEX MML-ST data sheet, via the paper
WAVELENGTH_MM = 0.55e-3  # green LED illumination (assumption)
SENSOR_PIXEL_MM = 3.45e-3  # Sony IMX252
MAGNIFICATION = 3.0


def na_from_depth_of_field(dof_mm: float = DOF_MM, wavelength_mm: float = WAVELENGTH_MM,
                           pixel_mm: float = SENSOR_PIXEL_MM,
                           magnification: float = MAGNIFICATION) -> float:
    """Solve DOF = λ/NA² + e/(M·NA) for NA (a quadratic in 1/NA)."""
    a, b = wavelength_mm, pixel_mm / magnification
    inv_na = (-b + math.sqrt(b * b + 4.0 * a * dof_mm)) / (2.0 * a)
    return 1.0 / inv_na


@dataclass(frozen=True)
class Blur:
    """Defocus blur of the lens, in mm of object space, with its band rule for rendering."""

    numerical_aperture: float
    wavelength_mm: float
    max_sigma_mm: float  # blur beyond this is clamped (surfaces ≳ 3 mm from focus)
    band_step: float = 0.2  # asinh-spaced levels: ≈ 0.2·σ_d apart near focus, ≈ 20 % far off

    @property
    def diffraction_sigma_mm(self) -> float:
        return 0.21 * self.wavelength_mm / self.numerical_aperture

    def sigma_mm(self, defocus_mm: float) -> float:
        geometric = 0.5 * self.numerical_aperture * abs(defocus_mm)
        return min(math.hypot(self.diffraction_sigma_mm, geometric), self.max_sigma_mm)

    def _index(self, defocus_mm: float, n_max: float) -> float:
        """Continuous band index of a defocus: asinh of the geometric blur over σ_d."""
        g = 0.5 * self.numerical_aperture * abs(defocus_mm)
        n = math.asinh(g / self.diffraction_sigma_mm) / self.band_step
        return math.copysign(min(n, n_max), defocus_mm)

    def _defocus(self, index: int) -> float:
        g = self.diffraction_sigma_mm * math.sinh(self.band_step * abs(index))
        return math.copysign(2.0 * g / self.numerical_aperture, index)

    def levels(self, lo_mm: float, hi_mm: float, stride: int = 1) -> list[float]:
        """Defocus levels (mm) at which a surface spanning lo..hi of defocus is blurred.

        Levels sit at geometric blur σ_d·sinh(step·n), n = 0, ±1, …: thin steps near focus,
        ~20 % steps far off, none past the clamp. A surface within one step of the grid
        gets one level, its own mean defocus (a face square to the camera is blurred
        exactly as far as it is from focus); a wider one gets the grid levels spanning it,
        and the renderer blends them with hat weights (a partition of unity, no seams).
        `stride` > 1 keeps every stride-th level only, for surfaces where little light is.
        """
        sd = self.diffraction_sigma_mm
        g_max = math.sqrt(max(self.max_sigma_mm ** 2 - sd ** 2, 0.0))
        n_max = math.ceil(math.asinh(g_max / sd) / self.band_step)
        a, b = self._index(lo_mm, n_max), self._index(hi_mm, n_max)
        if round(a / stride) == round(b / stride):
            return [0.5 * (lo_mm + hi_mm)]
        first, last = math.floor(a / stride), math.ceil(b / stride)
        return [self._defocus(stride * n) for n in range(first, last + 1)]


def blur_radius_px(sigma_px: float) -> int:
    """How far a blur of `sigma_px` spreads light: 4σ (the rest is < 1e-4 of it)."""
    return max(1, math.ceil(4.0 * sigma_px))


def gaussian_kernel(sigma_px: float) -> npt.NDArray[np.float32]:
    """A normalised 1-D Gaussian of radius `blur_radius_px`."""
    radius = blur_radius_px(sigma_px)
    x = np.arange(-radius, radius + 1, dtype=np.float64)
    k = np.exp(-0.5 * (x / sigma_px) ** 2)
    out: npt.NDArray[np.float32] = (k / k.sum()).astype(np.float32)
    return out


@dataclass(frozen=True)
class View:
    """Where the camera is (true focal point, mm) and how the plane maps to pixels.

    `width_px` × `height_px` is the image rendered: the whole sensor, or a window of it
    (`window`: u0, v0 of a sensor of `sensor_px` = (rows, columns)). The principal point
    (where the optical axis meets the image) is the sensor's centre, in the window's pixels
    for a window, so the window's pixels are the whole frame's there; and what the bodies
    show (`sensor_box_px`: which parts of them the sensor can see, their blur levels) is
    chosen over the whole sensor, never the window alone, or a curved face's blur levels
    would follow the window (10 µm of focus on measure_holes' blade, before)."""

    focus_mm: tuple[float, float, float]
    pixel_mm: float  # true object-side pixel size
    roll_rad: float
    width_px: int
    height_px: int
    window: tuple[int, int] = (0, 0)
    sensor_px: tuple[int, int] | None = None  # (rows, columns); None: the image's own

    @property
    def centre_px(self) -> tuple[float, float]:
        """The principal point (u, v), px: the sensor's centre in the image's pixels."""
        rows, columns = self.sensor_px or (self.height_px, self.width_px)
        return ((columns - 1) / 2.0 - self.window[0], (rows - 1) / 2.0 - self.window[1])

    @property
    def sensor_box_px(self) -> tuple[float, float, float, float]:
        """(u_min, v_min, u_max, v_max): the whole sensor's pixel centres, in the image's
        pixels."""
        rows, columns = self.sensor_px or (self.height_px, self.width_px)
        u0, v0 = self.window
        return (-u0, -v0, columns - 1 - u0, rows - 1 - v0)

    @property
    def projection_key(self) -> tuple[float, ...]:
        """What `to_px` follows from: everything but the focal point's x, which a focus
        scan moves."""
        return (self.focus_mm[1], self.focus_mm[2], self.pixel_mm, self.roll_rad,
                *self.centre_px)

    def to_px(self, y: npt.ArrayLike, z: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Image-plane points (y, z) in mm → (..., 2) pixel coordinates (u, v)."""
        _, fy, fz = self.focus_mm
        a = (fy - np.asarray(y, dtype=np.float64)) / self.pixel_mm
        b = (fz - np.asarray(z, dtype=np.float64)) / self.pixel_mm
        c, s = math.cos(self.roll_rad), math.sin(self.roll_rad)
        cu, cv = self.centre_px
        return np.stack([cu + c * a - s * b, cv + s * a + c * b], axis=-1)

    def plane_affine(self) -> npt.NDArray[np.float64]:
        """2×3 matrix A with (y, z) = A · (u, v, 1): the inverse of `to_px`."""
        _, fy, fz = self.focus_mm
        c, s = math.cos(self.roll_rad), math.sin(self.roll_rad)
        cu, cv = self.centre_px
        k = self.pixel_mm
        # (a, b) = Rᵀ (u − cu, v − cv);  y = fy − k·a,  z = fz − k·b
        m = np.array([[-k * c, -k * s], [k * s, -k * c]])
        offset = np.array([fy, fz]) - m @ np.array([cu, cv])
        return np.column_stack([m, offset])
