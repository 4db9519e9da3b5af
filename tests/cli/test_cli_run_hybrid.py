"""The shipped hybrid configuration (virtual CMM and camera, table over Modbus TCP) gives
the same axis as the all-virtual machine for the same scene and seed."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from rotcal.cli import main
from rotcal.drivers.sim_table import SimTableServer
from rotcal.drivers.virtual import VirtualMachine, load_scene

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "programs" / "calibrate_axis.mprog"
SCENE = ROOT / "programs" / "scenes" / "calibrate_axis.toml"


def _origin(out: Path) -> list[float]:
    result = json.loads((out / "result.json").read_text("utf-8"))
    assert result["status"] == "completed", result.get("error")
    origin: list[float] = result["calibration"]["origin_mm"]
    return origin


def test_hybrid_calibration_matches_the_virtual_one(tmp_path: Path) -> None:
    common = ["--decimation", "4", "--quiet", "--store", str(tmp_path / "cal.sqlite")]
    assert main(["run", str(PROGRAM), "--out", str(tmp_path / "virtual"), *common]) == 0
    served = VirtualMachine(load_scene(SCENE), decimation=4).table
    with SimTableServer(served, time_scale=0.0) as server:
        text = (ROOT / "programs" / "machines" / "hybrid_modbus.toml").read_text("utf-8")
        config = tmp_path / "hybrid.toml"
        config.write_text(re.sub(r"(?m)^port = \d+", f"port = {server.port}", text), "utf-8")
        code = main(["run", str(PROGRAM), "--machine", str(config), "--scene", str(SCENE),
                     "--out", str(tmp_path / "hybrid"), *common])
    assert code == 0
    virtual, hybrid = _origin(tmp_path / "virtual"), _origin(tmp_path / "hybrid")
    assert hybrid == pytest.approx(virtual, abs=1e-9)  # mm: the same to the nanometre


def test_sigterm_mid_move_leaves_the_served_table_stopped_short_of_its_target(
        tmp_path: Path) -> None:
    """Issue 17 item 1: on the Modbus table, a SIGTERM once left the table moving from 52° on
    to 180°. Now the run's one shutdown path sends the stop: the table halts where it is."""
    import signal
    import subprocess
    import sys
    import time

    program = tmp_path / "turn.mprog"
    program.write_text('program "turn"\nrotate table to 180 deg\ncapture\n', encoding="utf-8")
    served = VirtualMachine(load_scene(SCENE), decimation=8).table
    move_s = 0.5 * served.motion_time_s(180.0)  # at time_scale 0.5: about 3 s
    with SimTableServer(served, time_scale=0.5) as server:
        text = (ROOT / "programs" / "machines" / "hybrid_modbus.toml").read_text("utf-8")
        config = tmp_path / "hybrid.toml"
        config.write_text(re.sub(r"(?m)^port = \d+", f"port = {server.port}", text), "utf-8")
        out = tmp_path / "out"
        process = subprocess.Popen(
            [sys.executable, "-m", "rotcal", "run", str(program), "--machine", str(config),
             "--scene", str(SCENE), "--decimation", "8", "--out", str(out), "--quiet",
             "--store", str(tmp_path / "cal.sqlite")],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        journal = out / "journal.jsonl"
        while process.poll() is None and not (
                journal.exists() and '"event": "rotate"' in journal.read_text("utf-8")):
            time.sleep(0.005)
        turned_at = time.monotonic()
        time.sleep(0.2 * move_s)
        process.send_signal(signal.SIGTERM)
        _, stderr = process.communicate(timeout=60)
        time.sleep(max(0.0, turned_at + move_s + 0.5 - time.monotonic()))  # past its arrival
        angle_deg = served.read_angle()
    assert process.returncode == 3, stderr
    result = json.loads((out / "result.json").read_text("utf-8"))
    assert result["status"] == "aborted" and result["error"]["signal"] == "SIGTERM"
    assert 1.0 < angle_deg < 170.0  # stopped on the way, not at the target
