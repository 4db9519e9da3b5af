"""The calibration store: history kept, latest and numbered look-ups, clear errors."""

from __future__ import annotations

import os
import tempfile
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import pytest

from rotcal.store import SqliteStore, StoreError, default_store_path
from tests.helpers import run_text, sqlite_file

NOBODY = 65534
CAL = {"origin_mm": [204.8, 278.5, -10.3], "direction": [0.0, 0.0, 1.0],
       "k_mm": {"value": 0.00115, "unit": "mm"}}


def test_history_is_kept_and_latest_is_the_newest(tmp_path: Path) -> None:
    store = SqliteStore(tmp_path / "s" / "cal.sqlite")
    first = store.save("calibrate_axis", "runs/a", CAL, {"p": 1})
    second = store.save("calibrate_pixel_size", "runs/b", {**CAL, "origin_mm": [1, 2, 3]}, {})
    assert [c.id for c in store.history()] == [first.id, second.id]
    assert store.latest().id == second.id
    assert store.latest("calibrate_axis").calibration["origin_mm"] == [204.8, 278.5, -10.3]
    assert store.get(first.id).provenance == {"p": 1}


def test_missing_store_and_unknown_entries_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(StoreError, match="no calibration store at"):
        SqliteStore(tmp_path / "none.sqlite").latest()
    store = SqliteStore(tmp_path / "cal.sqlite")
    store.save("a", "r", CAL, {})
    with pytest.raises(StoreError, match=r"no calibration from program .b."):
        store.latest("b")
    with pytest.raises(StoreError, match="no calibration number 99"):
        store.get(99)


def test_corrupted_store_is_a_clear_error(tmp_path: Path) -> None:
    path = tmp_path / "cal.sqlite"
    path.write_bytes(b"this is not a database" * 100)
    with pytest.raises(StoreError, match=r"cannot be used|damaged"):
        SqliteStore(path).latest()


def test_concurrent_saves_all_land(tmp_path: Path) -> None:
    path = tmp_path / "cal.sqlite"
    SqliteStore(path).save("warm", "r", CAL, {})
    errors: list[Exception] = []

    def save(i: int) -> None:
        try:
            SqliteStore(path).save(f"p{i}", "r", CAL, {})
        except Exception as exc:
            errors.append(exc)

    threads = [threading.Thread(target=save, args=(i,)) for i in range(8)]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert not errors
    assert len(SqliteStore(path).history()) == 9


def test_default_location(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.setenv("ROTCAL_STORE", str(tmp_path / "x.sqlite"))
    assert default_store_path() == tmp_path / "x.sqlite"
    assert default_store_path(Path("given.sqlite")) == Path("given.sqlite")
    monkeypatch.delenv("ROTCAL_STORE")
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path))
    assert default_store_path() == tmp_path / "rotcal" / "calibrations.sqlite"


def test_programs_save_and_use_calibrations(tmp_path: Path) -> None:
    store = SqliteStore(tmp_path / "cal.sqlite")
    outcome, _ = run_text(tmp_path / "a", """\
program "calibrate"
k_mm = 1.15 um/px * 1 px
save calibration origin (204.8 mm, 278.5 mm, -10.3 mm), direction (0, 0, 1), k_mm k_mm
""", store=store)
    assert outcome.result["calibration"]["store"]["id"] == 1
    outcome, _ = run_text(tmp_path / "b", """\
program "use"
axis = calibration("calibrate")
o = axis.origin
k = axis.k_mm
p = to_table((205.8 mm, 278.5 mm, 0 mm), axis, 90 deg)
report o, k, p
""", store=store)
    values = outcome.result["values"]
    assert values["o"]["value"] == pytest.approx([204.8, 278.5, -10.3])
    assert values["k"]["value"] == pytest.approx(0.00115)
    # 1 mm along +X from the axis, table at +90°: in the table frame it lies along −Y
    assert values["p"]["value"] == pytest.approx([0.0, -1.0, 10.3], abs=1e-12)
    assert outcome.result["provenance"]["calibrations_used"][0]["id"] == 1


def test_using_a_missing_calibration_aborts_clearly(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, "axis = calibration()\nreport axis\n",
                          store=SqliteStore(tmp_path / "none.sqlite"))
    assert outcome.error is not None and "no calibration store at" in outcome.error["message"]
    assert outcome.error["line"] == 1


# -- issue 17: stores that are not what they seem --------------------------------------


def test_a_folder_in_the_stores_place_is_reported_as_a_folder(tmp_path: Path) -> None:
    folder = tmp_path / "calibrations.sqlite"
    folder.mkdir()
    store = SqliteStore(folder)
    for action in (store.latest, store.has, store.history, store.check_writable):
        with pytest.raises(StoreError, match=r"is a folder, not a calibration store file"):
            action()
    with pytest.raises(StoreError, match=r"is a folder"):
        store.save("p", "r", CAL, {})


