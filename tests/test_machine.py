"""The machine protocol's frame (the bits the camera gave, and their full scale, and the
window of the sensor it is) and the lens data a camera may offer."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.machine import (
    BIT_DEPTHS,
    NO_LENS_DATA,
    Frame,
    MachineError,
    Window,
    cut_to,
    lens_data,
    window_of_sensor,
)
from tests.fakes import FakeMachine
from tests.strategies import sensor_windows


@pytest.mark.parametrize(("bits", "dtype", "top"), [
    (8, np.uint8, 255), (10, np.uint16, 1023), (12, np.uint16, 4095), (16, np.uint16, 65535)])
def test_a_frame_s_full_scale_is_its_bits_top(bits: int, dtype: type, top: int) -> None:
    assert bits in BIT_DEPTHS
    assert Frame(np.zeros((2, 2), dtype), bits).full_scale == top


@pytest.mark.parametrize(("bits", "dtype"), [(11, np.uint16), (12, np.uint8), (0, np.uint8)])
def test_a_frame_cannot_have_bits_no_camera_gives(bits: int, dtype: type) -> None:
    with pytest.raises(ValueError, match=f"cannot have {bits} significant bits"):
        Frame(np.zeros((2, 2), dtype), bits)


def test_a_camera_without_lens_data_offers_none() -> None:
    camera = FakeMachine().camera
    assert lens_data(camera) is NO_LENS_DATA
    assert (NO_LENS_DATA.depth_of_field_mm, NO_LENS_DATA.in_focus_blur_px) == (None, None)


def test_a_camera_with_lens_data_offers_its_own() -> None:
    class Lensed(FakeMachine):
        depth_of_field_mm = 0.44
        in_focus_blur_px: float | None = None

    lens = lens_data(Lensed().camera)
    assert lens is not NO_LENS_DATA
    assert (lens.depth_of_field_mm, lens.in_focus_blur_px) == (0.44, None)


# -- windows (issue 20): the part of the sensor a frame is read out of ----------------------


@given(sensor_windows())
def test_a_window_inside_its_sensor_maps_its_pixels_to_the_sensor_s(
        drawn: tuple[tuple[int, int], tuple[int, int, int, int]]) -> None:
    sensor, (u0, v0, width, height) = drawn
    window = Window(u0, v0, width, height, sensor)
    assert window.shape == (height, width) and (window.u1, window.v1) == (u0 + width, v0 + height)
    assert window.to_sensor(0, 0) == (u0, v0)
    # the sensor's centre, seen from the window's pixels, is the sensor's own centre
    cu, cv = window.centre_px
    assert window.to_sensor(cu, cv) == ((sensor[1] - 1) / 2, (sensor[0] - 1) / 2)
    assert window.is_full == ((u0, v0, width, height) == (0, 0, sensor[1], sensor[0]))
    assert Window.full(sensor).shape == sensor


@given(sensor_windows(), st.sampled_from(["u0", "v0", "width", "height"]), st.integers(1, 9))
def test_a_window_reaching_outside_its_sensor_is_refused(
        drawn: tuple[tuple[int, int], tuple[int, int, int, int]], grown: str,
        by: int) -> None:
    sensor, (u0, v0, width, height) = drawn
    values = {"u0": u0, "v0": v0, "width": width, "height": height}
    rows, columns = sensor
    # past the far edge (an offset or a size too large), or before the near one
    values[grown] = {"u0": columns - width + by, "v0": rows - height + by,
                     "width": columns - u0 + by, "height": rows - v0 + by}[grown]
    with pytest.raises(ValueError, match="reaches outside the"):
        Window(**values, sensor=sensor)
    with pytest.raises(ValueError, match="empty or reaches outside"):
        Window(-by, v0, width, height, sensor)


def test_a_window_is_whole_pixels() -> None:
    with pytest.raises(ValueError, match="whole pixels"):
        Window(0, 0, 2.5, 2, (4, 4))  # type: ignore[arg-type]


@given(sensor_windows(max_side=300), st.sampled_from([4, 8, 16]))
def test_an_aligned_window_holds_the_window_on_the_step_s_grid(
        drawn: tuple[tuple[int, int], tuple[int, int, int, int]], step: int) -> None:
    sensor, (u0, v0, width, height) = drawn
    window = Window(u0, v0, width, height, sensor)
    aligned = window.aligned(step)
    assert aligned.u0 <= u0 and aligned.v0 <= v0
    assert aligned.u1 >= window.u1 and aligned.v1 >= window.v1
    assert aligned.u0 % step == 0 and aligned.v0 % step == 0
    assert aligned.u1 % step == 0 or aligned.u1 == sensor[1]
    assert aligned.v1 % step == 0 or aligned.v1 == sensor[0]
    assert aligned.u0 > u0 - step and aligned.u1 < window.u1 + step  # the least that does


@given(sensor_windows())
def test_a_whole_frame_cut_to_a_window_is_the_window_s_frame(
        drawn: tuple[tuple[int, int], tuple[int, int, int, int]]) -> None:
    sensor, (u0, v0, width, height) = drawn
    pixels = np.arange(sensor[0] * sensor[1], dtype=np.uint16).reshape(sensor) % 4096
    frame = Frame(pixels, 12, {"X": 1.0}, 30.0)
    assert frame.sensor_window == Window.full(sensor)
    window = Window(u0, v0, width, height, sensor)
    cut = cut_to(frame, window, "test camera")
    assert cut.window == window and cut.sensor_window == window
    assert np.array_equal(cut.pixels, pixels[v0:v0 + height, u0:u0 + width])
    assert (cut.bit_depth, dict(cut.readings_mm), cut.table_deg) == (12, {"X": 1.0}, 30.0)
    assert cut_to(frame, None, "test camera") is frame


def test_a_window_of_another_sensor_is_a_machine_error() -> None:
    frame = Frame(np.zeros((4, 6), np.uint8), 8)
    with pytest.raises(MachineError, match=r"test camera: cannot read a window of a 5 x 4 px "
                       r"sensor: its own is 6 x 4 px"):
        cut_to(frame, Window(0, 0, 2, 2, (4, 5)), "test camera")
    assert window_of_sensor(None, (4, 6), "test camera") == Window.full((4, 6))


def test_a_frame_s_pixels_are_its_window_s() -> None:
    with pytest.raises(ValueError, match="cannot be the window of 3 x 2 px"):
        Frame(np.zeros((2, 2), np.uint8), 8, window=Window(0, 0, 3, 2, (4, 4)))


def test_a_window_s_record_names_it_and_its_sensor() -> None:
    assert Window(8, 16, 32, 24, (48, 64)).record() == {
        "u0": 8, "v0": 16, "width": 32, "height": 24, "sensor": [64, 48]}
