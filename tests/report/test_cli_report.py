"""`rotcal report RUN_DIR`: writes the report, or says plainly why it cannot."""

from __future__ import annotations

import argparse
import shutil
from pathlib import Path

import pytest

from rotcal.cli import report


def _rotcal_report(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="rotcal")
    report.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(["report", *argv])
    status: int = args.func(args)
    return status


def test_rebuilds_the_report(aborted_run: Path, tmp_path: Path,
                             capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "copy"
    shutil.copytree(aborted_run, run)
    (run / "report.html").unlink(missing_ok=True)
    assert _rotcal_report([str(run)]) == 0
    assert capsys.readouterr().out.strip() == str(run / "report.html")
    assert (run / "report.html").read_text(encoding="utf-8").startswith("<!DOCTYPE html>")


@pytest.mark.parametrize(("make", "expected"), [
    ("nothing", "is not a directory"),
    ("empty", "result.json is missing"),
    ("corrupt", "is not valid JSON"),
])
def test_missing_or_corrupt_record_is_one_line(tmp_path: Path, make: str, expected: str,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    run = tmp_path / "run"
    if make != "nothing":
        run.mkdir()
    if make == "corrupt":
        (run / "result.json").write_text("{\"status\": \"completed\", ")
    assert _rotcal_report([str(run)]) == 1
    err = capsys.readouterr().err
    assert err.startswith("rotcal report: error: ") and expected in err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err
