"""Cameras: live capture through OpenCV, and replay of recorded images from a folder.

Both implement `rotcal.machine.Camera` and deliver frames in the conventions' orientation
and greyscale: columns (u) grow along -Y, rows (v) along -Z (the camera looking along +X,
Z up). A camera mounted otherwise is described by `ImageOrientation` (which machine
direction its columns and rows grow along), and its frames are turned and flipped into
the conventions' orientation here, so nothing downstream needs to know. Frames carry no
readings: the composed machine (`config.py`) stamps axis readings and the table angle.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.machine import BIT_DEPTHS, Frame, MachineError, Window, cut_to, window_of_sensor
from rotcal.pngbits import PngError, read_significant_bits

Pixels = npt.NDArray[np.integer[Any]]
IMAGE_SUFFIXES = (".png", ".tif", ".tiff")
_IMAGE_AXES = ("+Y", "-Y", "+Z", "-Z")
_BIT_DEPTHS = {np.dtype(np.uint8): 8, np.dtype(np.uint16): 16}


@dataclass(frozen=True)
class ImageOrientation:
    """The machine direction along which a raw image's columns (u) and rows (v) grow.

    The conventions' default is u along -Y and v along -Z; any of the eight turns and
    mirrors of the image is one choice of (u_axis, v_axis) from +Y, -Y, +Z, -Z.
    """

    u_axis: str = "-Y"
    v_axis: str = "-Z"

    def __post_init__(self) -> None:
        if self.u_axis not in _IMAGE_AXES or self.v_axis not in _IMAGE_AXES:
            raise ValueError(f"image axes must be among {', '.join(_IMAGE_AXES)}")
        if self.u_axis[1] == self.v_axis[1]:
            raise ValueError(f"u_axis {self.u_axis} and v_axis {self.v_axis} must differ in Y/Z")

    @property
    def transposed(self) -> bool:
        return self.u_axis[1] == "Z"

    def apply(self, pixels: Pixels) -> Pixels:
        """The raw image turned into the conventions' orientation."""
        u_axis, v_axis = self.u_axis, self.v_axis
        if self.transposed:  # columns along Z: swap the image axes first
            pixels = pixels.T
            u_axis, v_axis = v_axis, u_axis
        if u_axis == "+Y":
            pixels = pixels[:, ::-1]
        if v_axis == "+Z":
            pixels = pixels[::-1, :]
        return np.ascontiguousarray(pixels)

    def shape(self, raw_shape: tuple[int, int]) -> tuple[int, int]:
        rows, columns = raw_shape
        return (columns, rows) if self.transposed else (rows, columns)

    def raw_window(self, window: Window) -> Window:
        """The window of the raw image that `apply` turns into `window` of the frame (a
        camera reads its raw sensor's window; the frame's is that one turned and flipped)."""
        rows, columns = window.sensor
        u_axis, v_axis = ((self.v_axis, self.u_axis) if self.transposed
                          else (self.u_axis, self.v_axis))
        u0 = columns - window.u1 if u_axis == "+Y" else window.u0
        v0 = rows - window.v1 if v_axis == "+Z" else window.v0
        if self.transposed:  # the raw image's rows are the frame's columns
            return Window(v0, u0, window.height, window.width, (columns, rows))
        return Window(u0, v0, window.width, window.height, (rows, columns))


def to_grey(image: npt.NDArray[Any], source: str) -> tuple[Pixels, int]:
    """(greyscale pixels, bit depth) of an 8- or 16-bit image; colour is converted (BGR)."""
    depth = _BIT_DEPTHS.get(image.dtype)
    if depth is None:
        raise MachineError(
            source, f"pixels of type {image.dtype} are neither 8- nor 16-bit",
            hint="record 8- or 16-bit greyscale or colour images",
        )
    if image.ndim == 3 and image.shape[2] == 1:
        image = image[:, :, 0]
    elif image.ndim == 3 and image.shape[2] in (3, 4):
        code = cv2.COLOR_BGR2GRAY if image.shape[2] == 3 else cv2.COLOR_BGRA2GRAY
        image = cv2.cvtColor(image, code)
    elif image.ndim != 2:
        raise MachineError(source, f"cannot read an image of shape {image.shape} as greyscale")
    return image, depth


def _check_pixel_size(source: str, pixel_size_mm: float) -> None:
    if not pixel_size_mm > 0:
        raise MachineError(source, f"pixel size {pixel_size_mm} mm/px must be positive")


