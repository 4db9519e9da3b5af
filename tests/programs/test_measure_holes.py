"""measure_holes.mprog on its default scene (the blade stand-in, programs/scenes/
measure_holes.toml), after calibrate_axis.mprog: each hole's position in the table frame,
its diameter and its axis angle, against the hidden truth.

Two of the eight holes (H1 radial, H4 leaning 25° down), through a copy of the program with
a two-hole drawing, on a 2× decimated sensor (2.3 µm pixels): the blade's narrow focus band
needs that many pixels. Measured here (the fine focus on ±0.075 mm of columns, 25
captures): position errors (x, y, z) +2.4, +1.8, +0.1 µm (H1) and +1.3, +0.9, −1.2 µm (H4);
diameters +0.8 and +0.3 µm; H4's lean 25.42° for the drawing's 25.00° (the truth's drill is
0.1–0.5° off the drawing's). (On ±0.15 mm with 15 captures: −0.5, +0.7, −0.1 µm and +0.1,
−1.6, −1.4 µm.) The bounds below
leave a margin over these: 6 µm, 4 µm and 1°.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from rotcal.drivers.virtual import VirtualMachine, load_scene
from rotcal.drivers.virtual.machine import reveal_truth
from tests.programs.scene_draw import CALIBRATE, PROGRAMS, UM_PER_MM, run_program

SCENES = PROGRAMS / "scenes"
TWO_HOLES = """\
procedure blade_holes()
    return [{name: "H1", diameter: 0.8 mm, entry: (-1.8191 mm, -1.5261 mm, 6.0000 mm), \\
        direction: (0.9397, 0.3420, 0.0)}, \\
        {name: "H4", diameter: 0.6 mm, entry: (2.2679 mm, 2.2189 mm, 15.0000 mm), \\
        direction: (-0.3830, -0.8214, -0.4226)}]
end
"""
POSITION_UM, DIAMETER_UM, ANGLE_DEG = 6.0, 4.0, 1.0


def calibrate(tmp_path: Path) -> None:
    """calibrate_axis on its default scene (4×), its axis stored in tmp_path/cal.sqlite."""
    cal = run_program(CALIBRATE, SCENES / "calibrate_axis.toml", tmp_path / "cal",
                      tmp_path / "cal.sqlite", decimation=4)
    assert cal.exit_code == 0, cal.result.get("error")


def program_drawing(tmp_path: Path, blade_holes: str) -> Path:
    """A copy of measure_holes.mprog whose included drawing is `blade_holes`."""
    program = tmp_path / "measure_holes.mprog"
    shutil.copy(PROGRAMS / "measure_holes.mprog", program)
    (tmp_path / "parts").mkdir()
    (tmp_path / "parts" / "blade_holes.mprog").write_text(blade_holes, encoding="utf-8")
    return program


def plate_scene(tmp_path: Path, objects: str) -> Path:
    """The default scene's machine with `objects` (TOML) in place of its blade."""
    default = (SCENES / "measure_holes.toml").read_text("utf-8")
    scene = tmp_path / "plate.toml"
    scene.write_text(default[:default.index("[[objects]]")] + objects, encoding="utf-8")
    return scene


def test_holes_land_in_the_table_frame_where_they_truly_are(tmp_path: Path) -> None:
    calibrate(tmp_path)
    program = program_drawing(tmp_path, TWO_HOLES)
    run = run_program(program, SCENES / "measure_holes.toml", tmp_path / "holes",
                      tmp_path / "cal.sqlite", decimation=2)
    assert run.exit_code == 0, run.result.get("error") or run.result["checks"]
    truth = {bore.name: bore for bore in reveal_truth(
        VirtualMachine(load_scene(SCENES / "measure_holes.toml"), decimation=2)
    ).holes_in_table_frame()}
    holes = run.result["values"]["holes"]["value"]
    assert [h["value"]["name"]["value"] for h in holes] == ["H1", "H4"]
    for hole in holes:
        fields = hole["value"]
        bore = truth[fields["name"]["value"]]
        errors_um = [(m - t) * UM_PER_MM
                     for m, t in zip(fields["position"]["value"], bore.entry_mm, strict=True)]
        assert max(map(abs, errors_um)) <= POSITION_UM, (bore.name, errors_um)
        diameter_um = (fields["diameter"]["value"] - 2 * bore.radius_mm) * UM_PER_MM
        assert abs(diameter_um) <= DIAMETER_UM, (bore.name, diameter_um)
        assert fields["axis_angle"]["value"] == pytest.approx(
            fields["nominal_angle"]["value"], abs=ANGLE_DEG)  # deg
        assert fields["u_x_um"]["unit"] == "µm" and fields["u_x_um"]["value"] > 0


