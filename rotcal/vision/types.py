"""Results and errors of the vision primitives (pure data, no image code)."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

Orientation = Literal["vertical", "horizontal"]
Polarity = Literal["rising", "falling"]
"""`rising`: dark to bright along +u (vertical edge) or +v (horizontal edge)."""


class VisionError(Exception):
    """A measurement could not be made; the message says why, in a user's words."""


class NoEdgeError(VisionError):
    """No edge of the asked orientation (and polarity) was found."""


class CompetingEdgesError(VisionError):
    """Two edges of the asked orientation are in view and neither clearly wins."""


class FocusError(VisionError):
    """No trustworthy best focus: flat curve, peak at the end of the range, saturation."""



DEFAULT_FOCUS_CAPTURES = 15
"""Images an autofocus takes unless told otherwise (its coarse scan may add more)."""
MIN_FOCUS_CAPTURES = 7
"""The fewest an autofocus can work with: 5 coarse captures and a pair to refine."""

@dataclass(frozen=True)
class Region:
    """A rectangle of the image in pixels: columns u0 ≤ u < u1, rows v0 ≤ v < v1.

    Also the language's region value (`region(u0, v0, u1, v1)`, rotcal.values)."""

    u0: int
    v0: int
    u1: int
    v1: int


@dataclass(frozen=True)
class EdgeMeasurement:
    """A straight edge per the conventions: offset from the image centre and angle."""

    orientation: Orientation
    offset_px: float  # signed, along +u (vertical) or +v (horizontal), on the centre row/column
    angle_deg: float  # positive when the line leans to +u as v grows (vertical), see docs/vision.md
    contrast: float  # grey-level step across the edge, as a fraction of full scale
    polarity: Polarity
    residual_px: float  # RMS distance of the points used from the fitted line
    points_used: int
    points_found: int
    points: tuple[tuple[float, float], ...] = field(default=(), repr=False)  # (u, v) used


@dataclass(frozen=True)
class ShadowMeasurement:
    """The dark part of an image (below half of full scale): its share and its centroid."""

    fraction: float  # dark pixels over the region's pixels, 0..1
    u_px: float  # the dark pixels' centroid from the image centre, along +u; 0 if none
    v_px: float  # the same along +v
    pixels: int  # how many are dark


@dataclass(frozen=True)
class FocusSample:
    position_mm: float
    measure: float


@dataclass(frozen=True)
class FocusResult:
    """Where focus is best along an axis, and the samples it was judged from."""

    best_position_mm: float
    """the fitted peak, on the stage's own readings (not rounded to its resolution)"""
    final_reading_mm: float
    """what the stage read when it came to rest at best focus"""
    samples: tuple[FocusSample, ...]
    captures: int
    model: str  # name of the peak model used


HolePolarity = Literal["dark", "bright"]
"""`dark`: a bore darker than the lit face around it; `bright`: a backlit through-hole."""
HoleShape = Literal["circle", "ellipse"]


class NoHoleError(VisionError):
    """No hole's rim was found (nothing in view, too little contrast, no round rim)."""


@dataclass(frozen=True)
class Hole:
    """A hole's rim: a circle, or an ellipse when the hole is inclined to the view.

    Positions are pixel coordinates of the whole image (the top-left pixel's centre is
    (0, 0), conventions.md); offsets are from the image centre ((W − 1)/2, (H − 1)/2), or
    from the sensor's centre when the image is a window of it (find_hole's `centre`)."""

    shape: HoleShape
    polarity: HolePolarity
    centre_u_px: float
    centre_v_px: float
    offset_u_px: float  # centre_u_px − (W − 1)/2
    offset_v_px: float  # centre_v_px − (H − 1)/2
    diameter_px: float  # a circle's diameter; an ellipse's major axis (a circle seen inclined)
    major_px: float  # full axes; both the diameter for a circle
    minor_px: float
    orientation_deg: float  # the major axis from +u towards +v, in (−90, 90]; 0 for a circle
    tilt_deg: float  # acos(minor / major): a circular rim's inclination to the view
    contrast: float  # median step across the rim, as a fraction of full scale
    blur_px: float  # the rim's blur (standard deviation across it), median over the rays
    roundness_rms_px: float  # RMS orthogonal distance of the points used from the fit
    roundness_pv_px: float  # their peak-to-valley (outermost minus innermost)
    rays: int
    points_found: int  # rays that found the rim
    points_used: int  # of those, the points the fit kept
    points: tuple[tuple[float, float], ...] = field(default=(), repr=False)  # (u, v) used
    rejected: tuple[tuple[float, float], ...] = field(default=(), repr=False)  # (u, v)