def _opencv_error(device: str, doing: str, exc: cv2.error) -> MachineError:
    """OpenCV's own exception (an assertion in C++) as a MachineError naming the device."""
    lines = str(getattr(exc, "err", "") or exc).strip().splitlines()
    reason = lines[0].lstrip("> ") if lines else "no reason given"
    return MachineError(device, f"OpenCV failed {doing}: {reason}",
                        hint="check the camera configuration and the images")


class _ConfiguredCamera:
    """What every configured camera states: its frame shape and its nominal pixel size."""

    _shape: tuple[int, int]
    _pixel_size_mm: float

    @property
    def shape(self) -> tuple[int, int]:
        return self._shape

    @property
    def pixel_size_mm(self) -> float:
        return self._pixel_size_mm


class OpenCVCamera(_ConfiguredCamera):
    """A camera (or stream, or video file) read through `cv2.VideoCapture`.

    `source` is a device index or a URL/path. `exposure` and `gain` are passed to the
    backend in its own units; a backend that refuses one is an error, not silently ignored,
    so a run never records a setting that was not applied.
    """

    def __init__(
        self,
        source: int | str,
        *,
        pixel_size_mm: float,
        orientation: ImageOrientation | None = None,
        exposure: float | None = None,
        gain: float | None = None,
        bit_depth: int | None = None,
    ) -> None:
        self.source = source
        self.device = f"camera {source!r}"
        if isinstance(source, int) and not 0 <= source < 2**31:
            # a negative index crashes some OpenCV builds outright
            raise MachineError(self.device, "a device index must be from 0 to 2^31 - 1")
        if isinstance(source, str) and not source:
            raise MachineError(self.device, "an empty source names no camera",
                               hint="give a device index, a URL or a video file")
        _check_pixel_size(self.device, pixel_size_mm)
        self._pixel_size_mm = pixel_size_mm
        self.orientation = orientation or ImageOrientation()
        if bit_depth not in (None, 8, 12, 16):
            raise MachineError(self.device, f"bit depth {bit_depth} is not 8, 12 or 16")
        self.exposure, self.gain, self.bit_depth = exposure, gain, bit_depth
        try:
            self._capture = cv2.VideoCapture(source)
        except cv2.error as exc:
            raise _opencv_error(self.device, "to open it", exc) from None
        if not self._capture.isOpened():
            raise MachineError(
                self.device, "cannot open",
                hint="check the device index or URL, that the camera is plugged in and free",
            )
        backend = self._capture.getBackendName()
        for name, prop, value in (
            ("exposure", cv2.CAP_PROP_EXPOSURE, exposure),
            ("gain", cv2.CAP_PROP_GAIN, gain),
        ):
            if value is not None and not self._capture.set(prop, value):
                self.close()
                raise MachineError(
                    self.device,
                    f"the {backend} backend does not set {name}",
                    hint=f"remove {name} from the camera configuration or set it at the camera",
                )
        raw = (
            int(self._capture.get(cv2.CAP_PROP_FRAME_HEIGHT)),
            int(self._capture.get(cv2.CAP_PROP_FRAME_WIDTH)),
        )
        self._shape = self.orientation.shape(raw)

    def capture(self, window: Window | None = None) -> Frame:
        """A frame; a window is cut out of the whole frame (OpenCV reads no window)."""
        window_of_sensor(window, self._shape, self.device)
        try:
            ok, image = self._capture.read()
        except cv2.error as exc:
            raise _opencv_error(self.device, "to read a frame", exc) from None
        if not ok or image is None:
            raise MachineError(
                self.device, "delivered no frame",
                hint="check the cable or stream; a video file has ended",
            )
        pixels, depth = to_grey(image, self.device)
        frame = Frame(pixels=self.orientation.apply(pixels), bit_depth=self.bit_depth or depth)
        return cut_to(frame, window, self.device)

    def close(self) -> None:
        self._capture.release()

    def describe(self) -> dict[str, Any]:
        return {
            "driver": "opencv",
            "source": self.source,
            "pixel_size_mm": self._pixel_size_mm,
            "u_axis": self.orientation.u_axis,
            "v_axis": self.orientation.v_axis,
            "exposure": self.exposure,
            "gain": self.gain,
        }