PLATE = """
[[objects]]
kind = "cuboid"
name = "plate"
size = [2.0, 30.0, 30.0]
position = [0.0, 0.0]
texture_rms = 0.03
"""  # a 2 mm plate 30 mm square, on the table's centre
ONE_BLIND_HOLE = """\
procedure blade_holes()
    return [{name: "B1", diameter: 0.31 mm, entry: (-1.0 mm, 0.0 mm, 15.0 mm), \\
        direction: (0.8829476, 0.4694716, 0.0)}]
end
"""
BLIND_PLATE = PLATE + """
[[objects.holes]]
name = "B1"
diameter = 0.3091
entry = [-1.0, 0.0, 15.0]
direction = [0.8829, 0.4694, 0.0052]
depth = 0.5141
"""


def test_a_blind_hole_on_a_face_turned_28_degrees_from_the_view_is_measured(
        tmp_path: Path) -> None:
    """A blind hole Ø0.31 mm, 0.51 mm deep, leaning 28° round a plate (a drawn scene's,
    2×): turned to the view, the face is turned 28° from it, and seen down the drill the
    bore's lit flat bottom is the sharpest thing in view at its own depth. The coarse focus
    on a strip of columns through the whole hole peaked there ("focus curve peaks at the
    upper end of the range"); on the face above the rim it finds the face. Measured here:
    position errors (x, y, z) −0.4, +0.1, +0.2 µm, diameter +1.1 µm."""
    calibrate(tmp_path)
    program = program_drawing(tmp_path, ONE_BLIND_HOLE)
    scene = plate_scene(tmp_path, BLIND_PLATE)
    run = run_program(program, scene, tmp_path / "holes", tmp_path / "cal.sqlite",
                      decimation=2)
    assert run.exit_code == 0, run.result.get("error") or run.result["checks"]
    bore, = reveal_truth(VirtualMachine(load_scene(scene), decimation=2)).holes_in_table_frame()
    fields = run.result["values"]["holes"]["value"][0]["value"]
    errors_um = [(m - t) * UM_PER_MM
                 for m, t in zip(fields["position"]["value"], bore.entry_mm, strict=True)]
    assert max(map(abs, errors_um)) <= POSITION_UM, errors_um
    diameter_um = (fields["diameter"]["value"] - 2 * bore.radius_mm) * UM_PER_MM
    assert abs(diameter_um) <= DIAMETER_UM, diameter_um


TILT_DEG, TILT_AZIMUTH_DEG = 0.05, 30.0
ONE_HOLE = """\
procedure blade_holes()
    return [{name: "H8", diameter: 0.7 mm, entry: (-0.2679 mm, -3.2189 mm, 27.0000 mm), \\
        direction: (0.7071, 0.7071, 0.0)}]
end
"""


def test_on_a_tilted_axis_a_hole_lands_in_the_tables_own_axes(tmp_path: Path) -> None:
    """The default scene on an axis tilted 0.05°, its direction stored (as the multi-angle
    calibration would store it; here the scene's own axis): H8, 27 mm up the tube, lands
    within POSITION_UM of the truth in the table's own axes (z along the axis). In the
    machine's axes, as to_table leaves a point, it would be 27 mm × 0.05° = 23.6 µm off."""
    t, a = math.radians(TILT_DEG), math.radians(TILT_AZIMUTH_DEG)
    direction = (math.sin(t) * math.cos(a), math.sin(t) * math.sin(a), math.cos(t))
    text = (SCENES / "measure_holes.toml").read_text("utf-8")
    assert text.count("direction = [0.0, 0.0, 1.0]") == 1
    scene = tmp_path / "tilted.toml"
    scene.write_text(text.replace("direction = [0.0, 0.0, 1.0]",
                                  f"direction = {list(direction)}"), encoding="utf-8")
    truth = reveal_truth(VirtualMachine(load_scene(scene), decimation=2))
    origin = ", ".join(f"{float(v)!r} mm" for v in truth.world.axis.origin_mm)
    store = tmp_path / "cal.sqlite"
    saver = tmp_path / "tilted_axis.mprog"
    saver.write_text(f'program "tilted_axis"\nsave calibration origin ({origin}), direction '
                     f"({', '.join(repr(v) for v in direction)})\n", encoding="utf-8")
    assert run_program(saver, scene, tmp_path / "save", store).exit_code == 0
    program = program_drawing(tmp_path, ONE_HOLE)
    run = run_program(program, scene, tmp_path / "holes", store, ['axis_from="tilted_axis"'],
                      decimation=2)
    assert run.exit_code == 0, run.result.get("error") or run.result["checks"]
    (hole,) = run.result["values"]["holes"]["value"]
    measured = np.array(hole["value"]["position"]["value"])
    true = next(b for b in truth.holes_in_table_frame() if b.name == "H8").entry_mm
    errors_um = (measured - true) * UM_PER_MM
    assert np.max(np.abs(errors_um)) <= POSITION_UM, errors_um
    in_machine_axes_um = (truth.world.axis.table_basis() @ measured - true) * UM_PER_MM
    assert np.linalg.norm(in_machine_axes_um) > 20.0, in_machine_axes_um


