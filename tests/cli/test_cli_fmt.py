"""`rotcal fmt`: rewriting, --check's exit status and list, bad input as `rotcal check`."""

from __future__ import annotations

from pathlib import Path

import pytest

from rotcal.cli import main


def test_fmt_rewrites_and_check_lists(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    messy = tmp_path / "a.mprog"
    messy.write_text("x=1 mm\n", encoding="utf-8")
    tidy = tmp_path / "sub" / "b.mprog"
    tidy.parent.mkdir()
    tidy.write_text("y = 2 mm\n", encoding="utf-8")
    assert main(["fmt", "--check", str(tmp_path)]) == 1
    assert capsys.readouterr().out == f"{messy}: would be reformatted\n"
    assert messy.read_text(encoding="utf-8") == "x=1 mm\n"
    assert main(["fmt", str(tmp_path)]) == 0
    assert messy.read_text(encoding="utf-8") == "x = 1 mm\n"
    assert main(["fmt", "--check", str(tmp_path)]) == 0
    assert capsys.readouterr().out == f"{messy}: reformatted\n"


def test_bad_input_as_check_words_it(tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.mprog"
    bad.write_text("x = (1\n", encoding="utf-8")
    assert main(["check", str(bad)]) == 1
    checked = capsys.readouterr().err
    assert main(["fmt", str(bad)]) == 1
    err = capsys.readouterr().err
    assert err == checked
    assert err.startswith(f"{bad}:1:")
    assert "Traceback" not in err
    assert bad.read_text(encoding="utf-8") == "x = (1\n"
    assert main(["fmt", str(tmp_path / "missing.mprog")]) == 1
    assert "cannot read the file" in capsys.readouterr().err
