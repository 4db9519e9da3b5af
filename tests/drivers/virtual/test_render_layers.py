"""Layers the renderer keeps from capture to capture (render.LayerCache): a focus scan
rasterises and shades a face square to the camera once or twice, not at every capture,
and renders what a render without kept layers would; a move across the line of sight or
a turn makes the layer afresh. Likewise the traced fields of curved faces and bores
(bodies.FieldCache)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rotcal.drivers.virtual import VirtualMachine, bodies, holes, load_scene, polygons, render
from rotcal.drivers.virtual.bodies import Patch
from rotcal.drivers.virtual.coverage import bounding_roi, coverage
from rotcal.drivers.virtual.optics import View
from rotcal.machine import Window
from tests.drivers.virtual.scenes import PAPER_ORIGIN, machine, scene_text

FACE_X = float(PAPER_ORIGIN[0] - 10.0)
EDGE_Y = float(PAPER_ORIGIN[1] + 20.0)
SCENES = Path(__file__).resolve().parents[3] / "programs" / "scenes"


def layers_made(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """A counter of the layers the renderer makes of patches it may keep (its one item)."""
    made = [0]
    make = render._layer

    def counted(patch: Patch, *args: Any) -> Any:
        made[0] += patch.key is not None
        return make(patch, *args)

    monkeypatch.setattr(render, "_layer", counted)
    return made


def assert_renders_as_without_kept_layers(vm: VirtualMachine,
                                          monkeypatch: pytest.MonkeyPatch) -> None:
    kept = vm.camera._radiance()
    with monkeypatch.context() as patch:
        patch.setattr(vm.camera, "_layers", None)
        fresh = vm.camera._radiance()
    # a kept face's texture was sampled over another ROI: the same to 1e-4 of its RMS
    assert float(np.abs(kept - fresh).max()) < 1e-5


def test_a_focus_scan_makes_the_face_once_and_renders_as_without_it(
        monkeypatch: pytest.MonkeyPatch) -> None:
    small = "[camera]\nwidth_px = 320\nheight_px = 240\n"  # full-resolution pixels
    vm = machine(scene_text(errors=True, extra=small), decimation=1)
    vm.axes.move_to({"X": FACE_X - 0.4, "Y": EDGE_Y - 0.5, "Z": float(PAPER_ORIGIN[2] + 15)})
    made = layers_made(monkeypatch)
    for dx in np.linspace(-0.4, 0.4, 9):  # the blur's reach shrinks, then grows
        vm.axes.move_to({"X": FACE_X + float(dx)})
        assert_renders_as_without_kept_layers(vm, monkeypatch)
    kept_only = made[0] - 9  # each check made one frame without kept layers
    assert 1 <= kept_only <= 2  # the first ROI asked, then the whole face within reach


def test_a_move_across_the_view_or_a_turn_makes_the_layer_afresh(
        monkeypatch: pytest.MonkeyPatch) -> None:
    vm = machine(scene_text(errors=True))
    vm.axes.move_to({"X": FACE_X, "Y": EDGE_Y - 0.5, "Z": float(PAPER_ORIGIN[2] + 15)})
    vm.camera.capture()
    made = layers_made(monkeypatch)
    vm.axes.move_to({"Y": EDGE_Y - 0.5 + 0.0005})
    vm.camera.capture()
    assert made[0] == 1
    vm.table.rotate_to(0.001)
    vm.camera.capture()
    assert made[0] == 2
    assert_renders_as_without_kept_layers(vm, monkeypatch)


H3_POSE = {"X": 202.652, "Y": 279.237, "Z": 1.7195}  # measure_holes' blade at its hole H3
H3_TABLE_DEG = 70.00122913045558


def fields_traced(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """A counter of the curved surfaces and bores traced (the fields a focus scan keeps)."""
    made = [0]

    def counted(make: Any) -> Any:
        def call(*args: Any) -> Any:
            made[0] += 1
            return make(*args)
        return call

    monkeypatch.setattr(bodies.Cylinder, "_surface", counted(bodies.Cylinder._surface))
    monkeypatch.setattr(holes._BoreView, "_trace", counted(holes._BoreView._trace))
    return made


def test_a_focus_scan_over_the_drilled_blade_traces_it_once_and_renders_as_afresh(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The blade's surface and its bores are traced from fixed planes, so a focus scan
    keeps them (bodies.FieldCache) and only moves their defocus: every frame is the one a
    render without kept layers or fields makes, bit for bit; a move across the line of
    sight traces them afresh."""
    vm = VirtualMachine(load_scene(SCENES / "measure_holes.toml"), decimation=8)
    vm.table.rotate_to(H3_TABLE_DEG)
    vm.axes.move_to(H3_POSE)
    made = fields_traced(monkeypatch)
    vm.camera._radiance()
    first = made[0]
    assert first >= 2  # the blade and the bore of H3 at least
    for dx in (-0.25, -0.1, 0.0, 0.05, 1.0):
        vm.axes.move_to({"X": H3_POSE["X"] + dx})
        before = made[0]
        kept = vm.camera._radiance()
        assert made[0] == before  # nothing traced again
        with monkeypatch.context() as patch:
            patch.setattr(vm.camera, "_layers", None)
            assert np.array_equal(kept, vm.camera._radiance())
    before = made[0]
    vm.axes.move_to({"Y": H3_POSE["Y"] + 0.0005})
    vm.camera._radiance()
    assert made[0] == before + first


