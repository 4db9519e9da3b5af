"""The trials' SQLite file, `DIR/trials.sqlite`: each finished trial written at once.

`trials` holds one row per seed (the primary key: a trial is stored once); `finished` logs
every result as it arrives, so a test, or a user, can see that no trial ran twice. The
`simulation` row holds the job's identity: a rerun of the same command resumes from the
stored trials, and a different program, scene or setting in the same folder is refused
rather than mixed in.
"""

from __future__ import annotations

import hashlib
import json
import sqlite3
import time
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from rotcal.simulate.trials import TrialResult

_SCHEMA = """
CREATE TABLE IF NOT EXISTS simulation (id INTEGER PRIMARY KEY CHECK (id = 1),
    identity_sha256 TEXT NOT NULL, identity TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS trials (seed INTEGER PRIMARY KEY, ok INTEGER NOT NULL,
    exit_code INTEGER NOT NULL, error TEXT, result TEXT NOT NULL, finished_at TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS finished (n INTEGER PRIMARY KEY AUTOINCREMENT,
    seed INTEGER NOT NULL, at TEXT NOT NULL);
"""


class TrialStoreError(Exception):
    """The trials file cannot be used for this simulation; the message says why."""


class TrialStore:
    """Trials by seed, in one SQLite file; every write committed before it returns."""

    def __init__(self, path: Path, identity: Mapping[str, Any]) -> None:
        self.path = path
        try:
            self._db = sqlite3.connect(path)
            self._db.executescript(_SCHEMA)
            self._claim(identity)
        except sqlite3.Error as exc:
            raise TrialStoreError(f"{path}: {exc}") from None

    def _claim(self, identity: Mapping[str, Any]) -> None:
        text = json.dumps(identity, sort_keys=True)
        digest = hashlib.sha256(text.encode("utf-8")).hexdigest()
        row = self._db.execute("SELECT identity_sha256 FROM simulation").fetchone()
        if row is None:
            with self._db:
                self._db.execute("INSERT INTO simulation VALUES (1, ?, ?)", (digest, text))
        elif row[0] != digest:
            raise TrialStoreError(
                f"{self.path} holds trials of another simulation (a different program, "
                "scene, --set or --decimation); give a new --out folder")

    def add(self, result: TrialResult) -> None:
        """Store one trial, committed at once."""
        at = time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())
        with self._db:
            self._db.execute("INSERT INTO finished (seed, at) VALUES (?, ?)", (result.seed, at))
            self._db.execute("INSERT INTO trials VALUES (?, ?, ?, ?, ?, ?)",
                             (result.seed, int(result.ok), result.exit_code, result.error,
                              json.dumps(result.to_json()), at))

    def done_seeds(self) -> set[int]:
        return {int(r[0]) for r in self._db.execute("SELECT seed FROM trials")}

    def results(self, seeds: Iterable[int] | None = None) -> list[TrialResult]:
        """The stored trials (those of `seeds` only, if given), by seed."""
        wanted = None if seeds is None else set(seeds)
        rows = self._db.execute("SELECT seed, result FROM trials ORDER BY seed")
        return [TrialResult.from_json(json.loads(text)) for seed, text in rows
                if wanted is None or seed in wanted]

    def finished_count(self) -> int:
        """How many results ever arrived (one per trial when none ran twice)."""
        return int(self._db.execute("SELECT COUNT(*) FROM finished").fetchone()[0])

    def close(self) -> None:
        self._db.close()
