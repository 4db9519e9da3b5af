"""The contracts between the vision module and what uses it, declared once.

`FocusStage` is what `autofocus` drives (one axis and a camera: the interpreter's, a
synthetic one in tests and benchmarks). `Vision` is what a program's image primitives ask
of the vision module (rotcal/primitives): `rotcal.vision` itself is one, a test's fake
another. A new image primitive adds its function here and in `rotcal.vision`.

Images are plain arrays; a measurement's `centre` (u, v) is the point its offsets are
measured from, in the image's pixels: the image centre unless the image is a window of a
larger sensor, whose centre the caller then gives (machine.Window.centre_px), so that every
offset is the whole frame's.
"""

from __future__ import annotations

from typing import Any, Protocol

import numpy.typing as npt

from rotcal.vision.types import (
    DEFAULT_FOCUS_CAPTURES,
    EdgeMeasurement,
    FocusResult,
    Hole,
    HolePolarity,
    Orientation,
    Polarity,
    Region,
    ShadowMeasurement,
)


class FocusStage(Protocol):
    """What autofocus needs: an axis to move (mm, absolute) and a camera."""

    def move_to(self, position_mm: float) -> float:
        """Move to `position_mm`; return where the axis reads it stands (mm).

        A servoed axis settles near its target, not on it, and reads in steps of its
        resolution: the samples are placed at these readings, so the fitted best focus is
        on the axis's own scale, between its steps."""
        ...

    def capture(self) -> npt.NDArray[Any]:
        """A greyscale frame taken at the current position."""
        ...


class Vision(Protocol):
    """The image measurements the language's image primitives need."""

    def measure_edge(self, image: npt.NDArray[Any], orientation: Orientation, *,
                     region: Region | None = None, polarity: Polarity | None = None,
                     full_scale_level: float | None = None,
                     centre: tuple[float, float] | None = None) -> EdgeMeasurement: ...

    def measure_shadow(self, image: npt.NDArray[Any], *, region: Region | None = None,
                       full_scale_level: float | None = None,
                       centre: tuple[float, float] | None = None) -> ShadowMeasurement: ...

    def find_hole(self, image: npt.NDArray[Any], *, start: tuple[float, float] | None = None,
                  polarity: HolePolarity | None = None,
                  region: Region | None = None, expected_diameter_px: float | None = None,
                  full_scale_level: float | None = None,
                  centre: tuple[float, float] | None = None) -> Hole: ...

    def autofocus(self, stage: FocusStage, lower_mm: float, upper_mm: float, *,
                  region: Region | None = None,
                  depth_of_field_mm: float | None = None,
                  in_focus_blur_px: float | None = None,
                  max_captures: int = DEFAULT_FOCUS_CAPTURES) -> FocusResult: ...
