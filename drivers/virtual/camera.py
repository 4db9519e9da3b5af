"""The image probe: telecentric optics, a global-shutter sensor, shot and read noise.

The camera renders the world as seen from the true focal point (where the axes truly
stand) at the true table angle, through the true pixel size and roll (nominal ones plus
the mounting and magnification tolerances, drawn once from the machine seed), then turns radiance
into counts: electrons = radiance × full well; noise σ = √(electrons + read noise²) (shot
noise in its Gaussian limit, fine above a few electrons); counts = electrons scaled to the
bit depth, rounded and clipped. The frame carries the scale readings, not the truth.
A window of the sensor is rendered alone (its principal point shifted, so its pixels are
the whole frame's there), and takes the time its rows and pixels take (timing.FrameTiming).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from statistics import NormalDist
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.drivers.virtual.axes import VirtualAxes
from rotcal.drivers.virtual.bodies import Lighting
from rotcal.drivers.virtual.optics import Blur, View
from rotcal.drivers.virtual.render import LayerCache, render
from rotcal.drivers.virtual.rng import Seeds
from rotcal.drivers.virtual.scene import CameraSpec, ErrorSpec
from rotcal.drivers.virtual.table import VirtualTable
from rotcal.drivers.virtual.timing import Clock, FrameTiming
from rotcal.drivers.virtual.world import World
from rotcal.machine import AXIS_NAMES, Frame, Window, window_of_sensor

DEVICE = "virtual camera"


# Standard normal deviates by inverse-CDF lookup from 16-bit uniforms: faster than numpy's
# generator on a full frame; the tails stop at ±4.3σ, harmless for pixel noise.
@lru_cache(maxsize=1)
def _normal_table() -> npt.NDArray[np.float32]:
    """The deviate at each 16-bit uniform's middle, (i + ½)/2¹⁶. The upper half is the
    lower one's mirror (the same float32 numbers as computing each, which
    test_camera_statistics holds the counts to), so the inverse CDF is called half as
    often."""
    inv = NormalDist().inv_cdf
    lower = np.array([inv((i + 0.5) / 2 ** 16) for i in range(2 ** 15)], dtype=np.float32)
    return np.concatenate([lower, -lower[::-1]])


NOISE_BLOCK_PX = 1 << 16
"""About how many pixels are turned into counts at a time: a block's few arrays stay in the
processor's cache between the steps, which a whole frame's (12 MB each) would not."""


def normal_deviates(rng: np.random.Generator, shape: tuple[int, ...],
                    out: npt.NDArray[np.float32] | None = None) -> npt.NDArray[np.float32]:
    """Standard normal deviates: the table at 16-bit uniforms, four to each raw 64-bit
    word of the generator. These are the draws of ``rng.integers(0, 2**16, n, np.uint16)``,
    which takes its uniforms the same way (for n pixels, n a multiple of 4), and consecutive
    calls continue one stream: a frame drawn in blocks of a multiple of 4 pixels is the
    frame drawn at once."""
    n = math.prod(shape)
    words = np.asarray(rng.bit_generator.random_raw(-(-n // 4)), dtype=np.uint64)
    index = words.view(np.uint16)[:n].reshape(shape)
    # mode "clip" skips the bounds check: a 16-bit index is always inside the table
    return np.take(_normal_table(), index, out=out, mode="clip")


def to_counts(radiance: npt.NDArray[np.float32], bit_depth: int, full_well_e: float,
              read_noise_e: float, rng: np.random.Generator | None) -> npt.NDArray[Any]:
    """The sensor's counts from a radiance image (fractions of full well; worked on in
    place): scaled to the bit depth, plus shot and read noise if `rng` is given (σ² in
    counts² = counts·gain + (read noise·gain)², gain the counts per electron), rounded to
    the nearest count (half to even) and clipped to 0 … full scale. In blocks of rows (a
    multiple of 4, about `NOISE_BLOCK_PX` pixels), each step the same float32 operation on
    each pixel as on the whole frame at once, and the same draws.

    The noisy steps are OpenCV's where numpy's are slower for the same numbers: the bounds
    (numpy's minimum and maximum also look for NaN), the square root (IEEE, as numpy's),
    and the sum written as integers, which rounds half to even and saturates at 0 and the
    type's top in the same pass. Each takes arrays only: OpenCV would read a 1 × 1 array
    beside a number as two numbers."""
    full = float(2 ** bit_depth - 1)
    scale, gain = np.float32(full), np.float32(full / full_well_e)
    read2 = np.float32((read_noise_e * gain) ** 2)
    rows, cols = radiance.shape
    step = max(4, NOISE_BLOCK_PX // max(cols, 1) // 4 * 4)
    dtype, depth = (np.uint8, cv2.CV_8U) if bit_depth == 8 else (np.uint16, cv2.CV_16U)
    out: npt.NDArray[np.unsignedinteger[Any]] = np.empty(radiance.shape, dtype=dtype)
    sigma = np.empty((min(step, rows), cols), dtype=np.float32)
    deviates = np.empty_like(sigma)
    zero = np.zeros_like(sigma)
    top: npt.NDArray[np.unsignedinteger[Any]] = np.full(sigma.shape, full, dtype=dtype)
    for r0 in range(0, rows, step):
        counts = radiance[r0:r0 + step]
        counts *= scale
        n = len(counts)
        if rng is None:
            np.rint(counts, out=counts)
            np.clip(counts, np.float32(0.0), scale, out=counts)
            out[r0:r0 + n] = counts
            continue
        s, z, block = sigma[:n], deviates[:n], out[r0:r0 + n]
        cv2.max(counts, zero[:n], dst=s)
        s *= gain
        s += read2
        cv2.sqrt(s, dst=s)
        s *= normal_deviates(rng, counts.shape, out=z)
        cv2.add(counts, s, dst=block, dtype=depth)
        cv2.min(block, top[:n], dst=block)
    return out


@dataclass(frozen=True)
class Optics:
    """The camera's true optics (hidden) beside its nominal pixel size (public)."""

    width_px: int
    height_px: int
    nominal_pixel_mm: float
    true_pixel_mm: float
    roll_rad: float
    blur: Blur
    decimation: int  # each pixel stands for decimation × decimation of the sensor's

    @classmethod
    def build(cls, spec: CameraSpec, errors: ErrorSpec, decimation: int, seeds: Seeds) -> Optics:
        rng = seeds.machine_stream("optics")
        scale = float(rng.uniform(-1, 1)) * errors.pixel_size_tolerance
        roll = math.radians(float(rng.uniform(-1, 1)) * errors.camera_roll_deg)
        if not errors.enabled:
            scale, roll = 0.0, 0.0
        k = spec.pixel_size * decimation
        return cls(spec.width_px // decimation, spec.height_px // decimation, k,
                   k * (1.0 + scale), roll,
                   Blur(spec.numerical_aperture, spec.wavelength, spec.max_blur), decimation)


