"""The calibration store: every saved calibration kept, never overwritten.

The default store is one SQLite file (the standard library's `sqlite3`), behind the small
`CalibrationStore` protocol so that a server database could serve later. Where it lives:
`--store PATH`, else the environment variable `ROTCAL_STORE`, else
`$XDG_DATA_HOME/rotcal/calibrations.sqlite` (`~/.local/share/rotcal/calibrations.sqlite`).
Each save is one transaction; concurrent savers wait for each other (busy timeout), so two
runs saving at once both land. Reading opens the file read-only and never writes into it (an
empty file stays empty); only a save creates the table. A file that is an SQLite database
but not a calibration store (another program's tables, a `calibrations` table without our
columns, a row whose calibration is not a JSON object) is a `StoreError` that says so.
`check_writable()` finds a store a save would fail on, before a run moves anything.
"""

from __future__ import annotations

import json
import os
import sqlite3
import tempfile
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

ENVIRONMENT_VARIABLE = "ROTCAL_STORE"
_TABLE = "calibrations"
_COLUMNS = ("id", "program", "saved_at", "run_dir", "calibration", "provenance")
_SELECT = f"SELECT {', '.join(_COLUMNS)} FROM {_TABLE}"
_SCHEMA = """
CREATE TABLE IF NOT EXISTS calibrations (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    program TEXT NOT NULL,
    saved_at TEXT NOT NULL,
    run_dir TEXT NOT NULL,
    calibration TEXT NOT NULL,
    provenance TEXT NOT NULL
)
"""


class StoreError(Exception):
    """The store is missing, unreadable, or holds no calibration that was asked for."""


@dataclass(frozen=True)
class StoredCalibration:
    id: int
    program: str
    saved_at: str
    run_dir: str
    calibration: Mapping[str, Any]  # origin_mm, direction, and whatever else was measured
    provenance: Mapping[str, Any]


class CalibrationStore(Protocol):
    def save(self, program: str, run_dir: str, calibration: Mapping[str, Any],
             provenance: Mapping[str, Any]) -> StoredCalibration: ...

    def latest(self, program: str | None = None) -> StoredCalibration: ...

    def has(self, program: str | None = None) -> bool:
        """Whether a calibration (from `program`) is stored; a missing store holds none."""
        ...

    def get(self, calibration_id: int) -> StoredCalibration: ...

    def history(self) -> list[StoredCalibration]: ...


def default_store_path(explicit: Path | None = None) -> Path:
    if explicit is not None:
        return explicit
    if os.environ.get(ENVIRONMENT_VARIABLE):
        return Path(os.environ[ENVIRONMENT_VARIABLE])
    data_home = os.environ.get("XDG_DATA_HOME") or str(Path.home() / ".local" / "share")
    return Path(data_home) / "rotcal" / "calibrations.sqlite"


_INSERT = (f"INSERT INTO {_TABLE} (program, saved_at, run_dir, calibration, provenance) "
           "VALUES (?, ?, ?, ?, ?)")


