"""Acceptance, noise off: a pin on a tilted axis is sharp, at each height, where its own
front surface is (≤ 0.5 µm), so the focus follows the tilt up the pin."""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from tests.drivers.virtual.scenes import PAPER_ORIGIN, machine, scene_text
from tests.drivers.virtual.test_render_geometry import (
    FOCUS_TOL_MM,
    focus_peak_mm,
    laplacian_variance,
)

TILT_DEG = 0.05
RADIUS_MM = 3.0  # wider than the field: only the front is seen
STRIP_PX = 8  # half-width of the measured strip about the front line: depth < 0.2 µm


def tilted(azimuth_deg: float) -> npt.NDArray[np.float64]:
    t, p = math.radians(TILT_DEG), math.radians(azimuth_deg)
    return np.array([math.sin(t) * math.cos(p), math.sin(t) * math.sin(p), math.cos(t)])


def front_x(axis: npt.NDArray[np.float64], z_mm: float) -> tuple[float, float]:
    """(x, y) of the front line at machine height z: where the ray along +X that meets
    the axis enters the cylinder, r / sin(angle between ray and axis) before the axis."""
    s = (z_mm - PAPER_ORIGIN[2]) / axis[2]
    on_axis = PAPER_ORIGIN + s * axis
    return (float(on_axis[0] - RADIUS_MM / math.sqrt(1.0 - axis[0] ** 2)), float(on_axis[1]))


def test_focus_follows_the_tilt_up_the_pin() -> None:
    for azimuth in (30.0, 200.0):  # leaning away from the camera, then toward it
        axis = tilted(azimuth)
        objects = ('[[objects]]\nkind = "cylinder"\nsize = [6.0, 30.0]\n'
                   "position = [0.0, 0.0]\n")
        vm = machine(scene_text(objects, axis=(
            f"origin = [{', '.join(map(str, PAPER_ORIGIN))}]\n"
            f"direction = [{float(axis[0])!r}, {float(axis[1])!r}, {float(axis[2])!r}]")))
        peaks = []
        for height in (5.0, 25.0):
            z = float(PAPER_ORIGIN[2] + height)
            x0, y0 = front_x(axis, z)
            vm.axes.move_to({"Y": y0, "Z": z})
            scan = x0 + np.arange(-0.0173, 0.0251, 0.002)  # off-centre, as for the block
            measures = []
            for x in scan:
                vm.axes.move_to({"X": float(x)})
                pixels = vm.camera.capture().pixels
                mid = pixels.shape[1] // 2
                measures.append(laplacian_variance(pixels[:, mid - STRIP_PX - 4:
                                                          mid + STRIP_PX + 5]))
            peak = focus_peak_mm(scan, measures)
            assert abs(peak - x0) < FOCUS_TOL_MM
            peaks.append(peak)
        expected = 20.0 * axis[0] / axis[2]  # the axis climbs 20 mm: its x moves this much
        assert abs(expected) > 10 * FOCUS_TOL_MM  # the test can tell a tilt from none
        assert abs((peaks[1] - peaks[0]) - expected) < FOCUS_TOL_MM
