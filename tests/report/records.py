"""Run records for the report tests: real runs on the virtual machine, made once per session.

The calibration runs on a sensor decimated ×4 to keep the tests quick; the aborted run is a
small program whose seek runs out of travel.
"""

from __future__ import annotations

import contextlib
import io
from pathlib import Path

from rotcal.cli import main

REPO = Path(__file__).resolve().parents[2]
SCENE = REPO / "programs" / "scenes" / "calibrate_axis.toml"

ABORTING_PROGRAM = """\
# Look for the block's left edge, but not far enough: the seek runs out of travel.
program "short_seek"

param start = (196.35 mm, 285.0 mm, 4.7 mm) "where the camera starts"

rotate table to 0 deg
move X to start.x, Y to start.y, Z to start.z
capture
found = seek Y by 0.5 mm until edge vertical within 1 mm
report found
"""
ABORT_LINE = 9


def run_quietly(argv: list[str]) -> int:
    """`rotcal ARGV` with its output swallowed; returns the exit status."""
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        return main(argv)


def calibration_record(out: Path, store: Path) -> Path:
    status = run_quietly(["run", str(REPO / "programs" / "calibrate_axis.mprog"),
                          "--decimation", "4", "--out", str(out), "--quiet",
                          "--store", str(store)])
    assert status == 0, f"the calibration run failed with status {status}"
    return out


def aborted_record(folder: Path, store: Path) -> Path:
    program = folder / "short_seek.mprog"
    program.write_text(ABORTING_PROGRAM, encoding="utf-8")
    out = folder / "run"
    status = run_quietly(["run", str(program), "--scene", str(SCENE), "--decimation", "4",
                          "--out", str(out), "--quiet", "--store", str(store)])
    assert status == 3, f"the short seek should abort (status 3), got {status}"
    return out


def budget_record(out: Path, store: Path) -> Path:
    status = run_quietly(["run", str(REPO / "programs" / "paper_table1.mprog"), "--out",
                          str(out), "--quiet", "--store", str(store)])
    assert status == 0, f"the budget run failed with status {status}"
    return out