SIGMA_DEG = 26.0
DRILL = (math.cos(math.radians(SIGMA_DEG)), math.sin(math.radians(SIGMA_DEG)), 0.0)
HEIGHTS_MM = (8.0, 12.0, 20.0, 24.0)
DRILLED_UM = ((12, 8), (-10, 6), (15, -9), (-6, 11))  # each entry off the drawing, y and z
TURNED_HOLES = "procedure blade_holes()\n    return [" + ", \\\n        ".join(
    f'{{name: "T{i}", diameter: 1.0 mm, entry: (-1.0 mm, 0.0 mm, {z} mm), '
    f"direction: ({DRILL[0]:.7f}, {DRILL[1]:.7f}, 0.0)}}"
    for i, z in enumerate(HEIGHTS_MM, 1)) + "]\nend\n"
TURNED_PLATE = PLATE + "".join(f"""
[[objects.holes]]
name = "T{i}"
diameter = 1.004
entry = [-1.0, {dy * 1e-3}, {z + dz * 1e-3}]
direction = [{DRILL[0]:.6f}, {DRILL[1]:.6f}, 0.002]
depth = "through"
""" for i, (z, (dy, dz)) in enumerate(zip(HEIGHTS_MM, DRILLED_UM, strict=True), 1))
ALONG_VIEW_RMS_UM = 2.5


def test_the_depth_of_a_face_turned_26_degrees_from_the_view_is_read_at_the_rim(
        tmp_path: Path) -> None:
    """Four Ø1 mm holes leaning 26° round a plate (2×): turned to the view, the face is
    turned 26° from it, and each column of the fine focus's band is 1.1 µm deeper than the
    last. A band ±0.15 mm wide read its columns' depths averaged with their texture's
    contrast for weight: along the view −4.7, +2.2, −1.5, +2.4 µm (RMS 2.9 µm; with the
    scene's noise seed 32 in place of 31, RMS 3.9 µm). On ±0.075 mm over 0.7 mm of rows:
    +0.8, +6.8, −0.1, −0.1 µm with 15 captures (RMS 3.4 µm: T2 the focus's scatter), and
    +2.0, +1.2, +1.3, +2.6 µm with the program's 25 (RMS 1.8 µm; seed 32: 1.5 µm)."""
    calibrate(tmp_path)
    program = program_drawing(tmp_path, TURNED_HOLES)
    scene = plate_scene(tmp_path, TURNED_PLATE)
    run = run_program(program, scene, tmp_path / "holes", tmp_path / "cal.sqlite",
                      decimation=2)
    assert run.exit_code == 0, run.result.get("error") or run.result["checks"]
    truth = {bore.name: bore for bore in reveal_truth(
        VirtualMachine(load_scene(scene), decimation=2)).holes_in_table_frame()}
    along = []  # the error along the view: the drill, turned to the camera's axis
    for hole in run.result["values"]["holes"]["value"]:
        fields = hole["value"]
        bore = truth[fields["name"]["value"]]
        along_um = sum((m - t) * UM_PER_MM * w for m, t, w in
                       zip(fields["position"]["value"], bore.entry_mm, DRILL, strict=True))
        along.append(along_um)
    assert len(along) == len(HEIGHTS_MM)
    assert math.sqrt(sum(a * a for a in along) / len(along)) <= ALONG_VIEW_RMS_UM, along
