"""Simulated machine time: trapezoidal motion profiles, a camera's frame time, and the clock
they advance."""

from __future__ import annotations

import math
from dataclasses import dataclass


def trapezoid_s(distance: float, speed: float, accel: float) -> float:
    """Time to travel `distance` from rest to rest at a speed limit and constant accel.

    Short moves never reach `speed` (a triangle: 2·√(d/a)); longer ones cruise
    (d/v + v/a). Units: any length unit, per second and per second squared.
    """
    d = abs(distance)
    if d == 0.0:
        return 0.0
    if d <= speed * speed / accel:
        return 2.0 * math.sqrt(d / accel)
    return d / speed + speed / accel


@dataclass(frozen=True)
class Profile:
    """Speed limit, acceleration and settle time of one drive."""

    speed: float  # mm/s or deg/s
    accel: float  # mm/s² or deg/s²
    settle_s: float

    def move_s(self, distance: float) -> float:
        """Rest to rest and settled; zero for no move."""
        if distance == 0.0:
            return 0.0
        return trapezoid_s(distance, self.speed, self.accel) + self.settle_s


class Clock:
    """The machine's simulated time, s since the machine was made."""

    def __init__(self) -> None:
        self._now_s = 0.0

    def now_s(self) -> float:
        return self._now_s

    def advance(self, seconds: float) -> None:
        self._now_s += seconds


IMX252_ROW_TIME_S = 5.98e-6
"""One row read out of the Sony IMX252 at 12 bits over four MIPI lanes: 444 clocks (its
HMAX) of the 74.25 MHz pixel clock, 5.980 µs (Vision Components' IMX252 module settings:
VC-MIPI-modules/vc_mipi_nvidia, src/driver/vc_mipi_modules.c; 1582 rows of it are the 105.7
fps their README states at 2048 × 1536 px). At 8 bits a row takes 310 clocks, 4.18 µs."""
IMX252_BLANK_ROWS = 46
"""Rows of vertical blanking in each IMX252 frame: VMAX 1582 for 1536 rows, kept when the
window is shorter (the module's driver lowers VMAX by the rows left out)."""


@dataclass(frozen=True)
class FrameTiming:
    """How long a camera takes for one frame it is asked for (docs/virtual-machine.md,
    "Frame time"): the exposure, then the sensor reads its rows out while the link carries
    the pixels to the computer; the frame is there when the slower of the two ends.

    A global-shutter CMOS sensor (the IMX252) reads whole rows, each in `row_time_s`
    however few columns a window keeps, plus `blank_rows` of blanking a frame: a window's
    readout follows its rows. The link's time follows its pixels: `transfer_s` is a whole
    frame's (`sensor_rows` × `sensor_columns`)."""

    exposure_s: float
    row_time_s: float
    blank_rows: int
    transfer_s: float
    sensor_rows: int
    sensor_columns: int

    def readout_s(self, rows: int) -> float:
        """Reading `rows` rows out of the sensor, the frame's blanking included."""
        return (rows + self.blank_rows) * self.row_time_s

    def frame_s(self, rows: int, columns: int) -> float:
        """One frame of `rows` × `columns` sensor pixels, from the exposure's start until it
        is delivered."""
        share = rows * columns / (self.sensor_rows * self.sensor_columns)
        return self.exposure_s + max(self.readout_s(rows), self.transfer_s * share)
