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
