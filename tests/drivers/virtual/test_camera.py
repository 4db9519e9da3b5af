"""The virtual camera's windows (issue 20): a window is rendered alone, its pixels the whole
frame's there, and takes the time its rows take."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotcal.drivers.virtual import VirtualMachine, load_scene
from rotcal.machine import MachineError, Window
from tests.drivers.virtual.scenes import PAPER_ORIGIN, machine, scene_text
from tests.strategies import windows_in

DECIMATION = 8  # 256 × 192 px: fast, and the same field of view
SCENES = Path(__file__).resolve().parents[3] / "programs" / "scenes"


def _at_front_face(vm: VirtualMachine, defocus_mm: float) -> None:
    """The block's front face `defocus_mm` from focus, its +Y edge in view."""
    vm.table.rotate_to(0.0)
    vm.axes.move_to({"X": float(PAPER_ORIGIN[0] - 10.0 + defocus_mm),
                     "Y": float(PAPER_ORIGIN[1] + 20.0), "Z": float(PAPER_ORIGIN[2] + 15.0)})


@pytest.fixture(scope="module")
def quiet() -> VirtualMachine:
    """Noise off (errors disabled): a frame is its radiance, rounded."""
    return machine(scene_text(), decimation=DECIMATION)


@settings(max_examples=10)
@given(windows_in(192, 256), st.sampled_from([0.0, 0.25]))
def test_a_window_is_the_whole_frame_s_crop(
        quiet: VirtualMachine, drawn: tuple[int, int, int, int], defocus_mm: float) -> None:
    """Near focus (the focus search's captures), to float rounding: the radiance within
    2e-6 of full well (the sums run in float32), the counts within one count of 4095."""
    u0, v0, width, height = drawn
    _at_front_face(quiet, defocus_mm)
    sensor = quiet.camera.shape
    window = Window(u0, v0, width, height, sensor)
    whole, part = quiet.camera.capture(), quiet.camera.capture(window)
    assert part.window == window and part.pixels.shape == (height, width)
    crop = whole.pixels[v0:v0 + height, u0:u0 + width].astype(np.int32)
    assert np.abs(part.pixels.astype(np.int32) - crop).max() <= 1
    radiance = quiet.camera._radiance(window)
    full = quiet.camera._radiance(Window.full(sensor))
    assert np.abs(radiance - full[v0:v0 + height, u0:u0 + width]).max() <= 2e-6


@pytest.mark.parametrize("defocus_mm", [0.0, -0.1, -0.25])
def test_a_window_of_a_curved_drilled_face_is_the_whole_frame_s_crop(defocus_mm: float) -> None:
    """measure_holes' blade where its focus band above the Ø1.2 mm hole H3 lies (in focus
    at X 202.652 mm): the tube's and the bore's blur levels are chosen over what the whole
    sensor sees, not the window, so the band is the whole frame's crop (chosen over the
    window, the band differed by 6e-4 and 1.2e-3 of full well 0.1 and 0.25 mm from focus,
    and its focus curve peaked 7-11 µm off at full resolution)."""
    vm = VirtualMachine(load_scene(SCENES / "measure_holes.toml"), decimation=DECIMATION)
    vm.table.rotate_to(70.00122913045558)
    vm.axes.move_to({"X": 202.652 + defocus_mm, "Y": 279.237, "Z": 1.7195})
    sensor = vm.camera.shape
    full = vm.camera._radiance(Window.full(sensor))
    band = vm.camera._radiance(Window(111, 0, 34, 23, sensor))
    assert np.abs(band - full[0:23, 111:145]).max() <= 2e-6


def test_a_window_far_from_focus_is_the_crop_within_the_coarse_blur_s_error(
        quiet: VirtualMachine) -> None:
    """Blur wider than 8 px is computed on a coarser grid anchored on the image rendered
    (render.py), so far from focus a window differs from the crop by that grid's
    interpolation: under 2e-4 of full well (0.8 of 4095 counts) at 3 mm."""
    _at_front_face(quiet, 3.0)
    sensor = quiet.camera.shape
    window = Window(40, 30, 128, 96, sensor)
    full = quiet.camera._radiance(Window.full(sensor))
    difference = quiet.camera._radiance(window) - full[30:126, 40:168]
    assert 0 < np.abs(difference).max() <= 2e-4


def test_a_window_of_another_sensor_is_refused_before_anything_is_rendered() -> None:
    vm = machine(scene_text(), decimation=DECIMATION)
    start = vm.clock_s()
    with pytest.raises(MachineError, match="virtual camera: cannot read a window of a"):
        vm.camera.capture(Window(0, 0, 8, 8, (1536, 2048)))
    assert vm.clock_s() == start


def test_a_window_s_frame_takes_its_rows_time() -> None:
    """5 ms exposure, then (rows + 46) × 5.98 µs (the IMX252's rows at 12 bits), or the
    link's share of 8 ms, the longer: the decimated sensor's rows stand for 8 each."""
    vm = machine(scene_text(), decimation=DECIMATION)
    rows, columns = vm.camera.shape
    cases = [(Window(0, 0, columns, 24, (rows, columns)), 24 * DECIMATION),  # the readout
             (Window(0, 0, 16, rows, (rows, columns)), rows * DECIMATION)]  # every row
    for window, sensor_rows in cases:
        start = vm.clock_s()
        vm.camera.capture(window)
        readout = (sensor_rows + 46) * 5.98e-6
        link = 0.008 * window.width * window.height / (rows * columns)
        assert math.isclose(vm.clock_s() - start, 0.005 + max(readout, link))
    assert math.isclose(vm.camera.capture_time_s(cases[0][0]), 0.005 + (192 + 46) * 5.98e-6)
