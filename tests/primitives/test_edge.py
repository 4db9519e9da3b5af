"""`edge … [in REGION]` on a frame read out of a window (issue 20): the region and the
offset stay in the whole sensor's pixels."""

from __future__ import annotations

from pathlib import Path

from rotcal.vision.types import Region
from tests.fakes import FakeMachine, FakeVision
from tests.helpers import journal, run_text


def test_an_edge_on_a_window_s_frame_is_measured_in_the_sensor_s_pixels(tmp_path: Path) -> None:
    machine = FakeMachine(shape=(48, 64))
    vision = FakeVision(machine=machine)
    outcome, _ = run_text(tmp_path, """\
capture in region(8 px, 4 px, 40 px, 36 px)
e = edge vertical in region(10 px, 6 px, 20 px, 30 px)
f = edge vertical
report e, f
""", machine, vision)
    assert outcome.status == "completed", outcome.error
    # the region in the window's pixels; the offsets from the sensor's centre (31.5, 23.5)
    assert vision.edges_asked == [Region(2, 2, 12, 26), None]
    assert vision.centres == [(23.5, 19.5)] * 2
    capture = next(e for e in journal(tmp_path) if e["event"] == "capture")
    assert capture["window"] == {"u0": 8, "v0": 4, "width": 32, "height": 32,
                                 "sensor": [64, 48]}


def test_an_edge_region_outside_the_window_read_is_an_error_naming_both(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
capture in region(8 px, 4 px, 40 px, 36 px)
e = edge vertical in region(0 px, 6 px, 20 px, 30 px)
report e
""")
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["line"] == 2
    assert outcome.error["message"] == (
        "edge: the region u 0..20, v 6..30 px reaches outside the last frame, read out of the "
        "window u 8..40, v 4..36 px: capture the whole frame, or in a region that holds this "
        "one, first")


def test_a_whole_frame_s_edge_is_measured_from_its_own_centre(tmp_path: Path) -> None:
    vision = FakeVision()
    outcome, _ = run_text(tmp_path, "capture\ne = edge horizontal\nreport e\n", vision=vision)
    assert outcome.status == "completed", outcome.error
    assert vision.centres == [(31.5, 23.5)]
