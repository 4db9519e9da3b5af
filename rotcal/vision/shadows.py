"""A shadow in an image: how much of it is dark, and where the dark lies.

For finding a backlit part before it is in focus. An edge is measured sharp (edges.py loses
it a few depths of field out of focus); a silhouette's dark area is not lost: defocus blurs
its rim but keeps its share of the image and, blurring symmetrically, the centre of what
lies wholly in view. "Dark" is below half of full scale: the usual silhouette threshold, and
the level a blurred edge between black and full scale crosses where the edge truly is. It
asks for a backlight exposed near full scale (docs/vision.md, "Shadows").
"""

from __future__ import annotations

from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.vision.images import as_grey_2d, crop, full_scale, image_centre
from rotcal.vision.types import Region, ShadowMeasurement

DARK_LEVEL = 0.5
"""A pixel is dark below this fraction of full scale."""


def measure_shadow(image: npt.NDArray[Any], *, region: Region | None = None,
                   full_scale_level: float | None = None,
                   centre: tuple[float, float] | None = None) -> ShadowMeasurement:
    """The dark pixels of `image` (in `region`, if given): their share and their centroid.

    Full scale is the dtype's maximum for integers, the image's maximum for floats, or
    `full_scale_level` when given (e.g. 4095 for 12-bit pixels in 16-bit words). The
    centroid is from the image centre (not the region's), or from `centre` (u, v) px when
    given (a window's sensor centre), along +u and +v as conventions.md sets them; it is
    (0, 0) when nothing is dark. Raises VisionError for a region outside
    the image or an image that is not 2-D grey.
    """
    grey = as_grey_2d(image, "shadow")
    scale = full_scale_level if full_scale_level is not None else full_scale(grey)
    patch = crop(grey, region, "shadow")
    dark = (patch < DARK_LEVEL * scale).astype(np.uint8)
    moments = cv2.moments(dark, binaryImage=True)
    count = round(moments["m00"])
    if count == 0:
        return ShadowMeasurement(fraction=0.0, u_px=0.0, v_px=0.0, pixels=0)
    u0, v0 = (region.u0, region.v0) if region is not None else (0, 0)
    u_c, v_c = image_centre(grey) if centre is None else centre
    return ShadowMeasurement(
        fraction=count / dark.size,
        u_px=moments["m10"] / moments["m00"] + u0 - u_c,
        v_px=moments["m01"] / moments["m00"] + v0 - v_c,
        pixels=count,
    )
