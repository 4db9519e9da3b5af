"""Circle fits: the points about the circle and their residuals, from reported values."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from rotcal.report import build_report, load_run
from tests.report.html_scan import scan


def _circle_record(folder: Path, with_points: bool) -> Path:
    cx, cy, z, r = 204.8, 278.5, -5.3, 12.6
    bumps_um = [0.4, -0.3, 0.2, -0.5, 0.1, 0.0, 0.3, -0.2]
    points = [[cx + (r + b / 1000) * math.cos(2 * math.pi * i / 8),
               cy + (r + b / 1000) * math.sin(2 * math.pi * i / 8), z]
              for i, b in enumerate(bumps_um)]
    values: dict[str, Any] = {"circle_low": {"kind": "circle fit", "unit": None, "value": {
        "centre": {"value": [cx, cy, z], "unit": "mm"}, "radius": {"value": r, "unit": "mm"},
        "residual": {"value": 0.0003, "unit": "mm"},
        "max_residual": {"value": 0.0005, "unit": "mm"},
        "points": {"value": 8.0, "unit": None}}}}
    if with_points:
        values["lows"] = {"value": points, "unit": "mm"}
        values["elsewhere"] = {"value": [[0.0, 0.0, 99.0]] * 8, "unit": "mm"}  # other height
    folder.mkdir()
    (folder / "result.json").write_text(json.dumps({"status": "completed", "values": values}))
    return folder


def test_circle_with_its_points_and_residuals(tmp_path: Path) -> None:
    html = build_report(load_run(_circle_record(tmp_path / "run", with_points=True)))
    page = scan(html)
    assert "circle circle_low" in html and "residuals of circle_low" in html
    assert len(page.with_class("stem")) == 8
    assert "8 points from lows" in page.plain_text
    assert "largest residual 0.500" in page.plain_text
    assert "135.0 deg: -0.500 µm" in html  # the fourth point, 0.5 µm inside


def test_circle_without_points_is_drawn_alone(tmp_path: Path) -> None:
    html = build_report(load_run(_circle_record(tmp_path / "run", with_points=False)))
    assert "circle circle_low" in html and "residuals of" not in html
    assert "the points were not reported" in html
