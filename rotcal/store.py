"""The calibration store: every saved calibration kept, never overwritten.

The default store is one SQLite file (the standard library's `sqlite3`), behind the small
`CalibrationStore` protocol so that a server database could serve later. Where it lives:
`--store PATH`, else the environment variable `ROTCAL_STORE`, else
`$XDG_DATA_HOME/rotcal/calibrations.sqlite` (`~/.local/share/rotcal/calibrations.sqlite`).
Each save is one transaction; concurrent savers wait for each other (busy timeout), so two
runs saving at once both land.
"""

from __future__ import annotations

import json
import os
import sqlite3
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

ENVIRONMENT_VARIABLE = "ROTCAL_STORE"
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


class SqliteStore:
    def __init__(self, path: Path) -> None:
        self.path = path

    def _connect(self, create: bool) -> sqlite3.Connection:
        if not create and not self.path.is_file():
            raise StoreError(f"no calibration store at {self.path}: run a calibration first, "
                             f"or point --store / {ENVIRONMENT_VARIABLE} at the store")
        try:
            if create:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            connection = sqlite3.connect(self.path, timeout=30.0, isolation_level=None)
            connection.execute("PRAGMA busy_timeout = 30000")
            connection.execute(_SCHEMA)
        except (sqlite3.Error, OSError) as exc:
            raise StoreError(f"the calibration store {self.path} cannot be used: {exc}") from None
        return connection

    def save(self, program: str, run_dir: str, calibration: Mapping[str, Any],
             provenance: Mapping[str, Any]) -> StoredCalibration:
        saved_at = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        connection = self._connect(create=True)
        try:
            connection.execute("BEGIN IMMEDIATE")
            cursor = connection.execute(
                "INSERT INTO calibrations (program, saved_at, run_dir, calibration, provenance)"
                " VALUES (?, ?, ?, ?, ?)",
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

    def _query(self, sql: str, args: tuple[Any, ...]) -> list[StoredCalibration]:
        connection = self._connect(create=False)
        try:
            rows = connection.execute(sql, args).fetchall()
            return [StoredCalibration(r[0], r[1], r[2], r[3], json.loads(r[4]), json.loads(r[5]))
                    for r in rows]
        except (sqlite3.Error, json.JSONDecodeError) as exc:
            raise StoreError(f"the calibration store {self.path} is damaged: {exc}") from None
        finally:
            connection.close()

    def latest(self, program: str | None = None) -> StoredCalibration:
        if program is None:
            rows = self._query("SELECT * FROM calibrations ORDER BY id DESC LIMIT 1", ())
        else:
            rows = self._query("SELECT * FROM calibrations WHERE program = ? ORDER BY id DESC "
                               "LIMIT 1", (program,))
        if not rows:
            which = "" if program is None else f" from program '{program}'"
            raise StoreError(f"the store {self.path} holds no calibration{which} yet")
        return rows[0]

    def has(self, program: str | None = None) -> bool:
        if not self.path.is_file():
            return False
        if program is None:
            return bool(self._query("SELECT * FROM calibrations LIMIT 1", ()))
        return bool(self._query("SELECT * FROM calibrations WHERE program = ? LIMIT 1",
                                (program,)))

    def get(self, calibration_id: int) -> StoredCalibration:
        rows = self._query("SELECT * FROM calibrations WHERE id = ?", (calibration_id,))
        if not rows:
            raise StoreError(f"the store {self.path} holds no calibration number "
                             f"{calibration_id}")
        return rows[0]

    def history(self) -> list[StoredCalibration]:
        return self._query("SELECT * FROM calibrations ORDER BY id", ())
