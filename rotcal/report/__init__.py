"""The run report: one self-contained HTML file beside a run record.

`write_report(run_dir)` reads `result.json`, `journal.jsonl` and `images/` and writes
`run_dir/report.html`: the outcome, values, checks, calibration, budgets, figures (edges on
their images, focus curves, checks against tolerance, the journal's timeline) and the
program, with every image embedded and nothing fetched. docs/report.md lists what it shows.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy.typing as npt

from rotcal.report.circles import circle_figures
from rotcal.report.edge_images import Images, edge_figures, other_images
from rotcal.report.figures import checks_figures, focus_figure, timeline_figure
from rotcal.report.markup import esc, section
from rotcal.report.page import document
from rotcal.report.run_data import ReportError, RunData, load_run
from rotcal.report.sections import (
    budgets_section,
    calibration_section,
    calibrations_used_section,
    checks_table,
    header,
    program_section,
    status_of,
    unreported_section,
    values_section,
)

__all__ = ["ReportError", "RunData", "build_report", "load_run", "write_report"]

REPORT_NAME = "report.html"


def build_report(run: RunData, frames: Mapping[str, npt.NDArray[Any]] | None = None) -> str:
    """The report's HTML for a loaded run record; `frames` as `write_report` takes them."""
    body: list[tuple[str, str, str]] = []  # (anchor, navigation label, html)
    body.append(("values", "Values", values_section(run)))
    unreported = unreported_section(run)
    if unreported:
        body.append(("unreported", "Not reported", unreported))
    if run.checks:
        plot = checks_figures(run.checks)
        body.append(("checks", "Checks", section("checks", "Checks",
                                                  checks_table(run) + plot)))
    calibration = calibration_section(run)
    if calibration:
        body.append(("calibration", "Calibration", calibration))
    used = calibrations_used_section(run)
    if used:
        body.append(("used", "Calibrations used", used))
    budgets = budgets_section(run)
    if budgets:
        body.append(("budgets", "Budgets", budgets))
    images = Images(run, frames)
    edges = "".join(edge_figures(run, images)) + other_images(run, images)
    if edges:
        body.append(("edges", "Images", section("edges", "Edges and images", edges)))
    circles = circle_figures(run)
    if circles:
        body.append(("circles", "Circles", section("circles", "Circle fits", "".join(circles))))
    focus = [f for i, e in enumerate(run.events("focus"), start=1)
             if (f := focus_figure(e, i)) is not None]
    if focus:
        body.append(("focus", "Focus", section(
            "focus", "Focus curves", f"<div class=\"figures\">{''.join(focus)}</div>")))
    timeline = timeline_figure(run)
    if timeline:
        body.append(("timeline", "Timeline", section("timeline", "Journal", timeline)))
    program = program_section(run)
    if program:
        body.append(("program", "Program", program))
    nav = [("run", "Run")] + [(anchor, label) for anchor, label, _ in body]
    if run.error is not None:
        nav.insert(0, ("error", "Error"))
    _, headline, _ = status_of(run)
    name = run.provenance.get("program") or run.run_dir.name
    footer = (f"Report of the run record <code>{esc(run.run_dir)}</code>, written by "
              "<code>rotcal report</code>; every number shows its full precision on hover.")
    return document(f"{name}: {headline}", header(run), nav,
                    "".join(html for _, _, html in body), footer)


def write_report(run_dir: Path, frames: Mapping[str, npt.NDArray[Any]] | None = None) -> Path:
    """Write `run_dir/report.html` from the record in `run_dir`; return its path.

    `frames`: pixels of saved images already in memory, by their name in the record
    (`images/capture_0001.png`), the same pixels as those files (`RunRecord.frames`, at
    the end of the run that saved them); the report takes them instead of decoding the
    files again. The report is the same with or without them.

    Raises ReportError when the record has no readable result.json.
    """
    html = build_report(load_run(run_dir), frames)
    path = run_dir / REPORT_NAME
    fd, tmp = tempfile.mkstemp(dir=run_dir, prefix=f".{REPORT_NAME}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            f.write(html)
        os.chmod(tmp, 0o644)  # mkstemp makes it private; a report is for reading
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path
