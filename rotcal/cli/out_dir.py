"""The run record's folder (`rotcal run --out`), made ready before anything moves.

A record must be the run's own: a folder that already holds files (an earlier run's images,
say) is refused unless `--overwrite`, which empties it first. The folder is created and a
probe file written and removed, so a path that cannot take a record (a file, a path under a
file, a folder without write permission) is a plain message before the machine is built.
"""

from __future__ import annotations

import contextlib
import os
import shutil
from collections.abc import Sequence
from pathlib import Path

from rotcal.cli.common import UsageError

PROBE_NAME = ".rotcal-write-probe"


def prepare_out(out: Path, *, overwrite: bool, keep: Sequence[Path] = ()) -> bool:
    """Make `out` a new or empty folder this process can write in. With `overwrite`, an
    existing folder is emptied first, unless it holds one of `keep` (the program, the
    store, the current folder). Returns whether the folder was created here.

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
    """Remove what is inside `out` (never `out` itself, never through a link inside it)."""
    inside = out.resolve()
    for path in keep:
        if path.resolve().is_relative_to(inside):
            raise UsageError(f"--overwrite would empty {out}, which holds {path}; give another "
                             "folder")
    try:
        for entry in out.iterdir():
            if entry.is_dir() and not entry.is_symlink():
                shutil.rmtree(entry)
            else:
                entry.unlink()
    except OSError as exc:
        raise UsageError(f"--overwrite cannot empty {out}: {_reason(exc)}") from None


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
