"""The beyond-the-paper programs run unchanged on their default scenes (decimated sensor)
and recover the virtual machine's truth within what the benchmark shows."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from rotcal.cli import main
from rotcal.drivers.virtual.machine import VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import load_scene

PROGRAMS = Path(__file__).resolve().parents[2] / "programs"
DECIMATION = 4
# the nominal pixel size and the sensor, 4× decimated
DECIMATED = ["--set", "k=4.6um/px"]
SENSOR = ["--set", "width=512px", "--set", "height=384px"]


def _run(tmp: Path, stem: str, *extra: str) -> dict[str, Any]:
    out = tmp / stem
    code = main(["run", str(PROGRAMS / f"{stem}.mprog"), "--decimation", str(DECIMATION),
                 "--out", str(out), "--quiet", "--store", str(tmp / "cal.sqlite"), *extra])
    result: dict[str, Any] = json.loads((out / "result.json").read_text("utf-8"))
    assert code == 0, result.get("error")
    return result


def _truth(stem: str) -> Any:
    scene = load_scene(PROGRAMS / "scenes" / f"{stem}.toml")
    return reveal_truth(VirtualMachine(scene, decimation=DECIMATION))


def test_calibrate_pixel_size_finds_k_and_the_roll(tmp_path: Path) -> None:
    result = _run(tmp_path, "calibrate_pixel_size", *DECIMATED)
    truth = _truth("calibrate_pixel_size")
    saved = result["calibration"]
    k = saved["pixel_size"]["value"]
    assert saved["pixel_size"]["unit"] == "mm/px"
    # the nominal k is 0.085 % off; the measurement lands within 0.03 % (the scales'
    # periodic error and repeatability, see bench_multiangle)
    assert abs(truth.pixel_mm / 0.0046 - 1) > 5e-4
    assert abs(k / truth.pixel_mm - 1) < 3e-4
    assert abs(saved["roll_deg"]["value"] - math.degrees(truth.roll_rad)) < 0.008


def test_calibrate_axis_multiangle_finds_the_axis(tmp_path: Path) -> None:
    result = _run(tmp_path, "calibrate_axis_multiangle", *DECIMATED, *SENSOR,
                  "--set", "angles=8")
    truth = _truth("calibrate_axis_multiangle")
    saved = result["calibration"]
    error_um = (np.array(saved["origin_mm"]) - truth.world.axis.origin_mm) * 1e3
    assert abs(error_um[1]) < 3  # Y0 from silhouettes
    assert abs(error_um[2]) < 5  # Z0 from the pin's top, seen at its front
    assert abs(error_um[0]) < 5  # X0 from focus on the front, less the band's mean depth
    direction = np.array(saved["direction"])
    # both tilt components (X from focus at two heights), each ≈ 20″
    assert np.all(np.abs(direction[:2] - truth.world.axis.direction[:2]) < 1e-4)
    assert result["values"]["max_residual_um"]["value"] < 10
