"""The calibration store: history kept, latest and numbered look-ups, clear errors."""

from __future__ import annotations

import threading
from pathlib import Path

import pytest

from rotcal.store import SqliteStore, StoreError, default_store_path
from tests.helpers import run_text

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