def test_reading_an_empty_store_file_writes_nothing_into_it(tmp_path: Path) -> None:
    path = tmp_path / "cal.sqlite"
    path.touch()
    store = SqliteStore(path)
    assert not store.has()
    assert store.history() == []
    with pytest.raises(StoreError, match="holds no calibration yet"):
        store.latest()
    assert path.read_bytes() == b""
    assert store.save("p", "r", CAL, {}).id == 1  # a save makes it a store


@pytest.mark.parametrize(("statement", "words"), [
    ("CREATE TABLE calibrations (id INTEGER PRIMARY KEY, program TEXT, saved_at TEXT)",
     r"its table 'calibrations' lacks the columns run_dir, calibration, provenance"),
    ("CREATE TABLE calibrations (id INTEGER PRIMARY KEY, name TEXT)",
     r"lacks the columns program, saved_at"),
    ("CREATE TABLE measurements (x REAL)",
     r"is an SQLite database but not a calibration store \(it holds the tables measurements"),
])
def test_a_store_with_the_wrong_schema_is_named_as_such(
        tmp_path: Path, statement: str, words: str) -> None:
    path = sqlite_file(tmp_path / "cal.sqlite", statement)
    before = path.read_bytes()
    store = SqliteStore(path)
    for action in (store.latest, store.has, store.history, store.check_writable):
        with pytest.raises(StoreError, match=words):
            action()
    with pytest.raises(StoreError, match=words):
        store.save("p", "r", CAL, {})
    assert path.read_bytes() == before  # nothing written into another program's database


@pytest.mark.parametrize(("column", "text"), [
    ("calibration", "[1, 2, 3]"), ("calibration", "7"), ("calibration", "not json"),
    ("provenance", "null"), ("calibration", "[" * 100_000),
])
def test_a_row_that_is_not_a_json_object_is_a_damaged_store(
        tmp_path: Path, column: str, text: str) -> None:
    path = tmp_path / "cal.sqlite"
    SqliteStore(path).save("calibrate_axis", "r", CAL, {})
    sqlite_file(path, f"UPDATE calibrations SET {column} = '{text}'")
    store = SqliteStore(path)
    words = rf"is damaged: the {column} of calibration number 1 is not a JSON object"
    for action in (store.latest, store.history, lambda: store.get(1)):
        with pytest.raises(StoreError, match=words):
            action()


def test_a_row_whose_program_is_not_text_is_a_damaged_store(tmp_path: Path) -> None:
    path = tmp_path / "cal.sqlite"
    SqliteStore(path).save("calibrate_axis", "r", CAL, {})
    sqlite_file(path, "UPDATE calibrations SET program = X'6162'")  # a blob, not text
    with pytest.raises(StoreError, match=r"the row with id 1 has a program, time or run folder"):
        SqliteStore(path).latest()


@contextmanager
def unprivileged() -> Iterator[None]:
    """File permissions bind only users other than root: as root, act as nobody."""
    if os.geteuid() != 0:
        yield
        return
    os.setegid(NOBODY)
    os.seteuid(NOBODY)
    try:
        yield
    finally:
        os.seteuid(0)
        os.setegid(0)


@pytest.fixture
def open_folder() -> Iterator[Path]:
    """A folder every user can enter (pytest's own are its owner's only)."""
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        folder.chmod(0o755)
        yield folder


def test_a_read_only_store_is_found_by_check_writable_before_any_save(
        open_folder: Path) -> None:
    path = open_folder / "cal.sqlite"
    SqliteStore(path).save("calibrate_axis", "r", CAL, {})
    path.chmod(0o444)
    store = SqliteStore(path)
    with unprivileged():
        assert store.latest().calibration == CAL  # reading needs no write access
        with pytest.raises(StoreError, match=r"cal\.sqlite cannot be written \(attempt to "
                                             r"write a readonly database\)"):
            store.check_writable()
        with pytest.raises(StoreError, match="cannot save into"):
            store.save("calibrate_axis", "r", CAL, {})
        with pytest.raises(StoreError, match=r"new\.sqlite cannot be written \(cannot create "
                                             r"a file in"):
            SqliteStore(open_folder / "new.sqlite").check_writable()


def test_check_writable_changes_nothing_and_passes_a_store_that_can_be_saved_into(
        tmp_path: Path) -> None:
    path = tmp_path / "cal.sqlite"
    SqliteStore(path).save("calibrate_axis", "r", CAL, {})
    before = path.read_bytes()
    SqliteStore(path).check_writable()
    assert path.read_bytes() == before
    assert [c.id for c in SqliteStore(path).history()] == [1]
    empty = tmp_path / "empty.sqlite"
    empty.touch()
    SqliteStore(empty).check_writable()
    assert empty.read_bytes() == b""
    SqliteStore(tmp_path / "new" / "deeper" / "cal.sqlite").check_writable()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.sqlite", "empty.sqlite"]


def test_check_writable_refuses_a_store_under_a_file(tmp_path: Path) -> None:
    (tmp_path / "file").write_text("x")
    with pytest.raises(StoreError, match=r"cannot be written \(.*file is a file, not a folder"):
        SqliteStore(tmp_path / "file" / "sub" / "cal.sqlite").check_writable()
