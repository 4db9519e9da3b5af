"""The loader's include rules: the program's tree, the standard library, and nothing else.

The golden cases (tests/diagnostics/errors/include_*) show each refusal's message; these
tests cover what a golden file cannot: programs anywhere on disk, links, and a library of the
test's own making.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from rotcal import loader
from rotcal.check import check
from rotcal.diagnostics import render
from rotcal.loader import LoadResult, library_folder, load_program
from tests.helpers import write

SHIPPED_LIB = Path(__file__).resolve().parents[1] / "programs" / "lib"


def _load(path: Path) -> LoadResult:
    return load_program(path, path.name)


def _errors(loaded: LoadResult) -> list[str]:
    return [render(d, loaded.sources.get(d.span.file)) for d in loaded.diagnostics]


@pytest.fixture
def own_library(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """A standard library of the test's own, outside the program's folder."""
    folder = tmp_path / "site" / "rotcal" / "lib"
    folder.mkdir(parents=True)
    monkeypatch.setattr(loader, "library_folder", lambda: folder.resolve())
    return folder


def test_the_library_is_the_shipped_programs_lib() -> None:
    assert library_folder() == SHIPPED_LIB.resolve()
    assert {p.name for p in library_folder().glob("*.mprog")} >= {
        "edges.mprog", "focus.mprog", "pins.mprog", "pixel.mprog"}


def test_a_program_anywhere_includes_the_library_by_its_name(tmp_path: Path) -> None:
    """From a folder with no lib/ of its own: the library file is read, named
    rotcal:lib/..., and its procedures are there for the checker."""
    path = write(tmp_path / "elsewhere", 'program "p"\ninclude "rotcal:lib/focus.mprog"\n'
                 "x = focus_X(1 mm, middle_rows())\nreport x\n")
    loaded = _load(path)
    assert loaded.unit is not None and _errors(loaded) == []
    assert list(loaded.sources) == ["prog.mprog", "rotcal:lib/focus.mprog"]
    assert loaded.sources["rotcal:lib/focus.mprog"] == (SHIPPED_LIB / "focus.mprog").read_text(
        "utf-8")
    assert check(loaded.unit).errors == []


def test_without_the_include_the_library_is_not_there(tmp_path: Path) -> None:
    path = write(tmp_path, 'program "p"\nx = focus_X(1 mm)\nreport x\n')
    loaded = _load(path)
    assert loaded.unit is not None
    assert any("focus_X" in d.message for d in check(loaded.unit).errors)


def test_a_library_file_includes_its_neighbours_by_relative_path(
        tmp_path: Path, own_library: Path) -> None:
    write(own_library, "include \"half.mprog\"\nprocedure twice(a)\n    return 2 * half(a) * 2\n"
          "end\n", "double.mprog")
    write(own_library, "procedure half(a)\n    return a / 2\nend\n", "half.mprog")
    path = write(tmp_path / "prog", 'include "rotcal:lib/double.mprog"\nx = twice(1 mm)\n'
                 "report x\n")
    loaded = _load(path)
    assert loaded.unit is not None and _errors(loaded) == []
    assert list(loaded.sources) == ["prog.mprog", "rotcal:lib/double.mprog",
                                    "rotcal:lib/half.mprog"]


def test_a_library_file_cannot_reach_out_of_the_library(
        tmp_path: Path, own_library: Path) -> None:
    """Not to the program's folder beside it, not anywhere by a link."""
    write(tmp_path / "site", "procedure secret()\n    return 1\nend\n", "secret.mprog")
    (own_library / "linked.mprog").symlink_to(tmp_path / "site" / "secret.mprog")
    write(own_library, 'include "../secret.mprog"\n', "climbs.mprog")
    write(own_library, 'include "linked.mprog"\n', "links.mprog")
    for name, written in (("climbs", "../secret.mprog"), ("links", "linked.mprog")):
        path = write(tmp_path / "prog", f'include "rotcal:lib/{name}.mprog"\n', f"{name}.mprog")
        loaded = _load(path)
        assert [d.span.file for d in loaded.diagnostics] == [f"rotcal:lib/{name}.mprog"]
        message = loaded.diagnostics[0].message
        assert message.startswith(f"'{written}' is outside the standard library"), message


def test_a_link_in_the_programs_folder_cannot_lead_out_of_it(tmp_path: Path) -> None:
    write(tmp_path, "procedure secret()\n    return 1\nend\n", "secret.mprog")
    (tmp_path / "prog" / "lib").mkdir(parents=True)
    (tmp_path / "prog" / "lib" / "linked.mprog").symlink_to(tmp_path / "secret.mprog")
    loaded = _load(write(tmp_path / "prog", 'include "lib/linked.mprog"\n'))
    assert _errors(loaded) == [
        "prog.mprog:1:1: error: 'lib/linked.mprog' is outside the program's folder; an "
        "include must stay inside it\n    include \"lib/linked.mprog\"\n    ^"]


@pytest.mark.parametrize("written", [
    "rotcal:../secret.mprog", "rotcal:lib/../secret.mprog", "rotcal:lib/../../secret.mprog",
    "rotcal:/etc/passwd", "rotcal:lib/sub/../../secret.mprog", "rotcal:secret.mprog", "rotcal:",
])
def test_no_library_name_leads_out_of_the_library(
        tmp_path: Path, own_library: Path, written: str) -> None:
    write(tmp_path / "site", "procedure secret()\n    return 1\nend\n", "secret.mprog")
    write(tmp_path / "site" / "rotcal", "procedure secret()\n    return 1\nend\n",
          "secret.mprog")
    loaded = _load(write(tmp_path / "prog", f'include "{written}"\n'))
    assert [d.message for d in loaded.diagnostics] == [
        f"'{written}' is outside the standard library; its files are named "
        "rotcal:lib/NAME.mprog, and an include must stay among them"]
    assert list(loaded.sources) == ["prog.mprog"]  # nothing else was read


def test_an_error_in_a_library_file_is_shown_under_its_library_name(
        tmp_path: Path, own_library: Path) -> None:
    write(own_library, "procedure broken(d)\n    move X d\nend\n", "broken.mprog")
    loaded = _load(write(tmp_path / "prog", 'include "rotcal:lib/broken.mprog"\n'))
    assert _errors(loaded) == [
        "rotcal:lib/broken.mprog:2:12: error: unexpected name 'd'; expected 'by' or 'to'\n"
        "        move X d\n               ^"]


def test_the_library_by_name_and_by_relative_path_cycle_alike(
        tmp_path: Path, own_library: Path) -> None:
    """A cycle through the library is caught however each step names its file."""
    write(own_library, 'include "b.mprog"\n', "a.mprog")
    write(own_library, 'include "rotcal:lib/a.mprog"\n', "b.mprog")
    loaded = _load(write(tmp_path / "prog", 'include "rotcal:lib/a.mprog"\n'))
    assert [(d.span.file, d.message) for d in loaded.diagnostics] == [
        ("rotcal:lib/b.mprog",
         "'rotcal:lib/a.mprog' is included in a cycle: a.mprog → b.mprog → a.mprog")]
