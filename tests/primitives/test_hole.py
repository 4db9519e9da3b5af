"""`hole [dark|bright] [about D] [in REGION]`: parsed, checked, unparsed and run."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from rotcal.check import check
from rotcal.loader import load_program
from rotcal.syntax import parse
from rotcal.unparse import unparse
from tests.fakes import FakeMachine, FakeVision
from tests.helpers import journal, result_json, run_text, write


@pytest.mark.parametrize("text", [
    "h = hole\n",
    "h = hole dark\n",
    "h = hole bright about 600 px\n",
    "h = hole about 2 * r in region(0 px, 0 px, 64 px, 48 px)\n",
    "h = hole dark near -3 px, 2.5 px\n",
])
def test_a_hole_unparses_to_itself(text: str) -> None:
    tree = parse(text, "p.mprog")
    assert parse(unparse(tree), "p.mprog") == tree
    assert unparse(tree) == text


def test_dark_and_bright_stay_free_as_names() -> None:
    parse("dark = 3\nbright = dark + 1\n", "p.mprog")


def _diagnostics(tmp: Path, text: str) -> list[str]:
    loaded = load_program(write(tmp, text))
    assert loaded.unit is not None, loaded.diagnostics
    return [d.message for d in check(loaded.unit).errors]


def test_an_expected_diameter_is_in_px_and_a_region_a_region(tmp_path: Path) -> None:
    messages = _diagnostics(tmp_path, "capture\nh = hole about 0.6 mm near 1 mm, 0 px in 3\n"
                                      "d = h.diametre\n")
    assert any("expected diameter" in m and "px" in m for m in messages), messages
    assert any("'in' takes a region" in m for m in messages), messages
    assert any("where a hole is looked for" in m for m in messages), messages
    assert any("diametre" in m for m in messages), messages


def test_a_hole_is_measured_on_the_last_capture_and_journaled(tmp_path: Path) -> None:
    vision = FakeVision()
    outcome, _ = run_text(tmp_path, """\
capture
h = hole bright about 580 px near 10 px, -4 px
d = h.diameter
minor = h.minor
tilt = h.tilt
report d, minor, tilt
""", FakeMachine(), vision)
    assert outcome.status == "completed", outcome.error
    values = outcome.result["values"]
    assert values["d"]["value"] == 600.0 and values["d"]["unit"] == "px"
    assert values["tilt"]["value"] == pytest.approx(30.0)  # shown in deg
    assert values["minor"]["value"] == pytest.approx(600 * math.cos(math.radians(30)))
    assert vision.holes_asked[0][0] == "bright" and vision.holes_asked[0][2] == 580.0
    assert vision.holes_asked[0][3] == (31.5 + 10.0, 23.5 - 4.0)  # a 64 x 48 px frame
    event = next(e for e in journal(tmp_path) if e["event"] == "hole")
    assert event["line"] == 2 and event["diameter_px"] == 600.0 and event["shape"] == "ellipse"


def test_a_hole_before_any_capture_aborts_at_its_line(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, "h = hole\n")
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["line"] == 1 and "before 'hole'" in outcome.error["message"]


def test_a_hole_on_a_window_s_frame_is_offset_from_the_sensor_s_centre(tmp_path: Path) -> None:
    """A window's frame (issue 20): the start `near` and the offsets are from the sensor's
    centre, given in the frame's own pixels."""
    vision = FakeVision()
    outcome, _ = run_text(tmp_path, """\
capture in region(16 px, 8 px, 56 px, 40 px)
h = hole near 2 px, -1 px
u = h.u
report u
""", FakeMachine(), vision)
    assert outcome.status == "completed", outcome.error
    centre = (31.5 - 16, 23.5 - 8)
    assert vision.centres == [centre]
    assert vision.holes_asked[0][3] == (centre[0] + 2, centre[1] - 1)
    assert result_json(tmp_path)["values"]["u"]["value"] == 2.5  # the fake's rim, from it
