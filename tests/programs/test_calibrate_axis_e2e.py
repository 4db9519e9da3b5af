"""calibrate_axis.mprog end to end on the virtual machine (the verification after it:
test_verify_gauge_block.py).

Scenes are drawn inside issue 5's acceptance ranges (tests/programs/scene_draw.py), with the
VM's default noise, on a 4× decimated sensor (512 × 384 px, same field; the programs take
k from the camera, 4.6 µm/px).
The truth is the scene each test writes.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from tests.programs.scene_draw import (
    CALIBRATE,
    GUESS_MM,
    BlockScene,
    Run,
    calibrate,
    draw_block_scene,
    hypothesis_uniform,
)

DECIMATION = 4
ORIGIN_TOLERANCE_UM = 3.0
"""|error| bound on X0, Y0, Z0 at decimation 4. bench_calibration (full resolution, the 22
of 50 drawn scenes that calibrated) shows RMS 0.46 / 0.43 / 0.57 µm and max |error|
0.75 / 0.79 / 1.15 µm for X0 / Y0 / Z0; on the 4× decimated sensor exploratory runs gave
max 1.8 µm (Z0) over 18 scenes, so 3 µm: the 1.15 µm benchmark maximum plus what the
coarser pixels add, with margin."""

MAX_TILT_DEG = 0.05
EXAMPLES = 4


@st.composite
def block_scenes(draw: st.DrawFn, max_tilt_deg: float = 0.0) -> BlockScene:
    seed = draw(st.integers(0, 2**31 - 1))
    return draw_block_scene(hypothesis_uniform(draw), seed, max_tilt_deg)


def _calibrated(scene: BlockScene, work: Path) -> Run:
    run = calibrate(CALIBRATE, scene, work, DECIMATION)
    error = run.result.get("error") or {}
    assert run.exit_code == 0, (f"exit {run.exit_code}, line {error.get('line')}: "
                                f"{error.get('message')}; failed checks {run.failed_checks}; "
                                f"{scene}")
    return run


def _assert_close_um(measured_mm: float, expected_mm: float, what: str) -> None:
    error_um = 1000.0 * (measured_mm - expected_mm)
    assert abs(error_um) <= ORIGIN_TOLERANCE_UM, f"{what}: error {error_um:+.2f} µm"


@settings(max_examples=EXAMPLES)
@given(scene=block_scenes())
def test_calibration_recovers_the_origin(scene: BlockScene, tmp_path_factory: pytest.TempPathFactory
                                         ) -> None:
    run = _calibrated(scene, tmp_path_factory.mktemp("cal"))
    for name, measured, true in zip(("X0", "Y0", "Z0"), run.origin_mm, scene.origin_mm,
                                    strict=True):
        _assert_close_um(measured, true, name)
    assert run.origin_mm == (run.value("X0"), run.value("Y0"), run.value("Z0"))


@settings(max_examples=EXAMPLES)
@given(scene=block_scenes(max_tilt_deg=MAX_TILT_DEG))
def test_tilted_axis_gives_the_axis_where_it_was_measured(
    scene: BlockScene, tmp_path_factory: pytest.TempPathFactory
) -> None:
    """The program takes the direction as (0, 0, 1), so a tilt is not seen; what it finds:

    - X0, Y0: where the axis crosses the plane Z = guess.z + H/2, at which both faces and
      both side edges are measured (a half turn about the tilted axis maps that plane onto
      itself to first order). It differs from the table-top origin by (H/2 + guess.z − Z0)·
      tan(tilt): up to 19 µm at 0.05°, H = 40 mm.
    - Z0: the block's top face, where the camera saw its near edge at 180° (X = X2,
      Y = Y2 + W/2), less H: the table-top height under that point, Z0 + tan(tilt) times
      that point's horizontal offset from O_R along the tilt (up to 14 µm here).
    """
    run = _calibrated(scene, tmp_path_factory.mktemp("cal"))
    measured_at_z_mm = GUESS_MM[2] + scene.height_mm / 2
    axis_x_mm, axis_y_mm = scene.axis_at_height_mm(measured_at_z_mm)
    _assert_close_um(run.value("X0"), axis_x_mm, "X0 vs the axis at the measuring height")
    _assert_close_um(run.value("Y0"), axis_y_mm, "Y0 vs the axis at the measuring height")
    (ox, oy, oz), (dx, dy, dz) = scene.origin_mm, scene.direction
    seen_x_mm = run.value("X2")
    seen_y_mm = run.value("Y2") + scene.nominal_width_mm / 2
    table_under_mm = oz - (dx * (seen_x_mm - ox) + dy * (seen_y_mm - oy)) / dz
    top_mm = table_under_mm + scene.height_mm / dz
    _assert_close_um(run.value("Z0"), top_mm - scene.height_mm,
                     "Z0 vs the table top under the edge seen")


# Scenes at the corners of the acceptance ranges (origin ±2 mm, centre ±3 mm, W 30 mm) that
# the shipped program must also calibrate (issue 5: "whenever").
CORNERS = {
    "narrow block shifted to -Y": BlockScene(
        seed=11, origin_mm=(GUESS_MM[0], GUESS_MM[1] - 1.99, GUESS_MM[2]),
        direction=(0.0, 0.0, 1.0), thickness_mm=20.0, width_mm=30.0, height_mm=30.0,
        position_mm=(0.0, -2.99), yaw_deg=0.0),
    "front face 5 mm nearer the camera": BlockScene(
        seed=12, origin_mm=(GUESS_MM[0] - 1.99, GUESS_MM[1], GUESS_MM[2]),
        direction=(0.0, 0.0, 1.0), thickness_mm=20.0, width_mm=40.0, height_mm=30.0,
        position_mm=(-2.99, 0.0), yaw_deg=0.0),
    "front face 5 mm farther from the camera": BlockScene(
        seed=13, origin_mm=(GUESS_MM[0] + 1.99, GUESS_MM[1], GUESS_MM[2]),
        direction=(0.0, 0.0, 1.0), thickness_mm=20.0, width_mm=40.0, height_mm=30.0,
        position_mm=(2.99, 0.0), yaw_deg=0.0),
}


@pytest.mark.parametrize("name", sorted(CORNERS))
def test_calibration_at_the_corners_of_the_ranges(name: str, tmp_path: Path) -> None:
    scene = CORNERS[name]
    run = _calibrated(scene, tmp_path)
    for axis, measured, true in zip(("X0", "Y0", "Z0"), run.origin_mm, scene.origin_mm,
                                    strict=True):
        _assert_close_um(measured, true, f"{name}: {axis}")
