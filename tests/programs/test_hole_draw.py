"""The drawn hole scenes (tests/programs/hole_draw.py) hold what their docstring promises:
issue 19's ranges, the default scene's drilling errors, holes apart, the field kept, and a
drawing the shipped program reads. Drawing only: nothing is run on the machine here."""

from __future__ import annotations

import itertools
import math
import shutil
from pathlib import Path

import numpy as np
import numpy.typing as npt
from hypothesis import given

from rotcal.cli import main
from tests.programs.hole_draw import (
    DEPTH_RATIO,
    DIAMETER_OFF_UM,
    DRILL_OFF_DEG,
    ENTRY_OFF_UM,
    FIELD_HALF_HEIGHT_MM,
    FIELD_MARGIN_MM,
    HOLE_DIAMETER_MM,
    MAX_LEAN_DEG,
    MEASURE,
    MIN_SPACING_MM,
    DrawnHole,
    HoleOptions,
    HoleScene,
    draw_hole_scene,
    hole_scenes,
    own_solid,
)

EIGHT = HoleOptions()  # the benchmark's sets
THROUGH_ONLY = HoleOptions(holes=3, max_diameter_mm=1.4, compound_share=0.0, blind=False,
                           band_clear_mm=0.02)  # the end-to-end test's
UM_PER_MM = 1000.0


def _in_table(scene: HoleScene, p: tuple[float, float, float]) -> npt.NDArray[np.float64]:
    c, s = math.cos(math.radians(scene.yaw_deg)), math.sin(math.radians(scene.yaw_deg))
    return np.array([c * p[0] - s * p[1] + scene.position_mm[0],
                     s * p[0] + c * p[1] + scene.position_mm[1], p[2]])


def _wall_mm(scene: HoleScene, hole: DrawnHole) -> float:
    solid = own_solid(scene.kind, scene.size_mm, scene.cavity_mm)
    entry = np.array([hole.true_entry_mm])
    return float(solid.line_span(entry, np.array(hole.true_direction))[1][0])


def _holds_the_ranges(scene: HoleScene, options: HoleOptions) -> None:
    assert [h.name for h in scene.holes] == [f"H{i + 1}" for i in range(options.holes)]
    heights = sorted(h.entry_mm[2] for h in scene.holes)
    assert all(b - a >= MIN_SPACING_MM - 1e-9 for a, b in itertools.pairwise(heights))
    for h in scene.holes:
        assert HOLE_DIAMETER_MM[0] <= h.diameter_mm <= options.max_diameter_mm
        off_um = UM_PER_MM * (h.true_diameter_mm - h.diameter_mm)
        assert DIAMETER_OFF_UM[0] - 0.01 <= off_um <= DIAMETER_OFF_UM[1] + 0.01
        assert h.lean_deg <= MAX_LEAN_DEG + 1e-9
        drill_off = math.degrees(math.acos(min(1.0, float(np.dot(
            _in_table(scene, h.true_direction) - _in_table(scene, (0.0, 0.0, 0.0)),
            h.direction)))))
        assert drill_off <= math.sqrt(2) * DRILL_OFF_DEG[1] + 1e-6
        entry_off_um = UM_PER_MM * float(np.linalg.norm(
            _in_table(scene, h.true_entry_mm) - np.array(h.entry_mm)))
        assert ENTRY_OFF_UM[0] - 0.1 <= entry_off_um <= ENTRY_OFF_UM[1] + 0.1
        depth = _wall_mm(scene, h) if h.depth_mm is None else h.depth_mm
        assert DEPTH_RATIO[0] <= depth / h.true_diameter_mm <= DEPTH_RATIO[1] + 0.01
        assert options.blind or h.depth_mm is None
        assert options.compound_share > 0 or h.kind != "compound"
        half_height = 0.5 * h.diameter_mm / math.cos(math.radians(h.elevation_deg))
        assert half_height <= FIELD_HALF_HEIGHT_MM - FIELD_MARGIN_MM


@given(scene=hole_scenes(EIGHT))
def test_eight_hole_sets_keep_the_ranges_and_face_four_table_angles(scene: HoleScene
                                                                    ) -> None:
    _holds_the_ranges(scene, EIGHT)
    facing = sorted(h.table_angle_deg % 360.0 for h in scene.holes)
    apart = [b - a for a, b in itertools.pairwise(facing)] + [facing[0] + 360.0 - facing[-1]]
    assert sum(1 for gap in apart if gap >= 5.0) >= 4, facing


@given(scene=hole_scenes(THROUGH_ONLY))
def test_through_only_sets_keep_the_ranges(scene: HoleScene) -> None:
    _holds_the_ranges(scene, THROUGH_ONLY)


def test_numpy_draws_are_the_same_definition_and_repeat() -> None:
    def draw(index: int) -> HoleScene:
        rng = np.random.default_rng([5, index])
        return draw_hole_scene(lambda lo, hi: float(rng.uniform(lo, hi)), 1, 2, EIGHT)

    scenes = [draw(i) for i in range(6)]
    for scene in scenes:
        _holds_the_ranges(scene, EIGHT)
    assert draw(0) == scenes[0]
    assert {s.kind for s in scenes} == {"tube", "plate"}


def test_the_drawing_is_one_the_program_checks_clean(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    scene = draw_hole_scene(lambda lo, hi: float(rng.uniform(lo, hi)), 1, 2, EIGHT)
    shutil.copy(MEASURE, tmp_path / "measure_holes.mprog")
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "blade_holes.mprog").write_text(scene.parts_mprog(scene.holes),
                                                          encoding="utf-8")
    assert main(["check", str(tmp_path / "measure_holes.mprog")]) == 0
    assert scene.parts_mprog(scene.holes).count("{name:") == len(scene.holes)