def test_the_windows_of_a_pose_share_the_blade_s_traced_fields(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The bodies' patches are made in the whole sensor's view (render._sensor_view), so
    a strip and a band window of the pose traced for the whole frame trace nothing again,
    and their pixels are the whole frame's there (to float rounding: their blur levels are
    cut at the window's reach)."""
    vm = VirtualMachine(load_scene(SCENES / "measure_holes.toml"), decimation=8)
    vm.table.rotate_to(H3_TABLE_DEG)
    vm.axes.move_to(H3_POSE)
    made = fields_traced(monkeypatch)
    rows, columns = vm.camera.shape
    full = vm.camera._radiance()
    traced = made[0]
    for u0, v0, width, height in ((95, 0, 66, rows), (111, 0, 34, 23)):
        part = vm.camera._radiance(Window(u0, v0, width, height, (rows, columns)))
        assert made[0] == traced
        assert np.abs(part - full[v0:v0 + height, u0:u0 + width]).max() <= 2e-6


def blade_at_h3(defocus_mm: float) -> tuple[VirtualMachine, View, holes.Drilled,
                                             polygons.Polygon]:
    """The blade at H3, `defocus_mm` off along X (4×): the machine, the whole sensor's
    view, the drilled body and its part within the blur's reach."""
    vm = VirtualMachine(load_scene(SCENES / "measure_holes.toml"), decimation=4)
    vm.table.rotate_to(H3_TABLE_DEG)
    vm.axes.move_to({**H3_POSE, "X": H3_POSE["X"] + defocus_mm})
    rows, columns = vm.camera.shape
    optics = vm.camera._optics
    x, y, z = vm.axes._true_position_mm()
    view = View((float(x), float(y), float(z)), optics.true_pixel_mm, optics.roll_rad,
                columns, rows, (0, 0), (rows, columns))
    blade = next(b for b in vm.camera._world.bodies(vm.table._true_angle_deg())
                 if isinstance(b, holes.Drilled))
    return vm, view, blade, bodies.within_reach(blade.silhouette(view), view, optics.blur)


def test_a_drilled_tube_s_levels_add_up_to_its_surface_less_the_mouths() -> None:
    """The drilled tube's levels weight one kept (L − B) · coverage of the visible side
    less the mouths (Cylinder.patches with cut-outs): laid together, the levels are that
    surface exactly, with no seam where a level's strip cuts a pixel (each level's own
    coverage left the pixels on its strips' edges up to 7e-4 of full well short here),
    and nothing inside the mouths."""
    vm, view, blade, visible = blade_at_h3(-0.3)
    optics, light = vm.camera._optics, vm.camera._lighting
    box = bounding_roi(visible)  # every patch lies inside: the levels laid there
    laid = np.zeros(box.shape)
    patches = blade.patches(view, optics.blur, light, visible)
    side = [p for p in patches if p.aperture is None]  # the tube's, not the bores'
    mouths = side[0].cutouts
    for p in side:
        roi = bounding_roi(p.polygon)
        laid += render._cut(render._layer(p, [p.polygon], roi, light.backlight, False), roi,
                            box)
    cov = coverage(visible, box).astype(np.float64)
    for m in mouths:
        cov -= coverage(m, box)
    shade = side[0].shade(box)
    surface = (shade - light.backlight) * np.maximum(cov, 0.0)
    assert mouths and float(np.abs(laid - surface).max()) < 1e-6


def test_a_bore_level_s_box_bounded_by_its_mouth_is_its_kept_layer() -> None:
    """A bore's blur level is a box round its pixels (holes._BoreView: a 4-vertex polygon,
    clipped at no cost), seen through its mouth (`Patch.aperture`). When something hides
    it, the renderer bounds the box's pieces by the mouth and rasterises them: the layer
    is then the one the kept coverage · (L − B) gives, within float32 rounding."""
    vm, view, blade, visible = blade_at_h3(0.0)
    optics, light = vm.camera._optics, vm.camera._lighting
    levels = [p for p in blade.patches(view, optics.blur, light, visible)
              if p.aperture is not None]
    assert len(levels) >= 5 and all(len(p.polygon) == 4 for p in levels)
    for p in levels:
        assert p.aperture is not None
        roi = bounding_roi(p.polygon)
        kept = render._layer(p, [p.polygon], roi, light.backlight, False)
        bounded = [polygons.intersect(p.polygon, p.aperture[0])]
        drawn = render._layer(p, bounded, roi, light.backlight, True)
        assert float(np.abs(kept - drawn).max()) < 1e-6