def _natural_key(path: Path) -> list[Any]:
    """'img2' before 'img10': digit runs compare as numbers."""
    return [int(part) if part.isdigit() else part for part in re.split(r"(\d+)", path.name)]


def recorded_images(folder: Path) -> list[Path]:
    """The PNG/TIFF files of `folder`, in natural name order."""
    if not folder.is_dir():
        raise MachineError(f"replay camera {folder}", "is not a folder")
    try:
        images = [p for p in folder.iterdir()
                  if p.suffix.lower() in IMAGE_SUFFIXES and p.is_file()]
    except OSError as exc:
        raise MachineError(f"replay camera {folder}", f"cannot list the folder: {exc.strerror}",
                           hint="check that the folder can be read") from None
    if not images:
        raise MachineError(
            f"replay camera {folder}", "holds no PNG or TIFF images",
            hint="point the replay camera at the folder of a recorded run's images",
        )
    return sorted(images, key=_natural_key)


class ReplayCamera(_ConfiguredCamera):
    """Serves recorded images in order, one per capture, so a recorded run can be analysed again.

    After the last image it raises (or starts over when `loop`). Every image must have the
    first one's shape.
    """

    def __init__(
        self,
        folder: Path,
        *,
        pixel_size_mm: float,
        orientation: ImageOrientation | None = None,
        loop: bool = False,
    ) -> None:
        self.folder = folder
        self.device = f"replay camera {folder}"
        _check_pixel_size(self.device, pixel_size_mm)
        self._pixel_size_mm = pixel_size_mm
        self.orientation = orientation or ImageOrientation()
        self.loop = loop
        self.images: Sequence[Path] = recorded_images(folder)
        self._next = 0
        first, _ = self._read(self.images[0])
        self._shape = self.orientation.shape((first.shape[0], first.shape[1]))

    def capture(self, window: Window | None = None) -> Frame:
        """The next recorded image; a window is cut out of it (each image is a whole one)."""
        window_of_sensor(window, self._shape, self.device)
        if self._next == len(self.images):
            if not self.loop:
                raise MachineError(
                    self.device, f"all {len(self.images)} recorded images have been served",
                    hint="the program takes more images than were recorded",
                )
            self._next = 0
        path = self.images[self._next]
        self._next += 1
        pixels, depth = self._read(path)
        pixels = self.orientation.apply(pixels)
        if pixels.shape != self._shape:
            raise MachineError(
                self.device, f"{path.name} is {pixels.shape[1]}x{pixels.shape[0]} px, "
                f"the first image {self._shape[1]}x{self._shape[0]} px",
            )
        return cut_to(Frame(pixels=pixels, bit_depth=depth), window, self.device)

    def _read(self, path: Path) -> tuple[Pixels, int]:
        """The image's grey pixels and bit depth: what its PNG sBIT chunk states (a
        recorded Mono12 frame replays as 12-bit), else its pixel type's."""
        try:
            image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
        except cv2.error as exc:  # e.g. a header claiming more pixels than OpenCV reads
            raise _opencv_error(self.device, f"to read {path.name}", exc) from None
        if image is None:
            raise MachineError(self.device, f"cannot read {path.name}", hint="is it a valid image?")
        pixels, depth = to_grey(image, f"{self.device}: {path.name}")
        try:
            stated = read_significant_bits(path)
        except (PngError, OSError) as exc:
            raise MachineError(self.device, f"cannot read the header of {path.name}: {exc}",
                               hint="is it a valid image?") from None
        if stated is None:
            return pixels, depth
        if stated not in BIT_DEPTHS:
            raise MachineError(self.device, f"{path.name} states {stated} significant bits "
                               f"(sBIT); a frame has {', '.join(map(str, BIT_DEPTHS))}")
        top = int(pixels.max()) if pixels.size else 0
        if top > 2**stated - 1:
            raise MachineError(self.device, f"{path.name} states {stated} significant bits "
                               f"(sBIT, full scale {2**stated - 1}) but holds a pixel of {top}",
                               hint="its samples may be scaled to the file's depth")
        return pixels, stated

    def describe(self) -> dict[str, Any]:
        return {
            "driver": "replay",
            "folder": str(self.folder),
            "images": len(self.images),
            "pixel_size_mm": self._pixel_size_mm,
            "u_axis": self.orientation.u_axis,
            "v_axis": self.orientation.v_axis,
            "loop": self.loop,
        }
