"""The run record's folder (`rotcal run --out`), made ready before anything moves.

A record must be the run's own: a folder that already holds files (an earlier run's images,
say) is refused unless `--overwrite`, which empties it first, and only when all it holds is
an earlier run's record: anything else (an included program, a scene, notes) is refused,
never deleted. The folder is created and a probe file written and removed, so a path that
cannot take a record (a file, a path under a file, a folder without write permission) is a
plain message before the machine is built.
"""

from __future__ import annotations

import contextlib
import fnmatch
import os
import shutil
from collections.abc import Sequence
from pathlib import Path

from rotcal.cli.common import UsageError

PROBE_NAME = ".rotcal-write-probe"
RECORD_FILES = ("result.json", "journal.jsonl", "report.html", PROBE_NAME)
# what an atomic write (result.json, report.html) cut short by a kill leaves behind
LEFTOVER_PATTERNS = (".result.json.*.tmp", ".report.html.*.tmp")
IMAGES = "images"


def prepare_out(out: Path, *, overwrite: bool, keep: Sequence[Path] = ()) -> bool:
    """Make `out` a new or empty folder this process can write in. With `overwrite`, an
    existing folder is emptied first, unless it holds one of `keep` (the program, the
    store, the current folder) or anything that is not part of an earlier run's record.
    Returns whether the folder was created here.

    Raises UsageError, naming the folder and what to do.
    """
    created = False
    if out.is_dir():
        if any(out.iterdir()):
            if not overwrite:
                raise UsageError(f"--out {out} is not empty (an earlier run's record?); a run "
                                 "record must be the run's own: give another folder, or "
                                 "--overwrite to empty this one first")
            _empty(out, keep)
    elif out.exists() or out.is_symlink():
        raise UsageError(f"--out {out} is {'a file' if out.is_file() else 'not a folder'}; "
                         "give a folder (new or empty)")
    else:
        _make(out)
        created = True
    _probe(out)
    return created


def _empty(out: Path, keep: Sequence[Path]) -> None:
    """Remove the earlier run's record inside `out` (never `out` itself); refuse, deleting
    nothing, when `out` holds anything else."""
    inside = out.resolve()
    for path in keep:
        if path.resolve().is_relative_to(inside):
            raise UsageError(f"--overwrite would empty {out}, which holds {path}; give another "
                             "folder")
    try:
        foreign = _first_foreign(out)
        if foreign is not None:
            raise UsageError(f"--overwrite empties only an earlier run's record, and {out} "
                             f"holds {foreign}, which is not part of one; choose another "
                             "folder")
        for entry in out.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    except OSError as exc:
        raise UsageError(f"--overwrite cannot empty {out}: {_reason(exc)}") from None


def _first_foreign(out: Path) -> Path | None:
    """The first entry of `out`, by name, that no run record has: a record is `result.json`,
    `journal.jsonl`, `report.html`, `images/` holding PNG files, and the leftovers of
    interrupted writes. Links are foreign: a run never makes one."""
    for entry in sorted(out.iterdir()):
        if entry.name == IMAGES and entry.is_dir() and not entry.is_symlink():
            image = next((p for p in sorted(entry.iterdir()) if not _is_image(p)), None)
            if image is not None:
                return image
        elif not _is_record_file(entry):
            return entry
    return None


def _is_record_file(entry: Path) -> bool:
    if entry.is_symlink() or not entry.is_file():
        return False
    return entry.name in RECORD_FILES or any(fnmatch.fnmatchcase(entry.name, pattern)
                                             for pattern in LEFTOVER_PATTERNS)


def _is_image(entry: Path) -> bool:
    return entry.suffix == ".png" and entry.is_file() and not entry.is_symlink()


def _make(out: Path) -> None:
    try:
        out.mkdir(parents=True)
    except (FileExistsError, NotADirectoryError):
        blocker = next((p for p in out.parents if p.exists() and not p.is_dir()), None)
        if blocker is None:
            raise UsageError(f"--out {out} cannot be made; give a folder (new or empty)") from None
        raise UsageError(f"--out {out} is under {blocker}, which is a file, not a folder; "
                         "give a folder (new or empty)") from None
    except OSError as exc:
        raise UsageError(f"--out {out} cannot be made: {_reason(exc)}; choose another folder") \
            from None


def _probe(out: Path) -> None:
    """Write and remove a small file: the folder takes a record."""
    probe = out / PROBE_NAME
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        try:
            os.write(fd, b"rotcal\n")
        finally:
            os.close(fd)
        probe.unlink()
    except OSError as exc:
        with contextlib.suppress(OSError):
            probe.unlink(missing_ok=True)  # a write that failed half way
        raise UsageError(f"cannot write in --out {out}: {_reason(exc)}; choose another "
                         "folder") from None


def _reason(exc: OSError) -> str:
    if isinstance(exc, PermissionError):
        return "permission denied"
    return (exc.strerror or str(exc)).lower()
