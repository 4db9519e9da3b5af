"""programs/lib/pins.mprog's `pin_find` on the virtual machine: a backlit pin found from
where it is only expected, at the corners of the multi-angle calibration's ranges.

The pin stands where `guess` (±2 mm) and its placement (±0.5 mm) put it, so it may lie
2.5 mm off in X and in Y: out of the 2.355 mm field in Y (it was, in three of the 50
scenes bench_multiangle drew: the whole-image focus then saw no pin) and 2.5 mm out of focus
in X. On a 2× decimated sensor; the truth is the scene this test writes.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from rotcal.cli import main
from rotcal.drivers.virtual.machine import VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import load_scene
from tests.programs.scene_draw import BACKLIT, GUESS_MM, PIN_PLACE_MM, pin_toml, scene_toml

DECIMATION = 2
LOW_MM = 3.0  # the height measured, above the table top
FIND = f"""\
program "find_pin"
param expected = ({GUESS_MM[0] + PIN_PLACE_MM[0]} mm, {GUESS_MM[1] + PIN_PLACE_MM[1]} mm, \\
                  {GUESS_MM[2] + LOW_MM} mm)
include "rotcal:lib/pins.mprog"
include "rotcal:lib/pixel.mprog"
centre = pin_find(expected, 2.5 mm, 3.5 mm, 1.5 mm, pixel_size(), 0.2, 1024 px, 768 px)
x = centre.x
y = centre.y
report x, y
"""


def _find(tmp: Path, origin_off_mm: tuple[float, float], place_off_mm: tuple[float, float],
          also: str = "",
          ) -> tuple[dict[str, Any], list[dict[str, Any]], tuple[float, float, float]]:
    """Run FIND with the true origin and the pin's placement off by these (X, Y) amounts,
    and `also` (more objects) in the scene: the run record, its journal, and what the
    scales read at the pin's true centre."""
    (tmp / "find.mprog").write_text(FIND, encoding="utf-8")
    origin = (GUESS_MM[0] + origin_off_mm[0], GUESS_MM[1] + origin_off_mm[1], GUESS_MM[2])
    place = (PIN_PLACE_MM[0] + place_off_mm[0], PIN_PLACE_MM[1] + place_off_mm[1])
    scene = tmp / "scene.toml"
    scene.write_text(scene_toml(5, origin, (0.0, 0.0, 1.0), BACKLIT, pin_toml(place) + also),
                     encoding="utf-8")
    out = tmp / "run"
    main(["run", str(tmp / "find.mprog"), "--scene", str(scene), "--decimation",
          str(DECIMATION), "--out", str(out), "--quiet", "--store", str(tmp / "cal.sqlite")])
    result = json.loads((out / "result.json").read_text("utf-8"))
    events = [json.loads(line) for line in
              (out / "journal.jsonl").read_text("utf-8").splitlines()]
    truth = reveal_truth(VirtualMachine(load_scene(scene), decimation=DECIMATION))
    centre = (origin[0] + place[0], origin[1] + place[1], origin[2] + LOW_MM)
    return result, events, truth.scale_reading_mm(centre)


@pytest.mark.parametrize(("origin_off_mm", "place_off_mm", "first_fraction"), [
    ((2.0, 2.0), (0.5, 0.5), "none"),       # 2.5 mm off in Y: not in view where expected
    ((-2.0, -2.0), (-0.5, -0.5), "none"),
    ((-2.0, 1.35), (0.5, 0.5), "part"),     # 1.85 mm off: a sliver (80 µm) in view
], ids=["plus", "minus", "sliver"])
def test_pin_find_finds_a_pin_out_of_view_and_out_of_focus(
        origin_off_mm: tuple[float, float], place_off_mm: tuple[float, float],
        first_fraction: str, tmp_path: Path) -> None:
    result, events, centre = _find(tmp_path, origin_off_mm, place_off_mm)
    assert result["status"] == "completed", result.get("error")
    shadows = [e["fraction"] for e in events if e["event"] == "shadow"]
    assert shadows, "no shadow was measured"
    if first_fraction == "none":
        assert shadows[0] == 0.0
    else:
        assert 0.01 <= shadows[0] < 0.1   # 0.08 mm of the 2.355 mm field: 0.034
    values = result["values"]
    # 2.3 µm pixels: the centre to a few micrometres, against what the scales read there
    assert abs(values["x"]["value"] - centre[0]) * 1e3 < 8
    assert abs(values["y"]["value"] - centre[1]) * 1e3 < 4


def test_no_pin_within_the_search_is_a_clear_abort(tmp_path: Path) -> None:
    result, events, _ = _find(tmp_path, (0.0, 2.0), (0.0, 2.6))   # 4.6 mm off in Y
    assert result["status"] == "aborted"
    assert "no pin's shadow" in result["error"]["message"]
    assert [e["fraction"] for e in events if e["event"] == "shadow"] == [0.0, 0.0, 0.0]
    assert not [e for e in events if e["event"] == "focus"]   # nothing searched blind


def test_a_second_pin_in_view_is_a_clear_abort_not_a_centre_between_them(
        tmp_path: Path) -> None:
    beside = (f'[[objects]]\nkind = "cylinder"\nname = "other"\nsize = [1.5, 25.0]\n'
              f"position = [{PIN_PLACE_MM[0]}, {PIN_PLACE_MM[1] + 1.6}]\n")
    result, _, _ = _find(tmp_path, (0.0, -0.8), (0.0, 0.0), also=beside)
    assert result["status"] == "aborted"
    assert "another part in view" in result["error"]["message"]
