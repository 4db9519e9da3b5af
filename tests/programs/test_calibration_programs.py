"""The beyond-the-paper programs run unchanged on their default scenes (decimated sensor)
and recover the virtual machine's truth within what the benchmark shows."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotcal.cli import main
from rotcal.drivers.virtual.machine import VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import load_scene
from tests.programs.scene_draw import (
    BACKLIT,
    GUESS_MM,
    ORIGIN_SPREAD_MM,
    PIN_PLACE_MM,
    draw_direction,
    hypothesis_uniform,
    pin_toml,
    scene_toml,
)

PROGRAMS = Path(__file__).resolve().parents[2] / "programs"
DECIMATION = 4
FINE = 2  # the multi-angle test's decimation: 2.3 µm pixels, captures about 4× dearer
# the sensor, 4× decimated (the programs take k from the camera)
SENSOR = ["--set", "width=512px", "--set", "height=384px"]


def _run(tmp: Path, stem: str, *extra: str, decimation: int = DECIMATION) -> dict[str, Any]:
    out = tmp / stem
    code = main(["run", str(PROGRAMS / f"{stem}.mprog"), "--decimation", str(decimation),
                 "--out", str(out), "--quiet", "--store", str(tmp / "cal.sqlite"), *extra])
    result: dict[str, Any] = json.loads((out / "result.json").read_text("utf-8"))
    assert code == 0, result.get("error")
    return result


def _truth(stem: str) -> Any:
    scene = load_scene(PROGRAMS / "scenes" / f"{stem}.toml")
    return reveal_truth(VirtualMachine(scene, decimation=DECIMATION))


def test_calibrate_pixel_size_finds_k_and_the_roll(tmp_path: Path) -> None:
    result = _run(tmp_path, "calibrate_pixel_size")
    truth = _truth("calibrate_pixel_size")
    saved = result["calibration"]
    k = saved["pixel_size"]["value"]
    assert saved["pixel_size"]["unit"] == "mm/px"
    # the nominal k is 0.085 % off; the measurement lands within 0.03 % (the scales'
    # periodic error and repeatability, see bench_multiangle)
    assert abs(truth.pixel_mm / 0.0046 - 1) > 5e-4
    assert abs(k / truth.pixel_mm - 1) < 3e-4
    assert saved["k_ratio"]["value"] == pytest.approx(k / 0.0046, rel=1e-12)
    assert abs(saved["roll_deg"]["value"] - math.degrees(truth.roll_rad)) < 0.008


def test_programs_measure_with_the_stored_pixel_size(tmp_path: Path) -> None:
    """lib/pixel.mprog: the camera's nominal k until a pixel-size calibration is stored,
    then the nominal times its ratio; at full resolution too, though it was measured 4×
    decimated (the ratio belongs to the camera, not to the binning)."""
    program = tmp_path / "uses_k.mprog"
    program.write_text('program "uses_k"\ninclude "rotcal:lib/pixel.mprog"\nk = pixel_size()\n'
                       "report k\n", encoding="utf-8")
    scene = PROGRAMS / "scenes" / "calibrate_pixel_size.toml"

    def k_used(name: str) -> float:
        out = tmp_path / name
        assert main(["run", str(program), "--scene", str(scene), "--out", str(out), "--quiet",
                     "--store", str(tmp_path / "cal.sqlite")]) == 0
        value: float = json.loads((out / "result.json").read_text("utf-8"))["values"]["k"][
            "value"]
        return value

    assert k_used("before") == pytest.approx(0.00115, rel=1e-12)   # nominal, nothing stored
    ratio = _run(tmp_path, "calibrate_pixel_size")["calibration"]["k_ratio"]["value"]
    after = k_used("after")
    assert after == pytest.approx(0.00115 * ratio, rel=1e-12)
    assert abs(after / _truth("calibrate_pixel_size").pixel_mm * 4 - 1) < 3e-4


def test_calibrate_axis_multiangle_finds_the_axis(tmp_path: Path) -> None:
    result = _run(tmp_path, "calibrate_axis_multiangle", *SENSOR)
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


def test_the_iso_10360_3_test_runs_on_the_multiangle_calibration(tmp_path: Path) -> None:
    """The two programs on their default scenes (one true axis, tilted 0.02°), in sequence
    through one store: the pins' centres, taken into the table frame, hardly move. At 4×
    decimation (4.6 µm pixels) a centre scatters by about 2 µm, so the ranges stay under
    10 µm here, not under the program's 5 µm limit (met at full resolution, bench/); before
    FT was taken as an arc at a fixed radius, radial scatter alone made it 15 µm here."""
    _run(tmp_path, "calibrate_axis_multiangle", *SENSOR)
    out = tmp_path / "iso"
    code = main(["run", str(PROGRAMS / "verify_axis_iso10360_3.mprog"), "--decimation",
                 str(DECIMATION), "--out", str(out), "--quiet", "--store",
                 str(tmp_path / "cal.sqlite"), *SENSOR])
    result = json.loads((out / "result.json").read_text("utf-8"))
    assert code in (0, 4), result.get("error")   # completed; a range may pass 5 µm here
    values = result["values"]
    for name in ("FR_um", "FT_um", "FA_um"):
        assert values[name]["unit"] == "µm"
        assert 0 < values[name]["value"] < 10
    used = result["provenance"]["calibrations_used"]
    assert {u["program"] for u in used} == {"calibrate_axis_multiangle"}


@st.composite
def tilted_pin_scenes(draw: st.DrawFn) -> str:
    """A scene of the multi-angle program's pin: the true origin within ±2 mm of `guess`,
    the axis tilted by up to 0.05° in any azimuth, the pin within ±0.5 mm of where the
    program expects it, and a seed (scales, repeatability, pixel size, roll, noise)."""
    uniform = hypothesis_uniform(draw)
    origin = [g + uniform(-ORIGIN_SPREAD_MM, ORIGIN_SPREAD_MM) for g in GUESS_MM]
    direction = draw_direction(uniform, 0.05)
    place = (PIN_PLACE_MM[0] + uniform(-0.5, 0.5), PIN_PLACE_MM[1] + uniform(-0.5, 0.5))
    seed = draw(st.integers(0, 2**31 - 1))
    return scene_toml(seed, origin, direction, BACKLIT, pin_toml(place))


@settings(max_examples=2)
@given(scene=tilted_pin_scenes())
def test_the_multiangle_calibration_recovers_origin_and_tilt(
        scene: str, tmp_path_factory: pytest.TempPathFactory) -> None:
    """On a 2× decimated sensor (1024 × 768 px): within 3 µm on each origin component and
    20″ on the direction (bench/ has the full-resolution figures)."""
    tmp = tmp_path_factory.mktemp("multi")
    scene_path = tmp / "scene.toml"
    scene_path.write_text(scene, encoding="utf-8")
    result = _run(tmp, "calibrate_axis_multiangle", "--set", "width=1024px", "--set",
                  "height=768px", "--scene", str(scene_path),
                  decimation=FINE)
    truth = reveal_truth(VirtualMachine(load_scene(scene_path), decimation=FINE))
    saved = result["calibration"]
    error_um = (np.array(saved["origin_mm"]) - truth.world.axis.origin_mm) * 1e3
    assert np.all(np.abs(error_um) < 3), error_um
    cos_error = float(np.array(saved["direction"]) @ truth.world.axis.direction)
    tilt_error_arcsec = math.degrees(math.acos(min(1.0, cos_error))) * 3600
    assert tilt_error_arcsec < 20, tilt_error_arcsec
