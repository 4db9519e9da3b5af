"""measure_holes.mprog end to end on drawn scenes: a part (a tube or a plate), a hole set, a
table axis and seeds drawn by hypothesis (tests/programs/hole_draw.py, the definition
bench/bench_measure_holes_drawn.py draws with numpy); calibrate_axis.mprog on a block on
the same CMM and axis, then the shipped program beside the drawn part's drawing; each
hole's position in the table frame and its diameter against the hidden truth.

Affordable under the `ci` profile: EXAMPLES scenes of HOLES holes, on a 2× decimated
sensor (the fine focus band needs the rows, test_measure_holes.py), the calibration at 4×
(its origin within 3 µm there, test_calibrate_axis_e2e.py). Shrinking is left out: each
example is a minute of machine time, and a failure prints its scene whole.

The axes are drawn on +Z (origin within ±2 mm of the programs' guess): calibrate_axis.mprog
takes the direction as (0, 0, 1), and the tilt's part of the error is the benchmark's
(bench_measure_holes_drawn, tilted scenes). The holes are those the program's model covers
(OPTIONS): through holes leaning round the part or along it, not both; the benchmark
measures the others, and shows why they are left out here (docs/calibration.md, "The
50-scene benchmark"):
- a compound lean: its diameter, the rim's width across the drill's image, errs by 1.9 µm
  RMS over 109 such holes, up to 10 µm;
- a blind hole: its flat bottom faces the camera and returns the light as the face does;
  18 of 237 aborted in the benchmark, all leaning 25–30° round the part (15 at the strip's
  coarse focus, which the bottom's edge drew to its own depth; the strip now stands above
  the rim), and each now measures when rerun alone, but one still aborts at its rim
  within its scene's run (test_measure_holes.py has a measured one);
- a rim near the fine focus band: the program starts the band 0.08 mm above D/(2 cos ε)
  for a rim leaning ε along the part; here each rim stays 20 µm further below it.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import Phase, example, given, settings

from tests.programs.hole_draw import (
    DrawnHole,
    HoleOptions,
    HoleScene,
    fine_band_max_diameter_mm,
    hole_errors,
    hole_scenes,
    measured_holes,
    run_hole_scene,
)
from tests.programs.scene_draw import BlockScene

DECIMATION, CALIBRATION_DECIMATION = 2, 4
EXAMPLES, HOLES = 3, 3
OPTIONS = HoleOptions(holes=HOLES, compound_share=0.0, blind=False, band_clear_mm=0.02,
                      max_diameter_mm=math.floor(100 * fine_band_max_diameter_mm(DECIMATION))
                      / 100)  # 1.42 mm at 2×: the fine band's rows fit above no larger rim
SIDEWAYS_UM, UP_UM = 25.0, 10.0
"""|error| bounds on the table frame's x and y (across the axis), and on z (up it). Where
they come from: bench_measure_holes (the default scene, full resolution) shows 7.9 µm at
most; the 50-scene benchmark's through holes (2×) 13.4 µm in x, 24.0 µm in y (tilted axes
included) and 8.7 µm in z. Across the axis the error is mostly the focus's depth along the
view (3.6 µm RMS in that benchmark, the rim's centre across the view 0.5 µm); z keeps a
tighter bound: the default scene's 5.3 µm and a rim's bend on a curved face leaning ε
along it, −(r²/8R)·tan ε (under 7 µm for these holes)."""
DIAMETER_UM = 8.0
"""|error| bound: 1.5 µm at most in bench_measure_holes, 5.1 µm over the 50-scene
benchmark's through holes (docs/calibration.md, "Film-cooling holes")."""
ANGLE_DEG = 1.0
"""|error| bound on the axis angle of holes seen 10° or more from their drill: the program's
own tolerance (the smoke runs: 0.03–0.21°)."""

TURNED_PLATE = HoleScene(
    seed=12866,
    block=BlockScene(seed=1853, origin_mm=(206.10159276072568, 278.5, -10.22205254949209),
                     direction=(0.0, 0.0, 1.0), thickness_mm=15.5244369, width_mm=48.8688,
                     height_mm=25.0, position_mm=(0.5080542357355093, 0.0), yaw_deg=0.0),
    kind="plate", size_mm=(2.09, 28.901, 39.219), cavity_mm=0.0,
    position_mm=(2.493023096663283, -1.1271075297150834), yaw_deg=-33.9366,
    holes=(
        DrawnHole(name="H1", diameter_mm=1.39,
                  entry_mm=(-1.0918759848520678, -4.582809016224106, 4.9),
                  direction=(0.45098537791335064, -0.8925313377738354, 0.0),
                  true_diameter_mm=1.38539,
                  true_entry_mm=(-1.045, -4.845206010084176, 4.917925022065556),
                  true_direction=(0.875135617456666, -0.48384274827739343,
                                  -0.005817731354993834),
                  depth_mm=None, kind="round", lean_deg=29.256477633279193,
                  elevation_deg=0.0),
        DrawnHole(name="H2", diameter_mm=0.99,
                  entry_mm=(6.151389438247691, 2.4377740546804363, 15.483393288286818),
                  direction=(-0.48129750973681834, 0.8765573039574407, 0.0),
                  true_diameter_mm=0.99,
                  true_entry_mm=(1.045, 5.0211930818670645, 15.497356999557029),
                  true_direction=(-0.887065672335459, 0.4616333414921726,
                                  0.003025059802953614),
                  depth_mm=None, kind="round", lean_deg=27.29322124399998,
                  elevation_deg=0.0),
        DrawnHole(name="H3", diameter_mm=0.83,
                  entry_mm=(-3.449738315840525, -8.086841150513958, 26.066786576573634),
                  direction=(0.8296558334944607, -0.5582751991165393, 0.0),
                  true_diameter_mm=0.83977,
                  true_entry_mm=(-1.045, -9.063333631452624, 26.075256753254244),
                  true_direction=(0.9999758079409945, 0.0038128119067840642,
                                  -0.005817731354993834),
                  depth_mm=None, kind="along", lean_deg=0.0, elevation_deg=0.0)))
"""A drawn scene that once aborted (hypothesis, a clean clone's CI run): a plate's face
turned 29.3° to the view at H1. Across the whole frame (2.36 mm wide at 2×) that face spans
±0.66 mm of depth, so the whole frame's focus curve (scanned in 50 µm steps) was a plateau,
within 6 % of its top from −0.35 to +0.30 mm of the nominal, dipping 5 % at the nominal
where the rim stands, its highest points at −0.25 and +0.25 mm: the coarse focus, then on
the whole frame within ±0.3 mm, "peaked at the lower end". On the program's strip of
columns ±0.3 mm through the hole's centre the curve peaks at the nominal's step, 1.8× the
plateau's height (the true entry: 12 µm nearer the camera)."""


@settings(max_examples=EXAMPLES, phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(scene=hole_scenes(OPTIONS))
@example(scene=TURNED_PLATE)
def test_drawn_holes_land_in_the_table_frame_where_they_truly_are(
        scene: HoleScene, tmp_path_factory: pytest.TempPathFactory) -> None:
    work: Path = tmp_path_factory.mktemp("holes")
    runs = run_hole_scene(scene, work, DECIMATION, CALIBRATION_DECIMATION)
    assert runs.calibration.exit_code == 0, runs.calibration.result.get("error")
    assert runs.holes is not None and runs.holes.exit_code == 0, (
        runs.holes and (runs.holes.result.get("error") or runs.holes.failed_checks), scene)
    errors = hole_errors(scene, runs.calibration, measured_holes(runs.holes), DECIMATION)
    assert [e.name for e in errors] == [h.name for h in scene.holes]
    for e in errors:
        where = (e.name, e.drawn, scene)
        x, y, z = e.position_um
        assert max(abs(x), abs(y)) <= SIDEWAYS_UM and abs(z) <= UP_UM, (e.position_um, where)
        assert abs(e.diameter_um) <= DIAMETER_UM, (e.diameter_um, where)
        if e.angle_to_view_deg >= 10.0:
            assert abs(e.axis_angle_error_deg) <= ANGLE_DEG, (e.axis_angle_error_deg, where)