class VirtualCamera:
    """Implements rotcal.machine.Camera."""

    def __init__(self, spec: CameraSpec, optics: Optics, errors: ErrorSpec, world: World,
                 lighting: Lighting, axes: VirtualAxes, table: VirtualTable, clock: Clock,
                 seeds: Seeds) -> None:
        self._spec = spec
        self._optics = optics
        self._world = world
        self._lighting = lighting
        self._axes = axes
        self._table = table
        self._clock = clock
        self._noise = errors.enabled and errors.pixel_noise
        self._rng = seeds.run_stream("pixels")
        self._layers = LayerCache()  # what one capture rendered that the next may reuse
        self._timing = FrameTiming(spec.exposure_s, spec.row_time_s, spec.blank_rows,
                                   spec.transfer_s, spec.height_px, spec.width_px)

    @property
    def shape(self) -> tuple[int, int]:
        return (self._optics.height_px, self._optics.width_px)

    @property
    def pixel_size_mm(self) -> float:
        return self._optics.nominal_pixel_mm

    @property
    def bit_depth(self) -> int:
        return self._spec.bit_depth

    @property
    def depth_of_field_mm(self) -> float:
        """The lens's depth of field, DOF = λ/NA² + e/(M·NA) (docs/virtual-machine.md): the
        data-sheet figure an autofocus may use to space its first, coarse captures."""
        na = self._spec.numerical_aperture
        return self._spec.wavelength / na**2 + self._spec.pixel_size / na

    @property
    def in_focus_blur_px(self) -> float:
        """The lens's blur at best focus, σ_d = 0.21·λ/NA, in nominal pixels: the
        data-sheet figure a focus measure may match its smoothing to (docs/vision.md)."""
        return 0.21 * self._spec.wavelength / self._spec.numerical_aperture \
            / self._optics.nominal_pixel_mm

    def capture_time_s(self, window: Window | None = None) -> float:
        """A frame's time (of `window` only, if given): exposure, then the sensor's rows
        read out or the link's transfer, the longer (timing.FrameTiming). A decimated
        sensor's window stands for decimation² as many of the real sensor's pixels."""
        read = window_of_sensor(window, self.shape, DEVICE)
        d = self._optics.decimation
        return self._timing.frame_s(read.height * d, read.width * d)

    def _radiance(self, window: Window | None = None) -> npt.NDArray[np.float32]:
        """The noise-free image of `window` (the whole sensor for None), fractions of full
        well: the whole frame's pixels there (the View's principal point and what it shows
        are the sensor's)."""
        window = window_of_sensor(window, self.shape, DEVICE)
        o = self._optics
        x, y, z = self._axes._true_position_mm()
        view = View((float(x), float(y), float(z)), o.true_pixel_mm, o.roll_rad,
                    window.width, window.height, (window.u0, window.v0), window.sensor)
        bodies = self._world.bodies(self._table._true_angle_deg())
        return render(bodies, view, o.blur, self._lighting, self._layers)

    def capture(self, window: Window | None = None) -> Frame:
        read = window_of_sensor(window, self.shape, DEVICE)
        spec = self._spec
        pixels = to_counts(self._radiance(read), spec.bit_depth, spec.full_well_e,
                           spec.read_noise_e, self._rng if self._noise else None)
        self._clock.advance(self.capture_time_s(read))
        return Frame(pixels=pixels, bit_depth=spec.bit_depth,
                     readings_mm={n: self._axes.read(n) for n in AXIS_NAMES},
                     table_deg=self._table.read_angle(), window=window)
