"""The trials file: a trial stored once, at once; a resumed run sees what is done."""

from __future__ import annotations

import sqlite3
from pathlib import Path

import pytest

from rotcal.simulate.store import TrialStore, TrialStoreError
from rotcal.simulate.trials import TrialResult

IDENTITY = {"program": "p", "scene": "seed = 1\n"}


def test_trials_survive_reopening(tmp_path: Path) -> None:
    path = tmp_path / "trials.sqlite"
    store = TrialStore(path, IDENTITY)
    good = TrialResult(2, True, 0, values={"X0": 1.5}, units={"X0": "mm"}, sources={"a_mm": 0.1})
    bad = TrialResult(1, False, 3, "p.mprog:4:1: error: no edge found")
    store.add(good)
    store.add(bad)
    store.close()
    again = TrialStore(path, IDENTITY)
    assert again.done_seeds() == {1, 2}
    assert again.results() == [bad, good]
    assert again.results([2]) == [good]
    assert again.finished_count() == 2


def test_a_trial_is_stored_once(tmp_path: Path) -> None:
    store = TrialStore(tmp_path / "t.sqlite", IDENTITY)
    store.add(TrialResult(1, True, 0))
    with pytest.raises(sqlite3.IntegrityError):
        store.add(TrialResult(1, True, 0))
    assert store.finished_count() == 1  # the refused write left nothing behind


def test_another_simulation_is_refused(tmp_path: Path) -> None:
    TrialStore(tmp_path / "t.sqlite", IDENTITY).close()
    with pytest.raises(TrialStoreError, match="holds trials of another simulation"):
        TrialStore(tmp_path / "t.sqlite", {**IDENTITY, "scene": "seed = 2\n"})


def test_a_file_that_is_not_sqlite_is_said(tmp_path: Path) -> None:
    path = tmp_path / "t.sqlite"
    path.write_text("not a database " * 100, "utf-8")
    with pytest.raises(TrialStoreError, match=r"t\.sqlite: "):
        TrialStore(path, IDENTITY)
