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
measures the others, and shows why they are left out here:
- a compound lean: the rim's minor axis, which the program takes for the diameter, is
  short of it by about D·tan σ·tan ε/2 (5–23 µm measured);
- a blind hole: its flat bottom faces the camera and returns the light as the face does,
  so the rim is lost on part of the rays and the run aborts ("hole: no round rim");
- a rim reaching the fine focus band: the program starts the band 0.08 mm above D/2, but a
  rim leaning ε along the part reaches D/(2 cos ε) (a Ø1.25 mm hole at 27.5°: "focus curve
  peaks at the upper end"); here each rim stays 20 µm below it.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import Phase, given, settings

from tests.programs.hole_draw import (
    HoleOptions,
    HoleScene,
    fine_band_max_diameter_mm,
    hole_errors,
    hole_scenes,
    measured_holes,
    run_hole_scene,
)

DECIMATION, CALIBRATION_DECIMATION = 2, 4
EXAMPLES, HOLES = 3, 3
OPTIONS = HoleOptions(holes=HOLES, compound_share=0.0, blind=False, band_clear_mm=0.02,
                      max_diameter_mm=math.floor(100 * fine_band_max_diameter_mm(DECIMATION))
                      / 100)  # 1.42 mm at 2×: the fine band's rows fit above no larger rim
SIDEWAYS_UM, UP_UM = 25.0, 10.0
"""|error| bounds on the table frame's x and y (across the axis), and on z (up it). Where
they come from: bench_measure_holes (the default scene, full resolution) shows 8.9 µm at
most; drawn smoke runs of bench_measure_holes_drawn (2 scenes each, 2×) 9.7 µm in y and
3.9 µm in z. The drawn holes are drilled up to 35 µm off their drawing (the default
scene's: 14–32 µm), and the program judges the depth on a band centred where the drawing
puts the hole: on a face turned σ from the view that depth is off by the offset across the
view times tan σ, up to 20 µm at 30° (measured: −9.95 µm for −10.98 + 1.08 µm predicted, a
Ø1.25 mm hole at 19.8°). That error lies along the view, i.e. across the axis, so z keeps
a tighter bound: the default scene's 5.3 µm and a rim's bend on a curved face leaning ε
along it, −(r²/8R)·tan ε (under 7 µm for these holes)."""
DIAMETER_UM = 8.0
"""|error| bound: 1.4 µm at most in bench_measure_holes; in the drawn smoke run 4.3 µm, for
a Ø1.18 mm hole leaning 23.8° round the tube. Its true drill, up to 0.5° off its drawing in
ε, makes it slightly compound, and the minor axis the program takes shortens with D·tan σ:
scaled to Ø1.42 mm at 30°, 6.7 µm (docs/calibration.md, "Film-cooling holes")."""
ANGLE_DEG = 1.0
"""|error| bound on the axis angle of holes seen 10° or more from their drill: the program's
own tolerance (the smoke runs: 0.03–0.21°)."""


@settings(max_examples=EXAMPLES, phases=[Phase.explicit, Phase.reuse, Phase.generate])
@given(scene=hole_scenes(OPTIONS))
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
