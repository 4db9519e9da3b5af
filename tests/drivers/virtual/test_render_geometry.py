"""Acceptance, noise off: silhouette edges where the geometry says (≤ 0.01 px), sharpness
peaking at the true face (≤ 0.5 µm), table-turned points where the true axis puts them."""

from __future__ import annotations

import math

import cv2
import numpy as np
import numpy.typing as npt
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual.machine import reveal_truth
from tests.drivers.virtual.scenes import (
    DECIMATION,
    K_MM,
    PAPER_ORIGIN,
    machine,
    scene_text,
    step_fraction,
)

EDGE_TOL_PX = 0.01
FOCUS_TOL_MM = 0.5e-3


def turn(p: npt.NDArray[np.float64], axis: npt.NDArray[np.float64], origin:
         npt.NDArray[np.float64], angle_deg: float) -> npt.NDArray[np.float64]:
    """Turn points about an axis through `origin` by quaternion algebra (independent of the
    simulator's Rodrigues matrix)."""
    h = math.radians(angle_deg) / 2.0
    w, v = math.cos(h), math.sin(h) * axis
    q = p - origin
    t = 2.0 * np.cross(v, q)
    out: npt.NDArray[np.float64] = origin + q + w * t + np.cross(v, t)
    return out


def block_corners(size: tuple[float, float, float], position: tuple[float, float]
                  ) -> npt.NDArray[np.float64]:
    sx, sy, sz = size
    local = np.array([[position[0] + i * sx / 2, position[1] + j * sy / 2, k * sz]
                      for i in (-1, 1) for j in (-1, 1) for k in (0, 1)])
    out: npt.NDArray[np.float64] = local + PAPER_ORIGIN
    return out


def block(size: tuple[float, float, float], position: tuple[float, float]) -> str:
    return (f'[[objects]]\nkind = "cuboid"\nsize = [{size[0]}, {size[1]}, {size[2]}]\n'
            f"position = [{position[0]}, {position[1]}]\n")


sizes = st.tuples(st.floats(5.0, 60.0), st.floats(5.0, 60.0), st.floats(5.0, 40.0))
positions = st.tuples(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0))
quarter_turns = st.sampled_from([0.0, 90.0, 180.0, 270.0])
# mm, where the edge falls in the 2.355 × 1.766 mm field (≥ 20 px inside at 4× decimation)
u_offsets, v_offsets = st.floats(-1.0, 1.0), st.floats(-0.75, 0.75)


