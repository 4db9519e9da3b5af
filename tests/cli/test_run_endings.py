"""Every way a run can end (issue 17): signals at any moment, the record before the store.

A real `python -m rotcal run` on the virtual machine is signalled while it moves, captures,
writes its record or its report. Whatever the moment, the process exits 0, 3 or 4; its
result.json is whole; its journal parses line by line; the store holds its calibration only
when result.json says completed; and a run that moved and did not complete stopped the
machine.
"""

from __future__ import annotations

import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

PROGRAM = """\
program "ending"
repeat 60 as i
    rotate table to i * 5 deg
    move X to 190 mm + i * 0.1 mm, Y to 280 mm, Z to 5 mm
    capture
end
x = reading X
report x
save calibration origin (x, x, x), direction (0, 0, 1)
"""
SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


def _start(folder: Path) -> tuple[subprocess.Popen[str], Path, Path]:
    folder.mkdir(parents=True, exist_ok=True)
    program = folder / "ending.mprog"
    program.write_text(PROGRAM, encoding="utf-8")
    out, store = folder / "out", folder / "store.sqlite"
    process = subprocess.Popen(
        [sys.executable, "-m", "rotcal", "run", str(program), "--scene", "example",
         "--decimation", "8", "--out", str(out), "--store", str(store), "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    return process, out, store


def _wait_for_event(journal: Path, event: str, process: subprocess.Popen[str]) -> None:
    """Until the run has journaled `event` (the run is under way), or the process ended."""
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and process.poll() is None:
        if journal.exists() and f'"event": "{event}"' in journal.read_text("utf-8"):
            return
        time.sleep(0.005)


def _stored(store: Path) -> int:
    if not store.exists():
        return 0
    with sqlite3.connect(store) as connection:
        try:
            (count,) = connection.execute("SELECT COUNT(*) FROM calibrations").fetchone()
        except sqlite3.OperationalError:  # no table: nothing was ever saved
            return 0
    return int(count)


def _invariants(code: int, out: Path, store: Path) -> tuple[dict[str, Any], list[Any]]:
    assert code in (0, 3, 4), code
    result: dict[str, Any] = json.loads((out / "result.json").read_text("utf-8"))
    journal = [json.loads(line) for line in
               (out / "journal.jsonl").read_text("utf-8").splitlines()]
    completed = result["status"] == "completed"
    assert (_stored(store) == 1) == completed, (result["status"], _stored(store))
    moved = any(e["event"] in ("move", "rotate") for e in journal)
    if moved and not completed:
        assert any(e["event"] == "machine_stop" for e in journal)
    return result, journal


@pytest.mark.parametrize("signum", SIGNALS, ids=lambda s: signal.Signals(s).name)
def test_a_signal_mid_run_stops_the_machine_and_keeps_the_record(
        tmp_path: Path, signum: int) -> None:
    """Issue 17 item 1: SIGTERM and SIGHUP once killed a run with no record, no report and
    no stop; now every one of the three ends the run as SIGINT did, and a second signal
    during the shutdown changes nothing of it."""
    process, out, store = _start(tmp_path)
    _wait_for_event(out / "journal.jsonl", "capture", process)
    process.send_signal(signum)
    time.sleep(0.01)
    process.send_signal(signal.SIGINT)  # a second, impatient one during the shutdown
    _, stderr = process.communicate(timeout=60)
    result, _ = _invariants(process.returncode, out, store)
    name = signal.Signals(signum).name
    assert process.returncode == 3 and result["status"] == "aborted"
    assert result["error"].get("signal") == name, (result["error"], stderr)
    assert f"interrupted by {name}" in result["error"]["message"]
    assert result["error"]["line"] in (3, 4, 5)  # a line of the loop, where it stood
    assert (out / "report.html").exists()
    assert "Traceback" not in stderr


@settings(max_examples=6, deadline=None)
@given(signum=st.sampled_from(SIGNALS), delay_s=st.floats(0.0, 2.0))
def test_a_signal_at_any_moment_leaves_a_true_record(tmp_path_factory: pytest.TempPathFactory,
                                                     signum: int, delay_s: float) -> None:
    """From the run's first journal line on, through its record, its commit and its
    report, a signal never leaves a half-written record or a calibration without its run."""
    folder = tmp_path_factory.mktemp("signal")
    process, out, store = _start(folder)
    _wait_for_event(out / "journal.jsonl", "start", process)
    time.sleep(delay_s)
    if process.poll() is None:
        process.send_signal(signum)
    _, stderr = process.communicate(timeout=60)
    _invariants(process.returncode, out, store)
    assert "Traceback" not in stderr


def _catches_sigterm(pid: int) -> bool:
    """Whether the process has its handlers in place (Linux: SigCgt in /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    caught = next(line.split()[1] for line in status.splitlines() if line.startswith("SigCgt"))
    return bool(int(caught, 16) >> (signal.SIGTERM - 1) & 1)


def test_an_interrupt_at_start_up_is_a_message_not_a_traceback(tmp_path: Path) -> None:
    """Issue 17 item 4: SIGINT in the first second of start-up (imports, the checker, the
    machine's build) printed a traceback. From the moment rotcal's handlers are in place —
    its first lines, before any heavy import — it is a message and exit 130."""
    for delay_s in (0.0, 0.3):
        process, _, _ = _start(tmp_path / f"at-{delay_s}")
        while process.poll() is None and not _catches_sigterm(process.pid):
            time.sleep(0.001)
        time.sleep(delay_s)
        process.send_signal(signal.SIGINT)
        _, stderr = process.communicate(timeout=60)
        assert "Traceback" not in stderr, stderr
        assert process.returncode in (0, 3, 130), (process.returncode, stderr)


def _run_in_process(folder: Path) -> tuple[int, Path, Path]:
    from rotcal.cli import main

    folder.mkdir(parents=True, exist_ok=True)
    program = folder / "ending.mprog"
    program.write_text(PROGRAM, encoding="utf-8")
    out, store = folder / "out", folder / "store.sqlite"
    code = main(["run", str(program), "--scene", "example", "--decimation", "8", "--out",
                 str(out), "--store", str(store), "--quiet"])
    return code, out, store


def test_a_full_disk_at_result_json_saves_no_calibration(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 17 item 2: with the disk full at result.json the run exited 70 with no record,
    yet its calibration was saved. Now the record comes first: it fails, the run is aborted
    (its record written on the next try), and nothing reaches the store."""
    import errno

    from rotcal import record

    real = record.write_json_atomic
    failed: list[Path] = []

    def full_once(path: Path, data: Any) -> None:
        if not failed:
            failed.append(path)
            raise OSError(errno.ENOSPC, "No space left on device")
        real(path, data)

    monkeypatch.setattr(record, "write_json_atomic", full_once)
    code, out, store = _run_in_process(tmp_path)
    result, _ = _invariants(code, out, store)
    assert failed == [out / "result.json"]
    assert code == 3 and result["status"] == "aborted"
    assert "No space left on device" in result["error"]["message"]


def test_an_interrupt_just_after_the_commit_leaves_a_completed_run(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 17 item 2: an interrupt just after the commit gave an "aborted" run whose
    calibration was in the store. The record says completed before the commit, and a signal
    during the commit is only noted."""
    import os

    from rotcal.store import SqliteStore

    real = SqliteStore.save

    def save_then_interrupt(self: SqliteStore, *args: Any, **kwargs: Any) -> Any:
        saved = real(self, *args, **kwargs)
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)  # the handler runs here, in the main thread
        return saved

    monkeypatch.setattr(SqliteStore, "save", save_then_interrupt)
    code, out, store = _run_in_process(tmp_path)
    result, journal = _invariants(code, out, store)
    assert code == 0 and result["status"] == "completed"
    assert result["calibration"]["store"]["id"] == 1
    assert [e["event"] for e in journal][-1] == "calibration_committed"
    with sqlite3.connect(store) as connection:
        (provenance,) = connection.execute("SELECT provenance FROM calibrations").fetchone()
    assert json.loads(provenance)["run_record"] == str(out / "result.json")


def test_an_interrupt_while_the_report_is_written_keeps_the_runs_own_exit(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Issue 17 item 2: SIGINT while the report was written gave exit 130 "interrupted" for
    a run that had completed and saved."""
    import os

    from rotcal import report
    from rotcal.cli import run as run_command

    real = report.write_report

    def interrupted_report(out: Path, frames: Any = None) -> Any:
        os.kill(os.getpid(), signal.SIGINT)
        time.sleep(0.05)
        return real(out, frames)

    monkeypatch.setattr(run_command, "write_report", interrupted_report)
    code, out, store = _run_in_process(tmp_path)
    result, _ = _invariants(code, out, store)
    assert code == 0 and result["status"] == "completed"
    assert (out / "report.html").exists()
