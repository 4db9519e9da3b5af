"""A scripted fake machine and fake vision for the language's tests.

The fake records every call in order (`calls`) and enforces travel limits and locks the way
the protocol says a machine must, so the interpreter can be tested before (and apart from)
the virtual machine. A fault can be scripted to fire on the n-th call.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from rotcal.machine import AxisLimits, Frame, MachineError, Window, cut_to
from rotcal.vision.types import (
    EdgeMeasurement,
    FocusResult,
    FocusSample,
    Hole,
    HolePolarity,
    NoEdgeError,
    Orientation,
    Polarity,
    Region,
    ShadowMeasurement,
)

Call = tuple[Any, ...]


@dataclass
class FakeMachine:
    limits_mm: Mapping[str, AxisLimits] = field(
        default_factory=lambda: {a: AxisLimits(0.0, 500.0) for a in "XYZ"})
    positions: dict[str, float] = field(default_factory=lambda: {"X": 0.0, "Y": 0.0, "Z": 0.0})
    angle_deg: float = 0.0
    locked: set[str] = field(default_factory=set)
    calls: list[Call] = field(default_factory=list)
    fail_on_call: int | None = None  # raise MachineError when the n-th call (1-based) comes
    time_s: float = 0.0
    notices: list[str] = field(default_factory=list)  # the drivers' warnings, not yet taken
    shape: tuple[int, int] = (48, 64)
    pixel_size_mm: float = 1.15e-3
    # what every capture delivers when set (e.g. a Mono12 camera's frame and 12); else a
    # flat 8-bit frame whose level follows Y
    frame_pixels: npt.NDArray[np.integer[Any]] | None = None
    frame_bits: int = 8

    # --- protocol: Machine
    @property
    def axes(self) -> FakeMachine:
        return self

    @property
    def table(self) -> FakeMachine:
        return self

    @property
    def camera(self) -> FakeMachine:
        return self

    def stop(self) -> None:
        self.calls.append(("stop",))

    def clock_s(self) -> float:
        return self.time_s

    def take_notices(self) -> list[str]:
        taken, self.notices[:] = list(self.notices), []
        return taken

    def describe(self) -> dict[str, Any]:
        return {"kind": "fake"}

    def _call(self, *call: Any) -> None:
        self.calls.append(call)
        self.time_s += 0.5
        if self.fail_on_call is not None and len(self.motion_calls()) == self.fail_on_call:
            raise MachineError("fake machine", f"scripted fault on {call[0]}",
                               hint="this is a test")

    def motion_calls(self) -> list[Call]:
        return [c for c in self.calls if c[0] not in ("read", "read_angle", "is_locked",
                                                      "stop")]

    # --- protocol: LinearAxes
    @property
    def names(self) -> tuple[str, ...]:
        return ("X", "Y", "Z")

    def limits(self, axis: str) -> AxisLimits:
        return self.limits_mm[axis]

    def move_to(self, targets: Mapping[str, float]) -> None:
        for axis, target in targets.items():
            if axis in self.locked:
                raise MachineError(f"axis {axis}", "is locked")
            if not self.limits_mm[axis].contains(target):
                raise MachineError(f"axis {axis}", f"target {target} mm is outside the limits")
        self._call("move", dict(targets))
        self.positions.update(targets)

    def read(self, axis: str) -> float:
        self.calls.append(("read", axis))
        return self.positions[axis]

    def lock(self, axis: str) -> None:
        self._call("lock", axis)
        self.locked.add(axis)

    def unlock(self, axis: str) -> None:
        self._call("unlock", axis)
        self.locked.discard(axis)

    def is_locked(self, axis: str) -> bool:
        self.calls.append(("is_locked", axis))
        return axis in self.locked

    def home(self) -> None:
        self._call("home")
        self.positions = {"X": 0.0, "Y": 0.0, "Z": 0.0}
        self.angle_deg = 0.0

    # --- protocol: RotaryTable
    def rotate_to(self, angle_deg: float) -> None:
        self._call("rotate", angle_deg)
        self.angle_deg = angle_deg

    def read_angle(self) -> float:
        self.calls.append(("read_angle",))
        return self.angle_deg

    # --- protocol: Camera
    def capture(self, window: Window | None = None) -> Frame:
        """The whole frame, or `window` cut out of it (the call records the window)."""
        self._call("capture", *(() if window is None else (window.record(),)))
        if self.frame_pixels is not None:
            frame = Frame(self.frame_pixels, self.frame_bits, dict(self.positions),
                          self.angle_deg)
        else:
            pixels = np.full(self.shape, int(self.positions["Y"] * 10) % 256, dtype=np.uint8)
            frame = Frame(pixels, 8, dict(self.positions), self.angle_deg)
        return cut_to(frame, window, "fake camera")


@dataclass
class FakeVision:
    """Focus is best at `focus_at_mm`; an edge is seen when Y is within `edge_band_mm`; a
    shadow of `shadow_fraction` is always seen `shadow_u_px` from the centre along +u (the
    region and full scale each shadow was asked with are kept in `shadow_asked`)."""

    focus_at_mm: float = 100.0
    edge_band_mm: tuple[float, float] = (-1e9, 1e9)
    edge_offset_px: float = 3.25
    machine: FakeMachine | None = None
    focus_captures: list[int] = field(default_factory=list)  # max_captures of each focus
    focus_regions: list[Region | None] = field(default_factory=list)  # and its region
    shadow_fraction: float = 0.25
    shadow_u_px: float = -12.5
    shadow_asked: list[tuple[Region | None, float | None]] = field(default_factory=list)
    holes_asked: list[tuple[HolePolarity | None, Region | None, float | None,
                            tuple[float, float] | None]] = field(default_factory=list)
    edges_asked: list[Region | None] = field(default_factory=list)  # each edge's region
    # the centre each edge, shadow and hole was measured from (None: the image's)
    centres: list[tuple[float, float] | None] = field(default_factory=list)

    def measure_edge(self, image: npt.NDArray[Any], orientation: Orientation, *,
                     region: Region | None = None, polarity: Polarity | None = None,
                     full_scale_level: float | None = None,
                     centre: tuple[float, float] | None = None) -> EdgeMeasurement:
        self.edges_asked.append(region)
        self.centres.append(centre)
        y = self.machine.positions["Y"] if self.machine else 0.0
        low, high = self.edge_band_mm
        if not low <= y <= high:
            raise NoEdgeError("no edge in view")
        return EdgeMeasurement(orientation, self.edge_offset_px, 0.01, 0.5,
                               polarity or "rising", 0.02, 100, 100)

    def measure_shadow(self, image: npt.NDArray[Any], *, region: Region | None = None,
                       full_scale_level: float | None = None,
                       centre: tuple[float, float] | None = None) -> ShadowMeasurement:
        self.shadow_asked.append((region, full_scale_level))
        self.centres.append(centre)
        return ShadowMeasurement(self.shadow_fraction, self.shadow_u_px, 0.0,
                                 round(self.shadow_fraction * image.size))

    def find_hole(self, image: npt.NDArray[Any], *, start: tuple[float, float] | None = None,
                  polarity: HolePolarity | None = None,
                  region: Region | None = None, expected_diameter_px: float | None = None,
                  full_scale_level: float | None = None,
                  centre: tuple[float, float] | None = None) -> Hole:
        """A rim 2.5 px right of and 1.5 px below the image centre (or `centre`), 600 px
        across, seen inclined by 30° (its minor axis 600·cos 30° px)."""
        self.holes_asked.append((polarity, region, expected_diameter_px, start))
        self.centres.append(centre)
        rows, columns = image.shape
        u0, v0 = ((columns - 1) / 2, (rows - 1) / 2) if centre is None else centre
        return Hole("ellipse", polarity or "dark", u0 + 2.5, v0 + 1.5, 2.5, 1.5, 600.0,
                    600.0, 600.0 * math.cos(math.radians(30.0)), 10.0, 30.0, 0.4, 1.2, 0.05,
                    0.08, 360, 350, 340)

    def autofocus(self, stage: Any, lower_mm: float, upper_mm: float, *,
                  region: Region | None = None,
                  depth_of_field_mm: float | None = None,
                  in_focus_blur_px: float | None = None,
                  max_captures: int = 15) -> FocusResult:
        self.focus_captures.append(max_captures)
        self.focus_regions.append(region)
        best = min(max(self.focus_at_mm, lower_mm), upper_mm)
        samples = []
        for position in (lower_mm, best, upper_mm):
            stage.move_to(position)
            stage.capture()
            samples.append(FocusSample(position, 1.0 / (1.0 + abs(position - best))))
        reading = stage.move_to(best)
        return FocusResult(best, reading, tuple(samples), 3, "fake")