@given(sizes, positions, quarter_turns, u_offsets)
def test_vertical_edge_lies_on_the_geometry(size: tuple[float, float, float],
                                            position: tuple[float, float], angle: float,
                                            offset: float) -> None:
    vm = machine(scene_text(block(size, position), texture=False))
    corners = turn(block_corners(size, position), np.array([0.0, 0.0, 1.0]), PAPER_ORIGIN,
                   angle)
    face_x, edge_y = corners[:, 0].min(), corners[:, 1].max()
    mid_z = PAPER_ORIGIN[2] + size[2] / 2
    vm.table.rotate_to(angle)
    vm.axes.move_to({"X": float(face_x), "Y": float(edge_y + offset), "Z": float(mid_z)})
    frame = vm.camera.capture()
    rows, cols = frame.pixels.shape
    row = frame.pixels[rows // 2]
    covered = step_fraction(row, float(row[0]), float(row[-1])).sum()
    measured_u = (cols - 0.5) - covered  # the block fills u > edge (it lies toward −Y)
    k = K_MM * DECIMATION
    expected_u = (cols - 1) / 2 + offset / k
    assert abs(measured_u - expected_u) < EDGE_TOL_PX


@given(sizes, positions, quarter_turns, v_offsets)
def test_horizontal_edge_lies_on_the_geometry(size: tuple[float, float, float],
                                              position: tuple[float, float], angle: float,
                                              offset: float) -> None:
    vm = machine(scene_text(block(size, position), texture=False))
    corners = turn(block_corners(size, position), np.array([0.0, 0.0, 1.0]), PAPER_ORIGIN,
                   angle)
    face_x = corners[:, 0].min()
    top_z = PAPER_ORIGIN[2] + size[2]
    mid_y = 0.5 * (corners[:, 1].min() + corners[:, 1].max())
    vm.table.rotate_to(angle)
    vm.axes.move_to({"X": float(face_x), "Y": float(mid_y), "Z": float(top_z + offset)})
    frame = vm.camera.capture()
    rows, cols = frame.pixels.shape
    column = frame.pixels[:, cols // 2]
    covered = step_fraction(column, float(column[0]), float(column[-1])).sum()
    measured_v = (rows - 0.5) - covered  # the block fills v > edge (it lies toward −Z)
    expected_v = (rows - 1) / 2 + offset / (K_MM * DECIMATION)
    assert abs(measured_v - expected_v) < EDGE_TOL_PX


def laplacian_variance(pixels: npt.NDArray[np.integer]) -> float:
    lap = cv2.Laplacian(pixels.astype(np.float64), cv2.CV_64F, ksize=3)
    return float(lap[4:-4, 4:-4].var())


def focus_peak_mm(positions_mm: npt.NDArray[np.float64], measures: list[float]) -> float:
    """Gaussian peak: a parabola through log(measure) around the largest sample."""
    i = int(np.argmax(measures))
    sel = slice(max(i - 4, 0), i + 5)
    c2, c1, _ = np.polyfit(positions_mm[sel], np.log(np.asarray(measures)[sel]), 2)
    return float(-c1 / (2.0 * c2))


def test_sharpness_peaks_at_the_true_face() -> None:
    """A fine, deliberately off-centre scan through the front face and, at 180°, the back."""
    for angle, face_x in ((0.0, PAPER_ORIGIN[0] - 10.0), (180.0, PAPER_ORIGIN[0] - 10.0)):
        vm = machine(scene_text())
        vm.table.rotate_to(angle)
        vm.axes.move_to({"Y": float(PAPER_ORIGIN[1] + 5.0), "Z": float(PAPER_ORIGIN[2] + 15)})
        scan = face_x + np.arange(-0.0173, 0.0251, 0.002)
        measures = []
        for x in scan:
            vm.axes.move_to({"X": float(x)})
            measures.append(laplacian_variance(vm.camera.capture().pixels))
        assert abs(focus_peak_mm(scan, measures) - face_x) < FOCUS_TOL_MM


def test_sharpness_falls_over_the_depth_of_field() -> None:
    vm = machine(scene_text())
    face_x = PAPER_ORIGIN[0] - 10.0
    vm.axes.move_to({"Y": float(PAPER_ORIGIN[1]), "Z": float(PAPER_ORIGIN[2] + 15)})
    curve = []
    for dx in (0.0, 0.1, 0.22, 0.5):
        vm.axes.move_to({"X": float(face_x + dx)})
        curve.append(laplacian_variance(vm.camera.capture().pixels))
    assert curve[0] > curve[1] > curve[2] > curve[3]
    assert curve[2] < 0.5 * curve[0]  # half the depth of field off: clearly softer


tilts = st.tuples(st.floats(0.0, 0.05), st.floats(0.0, 360.0))


@given(tilts, st.floats(-180.0, 180.0), positions, st.floats(-5.0, 5.0))
def test_turned_points_land_where_the_true_axis_puts_them(
        tilt: tuple[float, float], angle: float, position: tuple[float, float],
        yaw: float) -> None:
    t, az = math.radians(tilt[0]), math.radians(tilt[1])
    d = np.array([math.sin(t) * math.cos(az), math.sin(t) * math.sin(az), math.cos(t)])
    axis_toml = (f"origin = [204.8328, 278.4686, -10.2804]\n"
                 f"direction = [{float(d[0])!r}, {float(d[1])!r}, {float(d[2])!r}]")
    size = (20.0, 40.0, 30.0)
    text = scene_text(block(size, position).replace("[[objects]]\n",
                                                    f"[[objects]]\nyaw_deg = {yaw!r}\n"),
                      axis=axis_toml)
    vm = machine(text)
    vm.table.rotate_to(angle)
    truth = reveal_truth(vm)
    body = truth.world.bodies(truth.table_deg)[1]
    # independent: square the table frame to the tilted axis, yaw, place, then turn
    x = np.array([1.0, 0.0, 0.0]) - d[0] * d
    x /= np.linalg.norm(x)
    basis = np.column_stack([x, np.cross(d, x), d])
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    local = block_corners(size, (0.0, 0.0)) - PAPER_ORIGIN
    local = local @ np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    local[:, :2] += position
    expected = turn(PAPER_ORIGIN + local @ basis.T, d, PAPER_ORIGIN, vm.table.read_angle())
    got = np.asarray(getattr(body, "vertices"))  # noqa: B009 - reaching truth on purpose
    assert np.allclose(np.sort(got, axis=0), np.sort(expected, axis=0), atol=1e-9)


def test_a_positive_turn_is_counter_clockwise_from_above() -> None:
    vm = machine(scene_text())
    vm.table.rotate_to(90.0)
    truth = reveal_truth(vm)
    place = truth.world.placement(truth.table_deg)
    moved = place.point([10.0, 0.0, 0.0]) - PAPER_ORIGIN  # table +x ...
    assert np.allclose(moved, [0.0, 10.0, 0.0], atol=1e-9)  # ... goes to machine +Y


def test_the_nearer_artifact_hides_the_farther() -> None:
    """A dull block in front of a bright one: past the front block's edge the camera sees
    the back block, in front of it only the front block (never both added)."""
    objects = ('[[objects]]\nname = "front"\nsize = [10.0, 10.0, 30.0]\n'
               'position = [-30.0, 0.0]\nalbedo = 0.5\ntexture_rms = 0.0\n'
               '[[objects]]\nname = "back"\nsize = [10.0, 40.0, 30.0]\n'
               'position = [10.0, 3.0]\ntexture_rms = 0.0\n')
    vm = machine(scene_text(objects))
    vm.axes.move_to({"X": float(PAPER_ORIGIN[0] - 35.0), "Y": float(PAPER_ORIGIN[1] + 5.0),
                     "Z": float(PAPER_ORIGIN[2] + 15.0)})
    pixels = vm.camera.capture().pixels.astype(np.float64)
    full = 4095.0
    face = 0.1 + 0.7  # diffuse + coaxial, square to the camera
    back_seen = pixels[150:230, :100].mean()  # u small: y beyond the front block's edge
    front_seen = pixels[150:230, -100:].mean()
    assert abs(back_seen - full * face) < 2.0
    assert abs(front_seen - full * 0.5 * face) < 2.0
