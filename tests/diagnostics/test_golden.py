"""Golden diagnostics: `rotcal check` prints exactly the expected text for every case.

The pattern of NIST's DMIS test suite: inputs that must check clean, inputs with errors, and
the expected output for each. Every `errors/NAME.mprog` and `warnings/NAME.mprog` has
`NAME.expected` beside it: the exact stderr of `rotcal check NAME.mprog` run in that folder
(so positions read `NAME.mprog:LINE:COL`). Errors exit 1; warnings alone exit 0; the `ok/`
cases and every shipped program under `programs/` print nothing and exit 0.

`ROTCAL_REGOLD=1 pytest tests/diagnostics` rewrites the golden files from what the checker
prints now; read every changed file (`git diff tests/diagnostics`) before keeping it.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from rotcal.cli import main

HERE = Path(__file__).parent
REPO = HERE.parents[1]
ERRORS = sorted((HERE / "errors").glob("*.mprog"))
WARNINGS = sorted((HERE / "warnings").glob("*.mprog"))
OK = sorted((HERE / "ok").glob("*.mprog"))
SHIPPED = sorted((REPO / "programs").glob("**/*.mprog"))
REGOLD = os.environ.get("ROTCAL_REGOLD") == "1"
CASE_COMMENT = "# tests: "
HEADER = re.compile(r"(?P<file>[^:]+):(?P<line>\d+):(?P<column>\d+): (?:error|warning): .+")
INDENT = "    "  # before the shown source line and its caret
MIN_ERROR_CASES = 40
MIN_WARNING_CASES = 2


def _id(path: Path) -> str:
    return path.relative_to(REPO).as_posix()


def _expected_path(program: Path) -> Path:
    return program.with_suffix(".expected")


def _golden(program: Path, actual: str) -> str:
    """The expected stderr of checking `program` (rewritten first under ROTCAL_REGOLD=1)."""
    path = _expected_path(program)
    if REGOLD:
        path.write_text(actual, encoding="utf-8", newline="")
    return _read(path)


def _read(path: Path) -> str:
    """A golden file's exact text (no newline translation)."""
    with path.open(encoding="utf-8", newline="") as f:
        return f.read()


def _check(program: Path, monkeypatch: pytest.MonkeyPatch,
           capsys: pytest.CaptureFixture[str]) -> tuple[int, str, str]:
    """`rotcal check NAME` run in the program's folder: (exit status, stdout, stderr)."""
    monkeypatch.chdir(program.parent)
    status = main(["check", program.name])
    captured = capsys.readouterr()
    return status, captured.out, captured.err


@pytest.mark.parametrize("program", ERRORS, ids=_id)
def test_error_case_prints_its_golden_diagnostics_and_exits_1(
        program: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = _check(program, monkeypatch, capsys)
    assert err == _golden(program, err)
    assert out == ""
    assert status == 1


@pytest.mark.parametrize("program", WARNINGS, ids=_id)
def test_warning_case_prints_its_golden_warnings_and_exits_0(
        program: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = _check(program, monkeypatch, capsys)
    assert err == _golden(program, err)
    assert out == ""
    assert status == 0


@pytest.mark.parametrize("program", [*SHIPPED, *OK], ids=_id)
def test_valid_program_checks_clean(program: Path, monkeypatch: pytest.MonkeyPatch,
                                    capsys: pytest.CaptureFixture[str]) -> None:
    status, out, err = _check(program, monkeypatch, capsys)
    assert (status, out, err) == (0, "", "")


def test_real_command_line_reports_and_exits_1_when_any_program_is_invalid() -> None:
    """`python -m rotcal check` as a user runs it: a valid and an invalid program together."""
    errors = HERE / "errors"
    case = errors / "check_several_errors.mprog"
    done = subprocess.run(
        [sys.executable, "-m", "rotcal", "check", "../ok/simple.mprog", case.name],
        cwd=errors, capture_output=True, encoding="utf-8", check=False, timeout=60)
    assert done.stderr == _read(_expected_path(case))
    assert done.stdout == ""
    assert done.returncode == 1


def _first_line(program: Path) -> str:
    return program.read_bytes().removeprefix(b"\xef\xbb\xbf").split(b"\n", 1)[0].decode(
        "utf-8", errors="replace")


def test_the_catalogue_is_complete() -> None:
    """Enough cases; each says what it tests; every case has its golden file and no orphans."""
    assert len(ERRORS) >= MIN_ERROR_CASES
    assert len(WARNINGS) >= MIN_WARNING_CASES
    assert len(OK) >= 1
    for folder, cases in (("errors", ERRORS), ("warnings", WARNINGS)):
        goldens = {p.stem for p in (HERE / folder).glob("*.expected")}
        assert goldens == {p.stem for p in cases}, folder
    for program in [*ERRORS, *WARNINGS]:
        assert _first_line(program).startswith(CASE_COMMENT), program.name


@pytest.mark.parametrize("program", ERRORS, ids=_id)
def test_error_golden_file_names_an_error_at_a_position(program: Path) -> None:
    golden = _read(_expected_path(program))
    assert ": error: " in golden
    assert golden.endswith("\n")
    assert "Traceback" not in golden and "_NL" not in golden and "$END" not in golden


@pytest.mark.parametrize("program", WARNINGS, ids=_id)
def test_warning_golden_file_holds_warnings_only(program: Path) -> None:
    golden = _read(_expected_path(program))
    assert ": warning: " in golden
    assert ": error: " not in golden


def _source_lines(path: Path) -> list[str]:
    text = path.read_bytes().decode("utf-8", errors="replace").removeprefix("\ufeff")
    return text.replace("\r\n", "\n").split("\n")


@pytest.mark.parametrize("program", [*ERRORS, *WARNINGS], ids=_id)
def test_golden_file_shows_the_named_line_with_the_caret_under_the_column(
        program: Path) -> None:
    """Each diagnostic: its header, then line LINE of FILE, then a caret under COLUMN.

    Guards the hand-written golden files (those the checker does not print yet).
    """
    lines = _read(_expected_path(program)).splitlines()
    assert len(lines) % 3 == 0, "each diagnostic is a header, a source line and a caret"
    for header, shown, caret in zip(lines[0::3], lines[1::3], lines[2::3], strict=True):
        match = HEADER.fullmatch(header)
        assert match, header
        line, column = int(match["line"]), int(match["column"])
        assert shown.startswith(INDENT) and caret.startswith(INDENT)
        assert caret.strip() == "^"
        source = _printable(_source_lines(program.parent / match["file"])[line - 1])
        excerpt = shown[len(INDENT):]
        if excerpt.endswith("…"):  # a long line, shown cut at the right
            assert source.startswith(excerpt[:-1])
        else:
            assert excerpt == source
        assert caret.index("^") - len(INDENT) == column - 1, header


def _printable(text: str) -> str:
    return "".join(c if c.isprintable() else " " for c in text)
