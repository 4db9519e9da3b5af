"""The Machine protocol: the only door from a program to hardware.

The interpreter talks to a machine through these small, capability-shaped protocols
(linear axes, rotary table, camera, and the lens data a camera may offer), so the virtual
machine, real drivers and hybrids compose without inheritance. Every failure of a device
is raised as `MachineError`, naming the device and what to check. Units: mm for lengths,
deg for table angles, seconds for time, pixels for images.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

AXIS_NAMES: tuple[str, ...] = ("X", "Y", "Z")
BIT_DEPTHS: tuple[int, ...] = (8, 10, 12, 16)
"""Significant bits a camera's pixels may have: Mono8, Mono10, Mono12, Mono16. Ten and twelve
come in 16-bit words whose values stop at 1023 and 4095."""


class MachineError(Exception):
    """A device refused, failed or timed out.

    `device` names the part (e.g. "CMM axis X", "rotary table 127.0.0.1:5020"),
    `hint` says what a user should check.
    """

    def __init__(self, device: str, message: str, *, hint: str = "") -> None:
        self.device = device
        self.message = message
        self.hint = hint
        text = f"{device}: {message}"
        if hint:
            text += f" ({hint})"
        super().__init__(text)


@dataclass(frozen=True)
class AxisLimits:
    """Travel limits of one linear axis, in mm (inclusive)."""

    lower_mm: float
    upper_mm: float

    def contains(self, position_mm: float) -> bool:
        return self.lower_mm <= position_mm <= self.upper_mm


@runtime_checkable
class LinearAxes(Protocol):
    """The CMM's X, Y, Z. Positions are scale readings in mm."""

    @property
    def names(self) -> tuple[str, ...]: ...

    def limits(self, axis: str) -> AxisLimits: ...

    def move_to(self, targets: Mapping[str, float]) -> None:
        """Move the named axes together to absolute positions (mm) and wait until settled.

        Raises MachineError for an unknown axis, a locked axis, or a target outside the
        travel limits, before anything moves.
        """
        ...

    def read(self, axis: str) -> float:
        """The current scale reading of `axis`, mm."""
        ...

    def lock(self, axis: str) -> None: ...

    def unlock(self, axis: str) -> None: ...

    def is_locked(self, axis: str) -> bool: ...

    def home(self) -> None: ...


@runtime_checkable
class RotaryTable(Protocol):
    """The fourth axis. Positive angles turn counter-clockwise seen from above."""

    def rotate_to(self, angle_deg: float) -> None:
        """Turn to an absolute angle (deg) and wait until in position."""
        ...

    def read_angle(self) -> float:
        """The encoder reading, deg."""
        ...

    def home(self) -> None: ...


