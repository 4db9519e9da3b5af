"""`rotcal run --out`: the record's folder is the run's own, checked before anything moves."""

from __future__ import annotations

import json
import os
from collections.abc import Callable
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


def _earlier_record(out: Path) -> None:
    """What a run leaves, and an atomic write cut short by a kill."""
    (out / "images").mkdir(parents=True)
    (out / "images" / "capture_0042.png").write_bytes(b"old")
    for name in ("result.json", "journal.jsonl", "report.html", ".result.json.k2j4x.tmp",
                 ".report.html.9a8b.tmp"):
        (out / name).write_text("old", encoding="utf-8")


def test_overwrite_empties_an_earlier_record_then_runs(tmp_path: Path) -> None:
    out = tmp_path / "out"
    _earlier_record(out)
    assert _run(tmp_path, out, "--overwrite") == 0
    assert sorted(p.name for p in out.iterdir()) == ["images", "journal.jsonl", "report.html",
                                                      "result.json"]
    assert list((out / "images").iterdir()) == []  # the old image is gone; this run saved none
    result = json.loads((out / "result.json").read_text(encoding="utf-8"))
    assert result["status"] == "completed"


def _link_to_outside(out: Path, name: str) -> None:
    outside = out.parent / "keep.txt"
    outside.write_text("beside the folder", encoding="utf-8")
    (out / name).symlink_to(outside)


FOREIGN: list[tuple[str, Callable[[Path], object]]] = [
    ("notes.txt", lambda out: (out / "notes.txt").write_text("mine", encoding="utf-8")),
    ("scenes", lambda out: (out / "scenes").mkdir()),
    ("images/notes.txt",
     lambda out: (out / "images" / "notes.txt").write_text("mine", encoding="utf-8")),
    ("images/old", lambda out: (out / "images" / "old").mkdir()),
    ("journal.jsonl.bak",
     lambda out: (out / "journal.jsonl.bak").write_text("mine", encoding="utf-8")),
    ("link", lambda out: _link_to_outside(out, "link")),
    ("images/capture_0043.png", lambda out: _link_to_outside(out, "images/capture_0043.png")),
]


@pytest.mark.usefixtures("never_built")
@pytest.mark.parametrize(("foreign", "make"), FOREIGN, ids=[f for f, _ in FOREIGN])
def test_overwrite_refuses_a_folder_that_holds_more_than_a_record(
        tmp_path: Path, foreign: str, make: Callable[[Path], object],
        capsys: pytest.CaptureFixture[str]) -> None:
    """Anything a run never writes is the user's: refused, and nothing at all is deleted."""
    out = tmp_path / "out"
    _earlier_record(out)
    make(out)
    before = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    assert _run(tmp_path, out, "--overwrite") == 1
    err = _error(capsys)
    assert (f"--overwrite empties only an earlier run's record, and {out} holds "
            f"{out / foreign}, which is not part of one; choose another folder") in err
    assert "nothing was moved" in err
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == before
    assert (out / "images" / "capture_0042.png").read_bytes() == b"old"


@pytest.mark.usefixtures("never_built")
def test_overwrite_keeps_the_files_a_program_includes(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    """`cd ow/other; rotcal run ../prog.mprog --out ../lib --overwrite`: the folder holds the
    program's include (and notes), none of which the program, store or current folder
    protect."""
    ow = tmp_path / "ow"
    (ow / "other").mkdir(parents=True)
    (ow / "lib").mkdir()
    (ow / "lib" / "two.mprog").write_text("procedure two()\n    y = 2 mm\n    report y\nend\n",
                                         encoding="utf-8")
    (ow / "lib" / "notes.txt").write_text("mine", encoding="utf-8")
    (ow / "prog.mprog").write_text('program "p"\ninclude "lib/two.mprog"\ntwo()\n',
                                   encoding="utf-8")
    monkeypatch.chdir(ow / "other")
    assert main(["run", "../prog.mprog", "--out", "../lib", "--overwrite", "--quiet",
                 "--store", str(tmp_path / "cal.sqlite")]) == 1
    assert ("holds ../lib/notes.txt, which is not part of one; choose another folder"
            in _error(capsys))
    assert sorted(p.name for p in (ow / "lib").iterdir()) == ["notes.txt", "two.mprog"]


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
