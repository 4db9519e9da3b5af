"""The acceptance test of the report: a real browser loads it from disk, every image
decodes, and nothing is fetched (the page's Content-Security-Policy would refuse it, and
the page counts both resource fetches and refusals)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from rotcal.report import write_report
from rotcal.report.page import document
from tests.report.browser import screenshot, self_check
from tests.report.html_scan import scan


def test_calibration_report_loads_whole_in_chromium(calibration_run: Path,
                                                   tmp_path: Path) -> None:
    report = write_report(calibration_run)
    page = scan(report.read_text(encoding="utf-8"))
    found = self_check(report, tmp_path / "profile")
    assert found["images"] == len(page.all("img")) > 0
    assert found["broken"] == 0, f"{found['broken']} images have natural width 0"
    assert found["svgs"] == len(page.all("svg")) > 0
    assert found["requests"] == 0 and found["violations"] == 0

    png = tmp_path / "report.png"
    screenshot(report, png, tmp_path / "profile", (1280, 2000))
    shot = cv2.imread(str(png))
    assert shot is not None and shot.shape[:2] == (2000, 1280)
    # the header is the passed colour: a green band across the top
    b, g, r = (float(v) for v in np.median(shot[10:60, 100:1100].reshape(-1, 3), axis=0))
    assert g > r + 40 and g > b + 40


def test_aborted_report_loads_in_chromium(aborted_run: Path, tmp_path: Path) -> None:
    report = write_report(aborted_run)
    found = self_check(report, tmp_path / "profile")
    assert found["broken"] == 0 and found["requests"] == 0 and found["violations"] == 0
    png = tmp_path / "aborted.png"
    screenshot(report, png, tmp_path / "profile", (1280, 900))
    shot = cv2.imread(str(png))
    assert shot is not None
    b, g, r = (float(v) for v in np.median(shot[10:60, 100:1100].reshape(-1, 3), axis=0))
    assert r > g + 60 and r > b + 60  # the aborted colour: red


def test_self_check_sees_a_broken_image_and_a_blocked_fetch(tmp_path: Path) -> None:
    """The page's check can fail: a corrupt data URI, and a fetch the policy refuses."""
    body = ("<img src=\"data:image/png;base64,AAAA\" alt=\"corrupt\">"
            "<img src=\"https://example.invalid/x.png\" alt=\"external\">")
    report = tmp_path / "bad.html"
    report.write_text(document("bad", "", [], body, ""), encoding="utf-8")
    found = self_check(report, tmp_path / "profile")
    assert found["images"] == 2 and found["broken"] == 2
    assert found["violations"] >= 1
