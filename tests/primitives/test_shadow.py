"""`shadow [in REGION]` on a frame read out of a window (issue 20): the region and the
centroid stay in the whole sensor's pixels."""

from __future__ import annotations

from pathlib import Path

from rotcal.vision.types import Region
from tests.fakes import FakeVision
from tests.helpers import run_text


def test_a_shadow_on_a_window_s_frame_is_measured_in_the_sensor_s_pixels(
        tmp_path: Path) -> None:
    vision = FakeVision()
    outcome, _ = run_text(tmp_path, """\
capture in region(16 px, 0 px, 64 px, 48 px)
s = shadow in region(20 px, 10 px, 60 px, 40 px)
report s
""", vision=vision)
    assert outcome.status == "completed", outcome.error
    assert vision.shadow_asked == [(Region(4, 10, 44, 40), 255.0)]
    assert vision.centres == [(31.5 - 16, 23.5)]


def test_a_shadow_region_outside_the_sensor_says_so(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, "capture\ns = shadow in region(0 px, 0 px, 8 px, 49 px)\n"
                                    "report s\n")
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["message"] == ("shadow: the region u 0..8, v 0..49 px reaches "
                                        "outside the 64 x 48 px sensor")