@dataclass(frozen=True)
class Window:
    """The part of a camera's sensor a frame is read out of: columns u0 ≤ u < u0 + width and
    rows v0 ≤ v < v0 + height, in the full sensor's pixels (conventions.md: the top-left
    pixel's centre is (0, 0)), of a sensor of `sensor` = (rows, columns), `Camera.shape`.

    Industrial cameras read a window faster than the whole sensor (GenICam's OffsetX,
    OffsetY, Width, Height). Every result measured on a window's frame is given in the full
    sensor's pixels: `to_sensor` maps a frame's pixel there, `centre_px` is the sensor's
    centre (where offsets are measured from) in the frame's own pixels.
    """

    u0: int
    v0: int
    width: int
    height: int
    sensor: tuple[int, int]

    def __post_init__(self) -> None:
        values = (self.u0, self.v0, self.width, self.height, *self.sensor)
        if len(self.sensor) != 2 or not all(
                isinstance(v, int) and not isinstance(v, bool) for v in values):
            raise ValueError(f"a window is whole pixels: u0 {self.u0}, v0 {self.v0}, width "
                             f"{self.width}, height {self.height} of a sensor {self.sensor}")
        rows, columns = self.sensor
        if not (self.u0 >= 0 and self.v0 >= 0 and self.width >= 1 and self.height >= 1
                and self.u1 <= columns and self.v1 <= rows):
            raise ValueError(
                f"the window u {self.u0}..{self.u1}, v {self.v0}..{self.v1} px is empty or "
                f"reaches outside the {columns} x {rows} px sensor")

    @classmethod
    def full(cls, sensor: tuple[int, int]) -> Window:
        """The whole sensor."""
        return cls(0, 0, sensor[1], sensor[0], sensor)

    @property
    def u1(self) -> int:
        """One past the last column."""
        return self.u0 + self.width

    @property
    def v1(self) -> int:
        """One past the last row."""
        return self.v0 + self.height

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns) of the window's frame."""
        return (self.height, self.width)

    @property
    def is_full(self) -> bool:
        return self.shape == self.sensor

    @property
    def centre_px(self) -> tuple[float, float]:
        """The sensor's centre ((W − 1)/2, (H − 1)/2) in the window's own pixels (u, v)."""
        rows, columns = self.sensor
        return ((columns - 1) / 2.0 - self.u0, (rows - 1) / 2.0 - self.v0)

    def aligned(self, step: int) -> Window:
        """The smallest window holding this one whose edges lie on multiples of `step` px
        (or on the sensor's own edges): a sensor reads windows in such steps."""
        rows, columns = self.sensor
        u0, v0 = self.u0 // step * step, self.v0 // step * step
        u1, v1 = min(-(-self.u1 // step) * step, columns), min(-(-self.v1 // step) * step, rows)
        return Window(u0, v0, u1 - u0, v1 - v0, self.sensor)

    def to_sensor(self, u: float, v: float) -> tuple[float, float]:
        """A pixel of the window's frame in the full sensor's pixels."""
        return (u + self.u0, v + self.v0)

    def record(self) -> dict[str, Any]:
        """For the run record: the window in full-sensor px, and the sensor's size
        [columns, rows] (docs/report.md, "Windows")."""
        return {"u0": self.u0, "v0": self.v0, "width": self.width, "height": self.height,
                "sensor": [self.sensor[1], self.sensor[0]]}


@dataclass(frozen=True)
class Frame:
    """One captured image and what the machine read when it was taken.

    `bit_depth` is what the camera gave (its pixel format's significant bits, one of
    BIT_DEPTHS), not the container's: a Mono12 frame is 12 in uint16 pixels. It sets the
    frame's full scale, and the run record keeps it with the frame and its saved image.
    `window` is the part of the sensor the frame is (None: the whole sensor), its pixels
    exactly the whole frame's there (`sensor_window` gives it either way).
    """

    pixels: npt.NDArray[np.integer[Any]]  # (rows, columns) greyscale
    bit_depth: int  # significant bits: 8, 10, 12 or 16
    readings_mm: Mapping[str, float] = field(default_factory=dict)
    table_deg: float = 0.0
    window: Window | None = None

    def __post_init__(self) -> None:
        container = 8 * self.pixels.dtype.itemsize
        if self.bit_depth not in BIT_DEPTHS or self.bit_depth > container:
            raise ValueError(f"a frame of {self.pixels.dtype} pixels cannot have "
                             f"{self.bit_depth} significant bits ({BIT_DEPTHS} allowed)")
        if self.window is not None and self.pixels.shape != self.window.shape:
            raise ValueError(f"a frame of {self.pixels.shape[1]} x {self.pixels.shape[0]} px "
                             f"cannot be the window of {self.window.width} x "
                             f"{self.window.height} px")

    @property
    def full_scale(self) -> int:
        """The grey level of a saturated pixel: 2^bit_depth − 1 (4095 for Mono12)."""
        return int(2**self.bit_depth - 1)

    @property
    def sensor_window(self) -> Window:
        """The window this frame is: `window`, or the whole sensor when it is None."""
        if self.window is not None:
            return self.window
        rows, columns = self.pixels.shape[:2]
        return Window.full((int(rows), int(columns)))


def window_of_sensor(window: Window | None, shape: tuple[int, int], device: str) -> Window:
    """The window a capture reads (the whole sensor for None); MachineError when it is a
    window of another sensor than this camera's `shape` (rows, columns)."""
    if window is None:
        return Window.full(shape)
    if window.sensor != shape:
        raise MachineError(device, f"cannot read a window of a {window.sensor[1]} x "
                           f"{window.sensor[0]} px sensor: its own is {shape[1]} x {shape[0]} px")
    return window


def cut_to(frame: Frame, window: Window | None, device: str) -> Frame:
    """A whole-sensor frame cut to `window` (None: as it is), for a camera that can only
    read its whole sensor: the frame is the window's all the same. MachineError, naming
    `device`, for a window of another sensor than the frame's."""
    if window is None:
        return frame
    window_of_sensor(window, frame.pixels.shape[:2], device)
    pixels = np.ascontiguousarray(frame.pixels[window.v0:window.v1, window.u0:window.u1])
    return replace(frame, pixels=pixels, window=window)


@runtime_checkable
class Camera(Protocol):
    """The image probe. Its pixel size is the configured (nominal) one, not a truth."""

    @property
    def shape(self) -> tuple[int, int]:
        """(rows, columns) of a frame."""
        ...

    @property
    def pixel_size_mm(self) -> float:
        """Nominal object-side pixel size k, mm/px (1.15e-3 for the paper's optics)."""
        ...

    def capture(self, window: Window | None = None) -> Frame:
        """A frame of the whole sensor, or of `window` only (a window of this camera's
        `shape`; its pixels are the whole frame's there, and the frame says which window it
        is). MachineError for a window of another sensor, or one the device cannot read."""
        ...


@runtime_checkable
class LensData(Protocol):
    """What a camera may say of its lens: data-sheet figures, each None where not known.

    Optional: a camera that offers neither is a camera all the same (`lens_data` then
    gives NO_LENS_DATA). What the figures mean for a measurement is the vision module's
    business; the run hands them over as numbers."""

    @property
    def depth_of_field_mm(self) -> float | None:
        """The depth of field, mm: it may space an autofocus's first, coarse captures."""
        ...

    @property
    def in_focus_blur_px(self) -> float | None:
        """The blur at best focus (σ, px): a focus measure may match its smoothing to it."""
        ...


@dataclass(frozen=True)
class _NoLensData:
    depth_of_field_mm: float | None = None
    in_focus_blur_px: float | None = None


NO_LENS_DATA: LensData = _NoLensData()


def lens_data(camera: Camera) -> LensData:
    """The camera's lens data, if it offers them; else NO_LENS_DATA (nothing known)."""
    return camera if isinstance(camera, LensData) else NO_LENS_DATA


@runtime_checkable
class Machine(Protocol):
    """A composed machine: axes, table, camera, a clock, and an emergency stop."""

    @property
    def axes(self) -> LinearAxes: ...

    @property
    def table(self) -> RotaryTable: ...

    @property
    def camera(self) -> Camera: ...

    def stop(self) -> None:
        """Stop all motion now (best effort; never raises)."""
        ...

    def clock_s(self) -> float:
        """Machine time in seconds since the machine was made (simulated on a virtual one)."""
        ...

    def take_notices(self) -> list[str]:
        """The warnings the drivers gave since the last call (an I++ DME server's warning
        severity, say), each naming its device, for the run's journal; then forgets them."""
        ...

    def describe(self) -> dict[str, Any]:
        """The configuration, for the run record's provenance (never a hidden truth)."""
        ...
