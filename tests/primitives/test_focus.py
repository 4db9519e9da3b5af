"""`focus … in REGION` reads out only the window about the region (issue 20): the region
rounded out to 8 px, every capture of the search; the focus measure sees the region in the
window's pixels, and judges it exactly as on the whole frame."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from rotcal import ast
from rotcal.machine import Window
from rotcal.primitives.base import in_window
from rotcal.primitives.focus import FOCUS_WINDOW_STEP_PX, focus_window
from rotcal.vision.focus_measures import laplacian_measure
from rotcal.vision.types import Region
from tests.fakes import FakeMachine, FakeVision
from tests.helpers import journal, run_text
from tests.strategies import sensor_windows

SPAN = ast.Span(file="p.mprog", line=1, column=1)


def test_a_focus_in_a_region_reads_the_window_about_it(tmp_path: Path) -> None:
    machine = FakeMachine(shape=(48, 64))
    vision = FakeVision(focus_at_mm=120.0, machine=machine)
    outcome, _ = run_text(tmp_path, """\
move X to 121 mm
x = focus along X within ± 2 mm in region(10 px, 5 px, 30 px, 20 px)
y = focus along X within ± 2 mm
report x, y
""", machine, vision)
    assert outcome.status == "completed", outcome.error
    captures = [c for c in machine.calls if c[0] == "capture"]
    window = {"u0": 8, "v0": 0, "width": 24, "height": 24, "sensor": [64, 48]}
    assert captures == [("capture", window)] * 3 + [("capture",)] * 3
    # the vision module sees the region in the window's pixels; the whole frame: none
    assert vision.focus_regions == [Region(2, 5, 22, 20), None]
    events = journal(tmp_path)
    assert [e["window"] for e in events if e["event"] == "capture"] == [window] * 3 + [
        {"u0": 0, "v0": 0, "width": 64, "height": 48, "sensor": [64, 48]}] * 3
    assert [e["window"] for e in events if e["event"] == "focus"] == [window, None]


def test_a_focus_region_outside_the_sensor_is_an_error_at_the_region(tmp_path: Path) -> None:
    outcome, machine = run_text(tmp_path, "x = focus along X within ± 2 mm in "
                                          "region(0 px, 0 px, 65 px, 10 px)\nreport x\n")
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["message"] == ("the region u 0..65, v 0..10 px reaches outside the "
                                        "64 x 48 px sensor")
    assert outcome.error["column"] == 36  # the region's own place
    assert not [c for c in machine.calls if c[0] == "capture"]


@given(sensor_windows(max_side=120))
def test_a_focus_window_holds_its_region_on_the_8_px_grid(
        drawn: tuple[tuple[int, int], tuple[int, int, int, int]]) -> None:
    sensor, (u0, v0, width, height) = drawn
    region = Region(u0, v0, u0 + width, v0 + height)
    window = focus_window(region, sensor, SPAN)
    assert window == Window(u0, v0, width, height, sensor).aligned(FOCUS_WINDOW_STEP_PX)
    local = in_window(region, window)
    assert local.u0 >= 0 and local.u1 <= window.width
    assert local.v0 >= 0 and local.v1 <= window.height


@given(sensor_windows(max_side=80).filter(lambda d: min(d[1][2:]) >= 3), st.integers(0, 2**32))
def test_the_focus_measure_of_a_window_is_the_whole_frame_s(
        drawn: tuple[tuple[int, int], tuple[int, int, int, int]], seed: int) -> None:
    """The measure cuts its region out before it smooths (reflecting at the region's
    border), so the window about a region needs no margin: the same figure to the bit."""
    sensor, (u0, v0, width, height) = drawn
    image = np.random.default_rng(seed).integers(0, 4096, sensor, dtype=np.uint16)
    region = Region(u0, v0, u0 + width, v0 + height)
    window = focus_window(region, sensor, SPAN)
    part = image[window.v0:window.v1, window.u0:window.u1]
    assert laplacian_measure(part, in_window(region, window)) == laplacian_measure(image, region)