class SqliteStore:
    def __init__(self, path: Path) -> None:
        self.path = path

    # -- opening -----------------------------------------------------------------------

    def _check_place(self) -> None:
        """A folder where the file should be is a mistake to name, not a missing store."""
        if self.path.is_dir():
            raise StoreError(f"{self.path} is a folder, not a calibration store file: point "
                             f"--store / {ENVIRONMENT_VARIABLE} at a file, e.g. "
                             f"{self.path / 'calibrations.sqlite'}")

    def _connect(self, *, write: bool) -> tuple[sqlite3.Connection, bool]:
        """An open connection, and whether the store holds the calibrations table yet.
        Reading opens the file read-only: it must exist, and nothing is written to it."""
        self._check_place()
        if not write and not self.path.is_file():
            raise StoreError(f"no calibration store at {self.path}: run a calibration first, "
                             f"or point --store / {ENVIRONMENT_VARIABLE} at the store")
        try:
            if write:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            mode = "rwc" if write else "ro"
            connection = sqlite3.connect(f"{self.path.absolute().as_uri()}?mode={mode}",
                                         uri=True, timeout=30.0, isolation_level=None)
        except (sqlite3.Error, OSError) as exc:
            raise StoreError(f"the calibration store {self.path} cannot be used: {exc}") from None
        try:
            connection.execute("PRAGMA busy_timeout = 30000")
            return connection, self._has_table(connection)
        except sqlite3.Error as exc:
            connection.close()
            raise StoreError(f"the calibration store {self.path} cannot be used: {exc}") from None
        except StoreError:
            connection.close()
            raise

    def _has_table(self, connection: sqlite3.Connection) -> bool:
        """Whether the database holds a calibrations table with rotcal's columns; an empty
        database holds none, and anything else is not a calibration store."""
        tables = {name for (name,) in connection.execute(
            "SELECT name FROM sqlite_master WHERE type = 'table'")}
        if _TABLE not in tables:
            others = sorted(tables - {"sqlite_sequence"})
            if others:
                raise StoreError(
                    f"{self.path} is an SQLite database but not a calibration store (it holds "
                    f"the tables {', '.join(others)}, no '{_TABLE}'): point --store / "
                    f"{ENVIRONMENT_VARIABLE} at a calibration store or a new file")
            return False
        columns = {row[1] for row in connection.execute(f"PRAGMA table_info({_TABLE})")}
        missing = [c for c in _COLUMNS if c not in columns]
        if missing:
            raise StoreError(
                f"{self.path} is not a calibration store rotcal can read: its table "
                f"'{_TABLE}' lacks the columns {', '.join(missing)} (it has "
                f"{', '.join(sorted(columns))}); point --store / {ENVIRONMENT_VARIABLE} at a "
                "calibration store or a new file")
        return True

    # -- writing -----------------------------------------------------------------------

    def save(self, program: str, run_dir: str, calibration: Mapping[str, Any],
             provenance: Mapping[str, Any]) -> StoredCalibration:
        saved_at = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        connection, _ = self._connect(write=True)
        try:
            connection.execute("BEGIN IMMEDIATE")
            connection.execute(_SCHEMA)
            cursor = connection.execute(
                _INSERT,
                (program, saved_at, run_dir, json.dumps(calibration), json.dumps(provenance)))
            connection.execute("COMMIT")
            new_id = cursor.lastrowid
        except sqlite3.Error as exc:
            raise StoreError(f"cannot save into {self.path}: {exc}") from None
        finally:
            connection.close()
        assert new_id is not None
        return StoredCalibration(new_id, program, saved_at, run_dir, dict(calibration),
                                 dict(provenance))

    def check_writable(self) -> None:
        """Raise StoreError unless a save would land now, changing nothing: so that a run
        that will save a calibration finds a read-only, foreign or misplaced store before
        it moves anything, not after every measurement. An existing store takes a trial
        row that is rolled back; for a store yet to be made, its folder (or the nearest
        one that exists) takes a trial file that is removed."""
        self._check_place()
        if self.path.exists():
            self._trial_save()
        else:
            self._trial_file()

    def _trial_save(self) -> None:
        connection, _ = self._connect(write=True)
        try:
            connection.execute("BEGIN IMMEDIATE")
            connection.execute(_SCHEMA)
            connection.execute(_INSERT, ("", "", "", "{}", "{}"))
            connection.execute("ROLLBACK")
        except sqlite3.Error as exc:
            raise StoreError(self._not_writable(str(exc))) from None
        finally:
            connection.close()

    def _trial_file(self) -> None:
        folder = self.path.parent
        while not folder.exists() and folder != folder.parent:
            folder = folder.parent
        if not folder.is_dir():
            raise StoreError(self._not_writable(f"{folder} is a file, not a folder"))
        try:
            with tempfile.NamedTemporaryFile(dir=folder, prefix=".rotcal-store-check-"):
                pass
        except OSError as exc:
            raise StoreError(self._not_writable(f"cannot create a file in {folder}: "
                                                f"{exc.strerror}")) from None

    def _not_writable(self, reason: str) -> str:
        return (f"the calibration store {self.path} cannot be written ({reason}): the run's "
                f"calibration could not be saved; make it writable, or point --store / "
                f"{ENVIRONMENT_VARIABLE} elsewhere")

    # -- reading -----------------------------------------------------------------------

    def _query(self, where: str, args: tuple[Any, ...]) -> list[StoredCalibration]:
        connection, has_table = self._connect(write=False)
        try:
            if not has_table:
                return []  # an empty file: a store with nothing saved yet
            rows = connection.execute(f"{_SELECT} {where}", args).fetchall()
        except sqlite3.Error as exc:
            raise StoreError(f"the calibration store {self.path} is damaged: {exc}") from None
        finally:
            connection.close()
        return [self._stored(row) for row in rows]

    def _stored(self, row: tuple[Any, ...]) -> StoredCalibration:
        """One row, checked: a number, three strings and two JSON objects."""
        number, program, saved_at, run_dir, calibration, provenance = row
        if not isinstance(number, int) or not all(
                isinstance(v, str) for v in (program, saved_at, run_dir)):
            raise StoreError(f"the calibration store {self.path} is damaged: the row with id "
                             f"{number!r} has a program, time or run folder that is not text")
        return StoredCalibration(number, program, saved_at, run_dir,
                                 self._json_object(number, "calibration", calibration),
                                 self._json_object(number, "provenance", provenance))

    def _json_object(self, number: int, column: str, text: Any) -> dict[str, Any]:
        try:
            value = json.loads(text) if isinstance(text, str | bytes) else None
        except (ValueError, RecursionError):
            value = None
        if not isinstance(value, dict):
            raise StoreError(f"the calibration store {self.path} is damaged: the {column} of "
                             f"calibration number {number} is not a JSON object")
        return value

    def latest(self, program: str | None = None) -> StoredCalibration:
        if program is None:
            rows = self._query("ORDER BY id DESC LIMIT 1", ())
        else:
            rows = self._query("WHERE program = ? ORDER BY id DESC LIMIT 1", (program,))
        if not rows:
            which = "" if program is None else f" from program '{program}'"
            raise StoreError(f"the store {self.path} holds no calibration{which} yet")
        return rows[0]

    def has(self, program: str | None = None) -> bool:
        self._check_place()
        if not self.path.exists():
            return False
        if program is None:
            return bool(self._query("LIMIT 1", ()))
        return bool(self._query("WHERE program = ? LIMIT 1", (program,)))

    def get(self, calibration_id: int) -> StoredCalibration:
        rows = self._query("WHERE id = ?", (calibration_id,))
        if not rows:
            raise StoreError(f"the store {self.path} holds no calibration number "
                             f"{calibration_id}")
        return rows[0]

    def history(self) -> list[StoredCalibration]:
        return self._query("ORDER BY id", ())
