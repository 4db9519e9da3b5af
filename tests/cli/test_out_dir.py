"""`rotcal run --out`: the record's folder is the run's own, checked before anything moves."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import pytest

from rotcal.cli import main
from rotcal.cli import out_dir as out_dir_module
from rotcal.cli.machines import MachineChoice

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "programs" / "scenes" / "calibrate_axis.toml"
PROGRAM = 'program "moves"\nmove X to 190 mm\nx = reading X\nreport x\n'


@pytest.fixture
def never_built(monkeypatch: pytest.MonkeyPatch) -> None:
    """Building the machine fails the test: a refused --out must come before it."""
    def build(self: MachineChoice, program: Path) -> Any:
        raise AssertionError("the machine was built")

    monkeypatch.setattr(MachineChoice, "build", build)


def _run(tmp: Path, out: Path, *extra: str) -> int:
    program = tmp / "moves.mprog"
    program.write_text(PROGRAM, encoding="utf-8")
    return main(["run", str(program), "--scene", str(SCENE), "--decimation", "8",
                 "--out", str(out), "--quiet", *extra])


def _error(capsys: pytest.CaptureFixture[str]) -> str:
    err = capsys.readouterr().err
    assert "internal error" not in err and "Traceback" not in err
    return err


@pytest.mark.usefixtures("never_built")
def test_a_folder_that_is_not_empty_is_refused(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    (out / "images").mkdir(parents=True)
    (out / "images" / "capture_0001.png").write_bytes(b"an earlier run's image")
    assert _run(tmp_path, out) == 1
    err = _error(capsys)
    assert f"--out {out} is not empty" in err and "--overwrite" in err
    assert "nothing was moved" in err
    assert (out / "images" / "capture_0001.png").read_bytes() == b"an earlier run's image"


def test_overwrite_empties_the_folder_then_runs(tmp_path: Path) -> None:
    out = tmp_path / "out"
    (out / "images").mkdir(parents=True)
    (out / "images" / "capture_0042.png").write_bytes(b"old")
    (out / "notes.txt").write_text("old", encoding="utf-8")
    outside = tmp_path / "keep.txt"
    outside.write_text("beside the folder", encoding="utf-8")
    (out / "link").symlink_to(outside)
    assert _run(tmp_path, out, "--overwrite") == 0
    assert sorted(p.name for p in out.iterdir()) == ["images", "journal.jsonl", "report.html",
                                                      "result.json"]
    assert list((out / "images").iterdir()) == []  # the old image is gone; this run saved none
    assert outside.read_text(encoding="utf-8") == "beside the folder"  # a link, not followed
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert result["status"] == "completed"


def test_an_empty_folder_needs_no_overwrite(tmp_path: Path) -> None:
    out = tmp_path / "out"
    out.mkdir()
    assert _run(tmp_path, out) == 0
    assert (out / "result.json").is_file()
    assert not (out / out_dir_module.PROBE_NAME).exists()


@pytest.mark.usefixtures("never_built")
@pytest.mark.parametrize("overwrite", [(), ("--overwrite",)])
def test_out_naming_an_existing_file_is_refused(tmp_path: Path, overwrite: tuple[str, ...],
                                                capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "result.txt"
    out.write_text("not a folder", encoding="utf-8")
    assert _run(tmp_path, out, *overwrite) == 1
    assert f"--out {out} is a file" in _error(capsys)
    assert out.read_text(encoding="utf-8") == "not a folder"


@pytest.mark.usefixtures("never_built")
def test_out_under_a_file_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x", encoding="utf-8")
    out = blocker / "run" / "deeper"
    assert _run(tmp_path, out) == 1
    assert f"--out {out} is under {blocker}, which is a file" in _error(capsys)


@pytest.mark.usefixtures("never_built")
def test_out_in_a_forbidden_folder_is_refused(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """/sys takes no new folder, not even from root (its permissions alone would not stop a
    root user: a forbidden place that really refuses)."""
    out = Path("/sys") / f"rotcal-test-{os.getpid()}"
    assert _run(tmp_path, out) == 1
    assert f"--out {out} cannot be made: " in _error(capsys)
    assert not out.exists()


@pytest.mark.usefixtures("never_built")
def test_a_folder_that_refuses_writes_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    """A read-only folder, as the probe meets it (injected: root writes anywhere)."""
    real_open = os.open

    def refuse(path: Any, flags: int, mode: int = 0o777) -> int:
        if Path(path).name == out_dir_module.PROBE_NAME:
            raise PermissionError(13, "Permission denied", str(path))
        return real_open(path, flags, mode)

    monkeypatch.setattr(os, "open", refuse)
    out = tmp_path / "read-only"
    assert _run(tmp_path, out) == 1
    assert f"cannot write in --out {out}: permission denied" in _error(capsys)


@pytest.mark.usefixtures("never_built")
def test_overwrite_never_empties_the_folder_of_the_program(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert _run(tmp_path, tmp_path, "--overwrite") == 1
    assert f"--overwrite would empty {tmp_path}, which holds" in _error(capsys)
    assert (tmp_path / "moves.mprog").is_file()
