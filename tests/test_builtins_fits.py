"""fit_line, fit_circle and fit_axis through the language, on the fake machine."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.check import check
from rotcal.loader import load_program
from tests.helpers import run_text, write


def _messages(tmp: Path, text: str) -> list[str]:
    path = write(tmp, text)
    loaded = load_program(path, path.name)
    assert loaded.unit is not None
    return [d.message for d in check(loaded.unit).errors]


def test_fit_line_carries_the_units_of_its_data(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
offsets = [-100 px, 0 px, 100 px, 200 px]
ys = [299.885 mm, 300 mm, 300.115 mm, 300.23 mm]
f = fit_line(offsets, ys)
k = f.slope
y0 = f.intercept
u_um = f.residual
report k, y0, u_um
""")
    assert outcome.exit_code == 0
    values = outcome.result["values"]
    assert (values["k"]["value"], values["k"]["unit"]) == (pytest.approx(0.00115), "mm/px")
    assert values["y0"]["value"] == pytest.approx(300.0)
    assert values["u_um"]["value"] == pytest.approx(0.0, abs=1e-6)


@given(cx=st.floats(150, 250), cy=st.floats(250, 300), r=st.floats(5, 20),
       n=st.integers(4, 12))
def test_fit_circle_and_fit_axis_recover_an_axis(cx: float, cy: float, r: float,
                                                 n: int) -> None:
    tilt = 1e-4  # rad, toward +X
    points = []
    for z in (0.0, 15.0):
        for i in range(n):
            phi = 2 * math.pi * i / n
            points.append(f"({cx + tilt * z + r * math.cos(phi)!r} mm, "
                          f"{cy + r * math.sin(phi)!r} mm, {z!r} mm)")
    half = len(points) // 2
    with tempfile.TemporaryDirectory() as folder:  # a fresh one for each example
        outcome, _ = run_text(Path(folder), f"""\
low = fit_circle([{", ".join(points[:half])}])
high = fit_circle([{", ".join(points[half:])}])
line = fit_axis([low.centre, high.centre], 0 mm)
o = line.origin
d = line.direction
tilt_arcsec = line.tilt
radius = low.radius
report o, d, tilt_arcsec, radius
""")
    values = outcome.result["values"]
    assert values["o"]["value"] == pytest.approx([cx, cy, 0.0], abs=1e-9)
    assert values["d"]["value"][0] == pytest.approx(tilt, rel=1e-6)
    assert values["tilt_arcsec"]["value"] == pytest.approx(math.degrees(tilt) * 3600, rel=1e-6)
    assert values["radius"]["value"] == pytest.approx(r, rel=1e-9)


@pytest.mark.parametrize(("text", "words"), [
    ("f = fit_line([1 mm, 2 mm], 3)\nreport f\n", "the ys of fit_line(xs, ys) must be a list"),
    ("f = fit_line([1 mm], [(1 mm, 1 mm, 1 mm)])\nreport f\n", "must be numbers"),
    ("c = fit_circle([1 mm, 2 mm])\nreport c\n", "takes a list of points in mm"),
    ("c = fit_circle([(1 deg, 1 deg, 1 deg)])\nreport c\n", "points in mm"),
    ("a = fit_axis([(1 mm, 1 mm, 1 mm)], 3 deg)\nreport a\n", "is a length"),
    ("a = fit_axis()\nreport a\n", "takes 1 to 2 arguments"),
    ("c = fit_circle([(1 mm, 1 mm, 1 mm)])\nx = c.centre.w\nreport x\n", ".x, .y and .z"),
    ("f = fit_line([1 mm], [2 mm])\nx = f.radius\nreport x\n", "has no field .radius"),
])
def test_certain_mistakes_are_found_before_anything_moves(tmp_path: Path, text: str,
                                                          words: str) -> None:
    assert any(words in m for m in _messages(tmp_path, text)), _messages(tmp_path, text)


@pytest.mark.parametrize(("text", "words"), [
    ("f = fit_line([1 mm, 2 mm], [1 px, 2 px])\nreport f\n", "at least 3 points"),
    ("c = fit_circle([(0 mm, 0 mm, 0 mm), (1 mm, 1 mm, 0 mm), (2 mm, 2 mm, 0 mm)])\n"
     "report c\n", "lie on a line"),
    ("a = fit_axis([(0 mm, 0 mm, 0 mm), (1 mm, 0 mm, 0 mm)], 5 mm)\nreport a\n",
     "horizontal"),
    ("xs = [1 mm, 2 mm, 3 mm]\nappend xs 4 mm\nys = [1 mm, 2 mm, 3 mm]\n"
     "f = fit_line(xs, ys)\nreport f\n", "as many x values as y values"),
])
def test_data_that_cannot_be_fitted_stops_the_run_in_words(tmp_path: Path, text: str,
                                                           words: str) -> None:
    outcome, _ = run_text(tmp_path, text)
    assert outcome.exit_code == 3 and outcome.error is not None
    assert words in outcome.error["message"]
