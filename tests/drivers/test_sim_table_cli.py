"""`rotcal sim table`: the served virtual table as a process, driven over loopback."""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import threading
from pathlib import Path

from rotcal.drivers.modbus_table import ModbusTable

from .test_modbus_table import fast_settings, on_a_count

MACHINES = Path(__file__).resolve().parents[2] / "programs" / "machines"
PROCESS_TIMEOUT_S = 120.0  # a guard against a hang only: start-up under load can take long


def rotcal(*args: str, sigint_ignored: bool = False) -> subprocess.Popen[str]:
    """`rotcal ARGS` as a child; with `sigint_ignored`, started as a shell starts a
    background job (SIGINT ignored, which Python then leaves so)."""
    def ignore_sigint() -> None:
        signal.signal(signal.SIGINT, signal.SIG_IGN)

    return subprocess.Popen(
        [sys.executable, "-m", "rotcal", *args],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        preexec_fn=ignore_sigint if sigint_ignored else None,
    )


def test_the_served_table_is_driven_over_modbus_and_stops_on_interrupt() -> None:
    """Even started in the background: Ctrl-C (SIGINT) still stops it."""
    process = rotcal("sim", "table", "--port", "0", "--time-scale", "0.01",
                     "--machine", str(MACHINES / "hybrid_modbus.toml"), sigint_ignored=True)
    watchdog = threading.Timer(PROCESS_TIMEOUT_S, process.kill)  # never hang the suite
    watchdog.start()
    try:
        assert process.stdout is not None
        line = process.stdout.readline()
        found = re.search(r"serving the virtual rotary table on 127\.0\.0\.1:(\d+)", line)
        assert found, line + (process.stderr.read() if process.stderr else "")
        with ModbusTable(fast_settings(int(found.group(1)))) as driver:
            driver.rotate_to(45.0)
            assert driver.read_angle() == on_a_count(45.0)
        process.send_signal(signal.SIGINT)
        # communicate, not wait: it drains the pipes, which a chatty child could fill
        _, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
        assert process.returncode == 0, err[-2000:]
    finally:
        watchdog.cancel()
        if process.poll() is None:
            process.kill()
            process.wait()


def test_a_bad_scene_is_one_line_on_stderr_and_exit_1(tmp_path: Path) -> None:
    process = rotcal("sim", "table", "--port", "0", "--scene", str(tmp_path / "missing.toml"))
    out, err = process.communicate(timeout=PROCESS_TIMEOUT_S)
    assert process.returncode == 1
    assert out == ""
    assert err.startswith("rotcal sim table: error: ")
    assert "missing.toml" in err
    assert "Traceback" not in err
    assert err.count("\n") == 1
