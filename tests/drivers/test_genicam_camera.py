"""The GenICam camera: real GenTL buffers from genicam's simulated producer viky.cti (three
devices, 400 x 400 px RGBa8: a 20 px ball of the device's colour on white, no ExposureTime,
Gain or OffsetX), and the node-map logic on a fake node map that has what viky lacks."""

from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import genicam
import numpy as np
import pytest
from harvesters.core import Harvester
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.cameras import ImageOrientation
from rotcal.drivers.genicam_camera import (
    GENTL_PATH_VARIABLE,
    GenICamCamera,
    GenICamSettings,
    configure_features,
    device_span,
    grey_pixels,
    new_harvester,
    producer_files,
)
from rotcal.machine import Camera, MachineError, Window

VIKY = Path(genicam.__file__).parent / "viky.cti"
K_MM = 1.15e-3
WHITE = 255
RED_LUMA = 76  # 0.299 · 255 = 76.245, rounded


def test_viky_is_there() -> None:
    assert VIKY.is_file(), f"genicam's simulated producer is missing at {VIKY}"


@pytest.fixture
def open_camera() -> Iterator[Callable[..., GenICamCamera]]:
    """Open viky cameras; every one is closed after the test (viky serves a device once)."""
    cameras: list[GenICamCamera] = []

    def make(harvester: Any = None, **settings: Any) -> GenICamCamera:
        values: dict[str, Any] = {"cti": VIKY, "device": "VikyTL_DEV_red", "pixel_size_mm": K_MM}
        cameras.append(GenICamCamera(GenICamSettings(**(values | settings)),
                                     harvester=harvester))
        return cameras[-1]

    yield make
    for camera in cameras:
        camera.close()


def test_frames_from_viky_are_grey_with_their_bit_depth(
        open_camera: Callable[..., GenICamCamera]) -> None:
    camera = open_camera(colour_rule="luma")
    assert isinstance(camera, Camera)
    assert camera.shape == (400, 400)
    assert camera.pixel_size_mm == K_MM
    for _ in range(2):
        frame = camera.capture()
        assert frame.pixels.shape == (400, 400)
        assert frame.pixels.dtype == np.uint8
        assert frame.bit_depth == 8
        # white, and the red ball at its luma
        assert set(np.unique(frame.pixels).tolist()) == {RED_LUMA, WHITE}


def test_mono8_is_set_and_delivered(open_camera: Callable[..., GenICamCamera]) -> None:
    camera = open_camera(pixel_format="Mono8")  # no colour rule needed
    frame = camera.capture()
    assert frame.pixels.dtype == np.uint8 and frame.bit_depth == 8
    assert frame.pixels.shape == (400, 400)
    assert camera.describe()["pixel_format"] == "Mono8"
    assert camera.describe()["colour_rule"] is None
    assert camera.describe()["grey_conversion"].startswith("none: Mono8 is grey")


def test_a_format_the_device_lacks_names_what_it_offers(
        open_camera: Callable[..., GenICamCamera]) -> None:
    with pytest.raises(MachineError, match=r"does not offer PixelFormat Mono12; it offers "
                       r"RGBa8, Mono8"):
        open_camera(pixel_format="Mono12")


@pytest.mark.parametrize(("rule", "ball"), [("red", WHITE), ("green", 0), ("blue", 0),
                                            ("luma", RED_LUMA)])
def test_the_colour_rule_picks_a_channel_or_the_luma(
        open_camera: Callable[..., GenICamCamera], rule: str, ball: int) -> None:
    camera = open_camera(colour_rule=rule)
    pixels = camera.capture().pixels
    assert set(np.unique(pixels).tolist()) == {ball, WHITE}  # white, and the red ball
    description = camera.describe()
    assert description["colour_rule"] == rule
    assert description["pixel_format"] == "RGBa8"
    assert ("ITU-R BT.601" in description["grey_conversion"]) == (rule == "luma")


def test_luma_against_a_real_rgba_buffer() -> None:
    """The conversion of one GenTL buffer, against BT.601's weights computed here in floats."""
    harvester = new_harvester([VIKY])
    try:
        acquirer = harvester.create(2)  # the blue device
        acquirer.start()
        with acquirer.fetch(timeout=2.0) as buffer:
            component = buffer.payload.components[0]
            data = np.array(component.data, copy=True)
            width, height, pixel_format = component.width, component.height, component.data_format
        acquirer.stop()
    finally:
        harvester.reset()
    assert pixel_format == "RGBa8"
    rgba = data.reshape(height, width, 4).astype(float)
    expected = 0.299 * rgba[:, :, 0] + 0.587 * rgba[:, :, 1] + 0.114 * rgba[:, :, 2]
    grey, depth = grey_pixels(data, width, height, pixel_format, "luma", "viky")
    assert depth == 8 and grey.shape == (height, width)
    assert np.abs(grey - expected).max() <= 0.5 + 1e-9
    assert (grey != WHITE).any()  # the ball is in the buffer: the comparison covers it
    green, _ = grey_pixels(data, width, height, pixel_format, "green", "viky")
    assert np.array_equal(green, data.reshape(height, width, 4)[:, :, 1])


def test_a_colour_format_without_a_rule_is_an_error_naming_format_and_setting(
        open_camera: Callable[..., GenICamCamera]) -> None:
    with pytest.raises(MachineError, match=r"delivers RGBa8, a colour format, and no "
                       r"colour_rule") as caught:
        open_camera()
    assert "colour_rule" in caught.value.hint and "luma" in caught.value.hint


def test_a_frame_not_within_the_bound_is_an_error_naming_device_and_bound(
        open_camera: Callable[..., GenICamCamera]) -> None:
    camera = open_camera(colour_rule="luma", frame_timeout_s=0.005)  # viky: 20 frames/s
    t0 = time.perf_counter()
    with pytest.raises(MachineError, match=r"delivered no frame within 0.005 s "
                       r"\(frame_timeout_s\)") as caught:
        camera.capture()
    assert time.perf_counter() - t0 < 0.5  # the bound, plus starting and stopping
    assert caught.value.device == "GenICam camera VikyTL_DEV_red"


def test_a_device_that_disappears_mid_run_is_an_error(
        open_camera: Callable[..., GenICamCamera]) -> None:
    harvester = Harvester()
    camera = open_camera(harvester=harvester, colour_rule="red")
    camera.capture()
    harvester.reset()  # the producer and its devices are gone
    with pytest.raises(MachineError, match="is no longer open") as caught:
        camera.capture()
    assert caught.value.device == "GenICam camera VikyTL_DEV_red"
    camera.close()  # still closes quietly


@pytest.mark.parametrize(("settings", "named"), [
    ({"exposure_us": 1000.0}, r"ExposureTime \(by exposure_us\)"),
    ({"gain_db": 6.0}, r"Gain \(by gain_db\)"),
    ({"roi": (0, 0, 200, 200)}, r"OffsetX \(by roi\), OffsetY \(by roi\)"),
])
def test_a_configured_feature_the_device_lacks_is_an_error_when_opened(
        open_camera: Callable[..., GenICamCamera], settings: dict[str, Any], named: str) -> None:
    with pytest.raises(MachineError, match=f"lacks features the configuration sets: {named}"):
        open_camera(colour_rule="luma", **settings)
    # the failed open released the device: it opens again at once
    assert open_camera(colour_rule="luma").capture().pixels.shape == (400, 400)


def test_unconfigured_features_are_left_alone(open_camera: Callable[..., GenICamCamera]) -> None:
    camera = open_camera(colour_rule="luma")
    description = camera.describe()
    assert description["exposure_us"] is None and description["exposure_us_requested"] is None
    assert description["gain_db"] is None
    assert description["roi"] == [None, None, 400, 400]
    assert camera.capture().pixels.shape == (400, 400)


@pytest.mark.parametrize(("device", "expected_id"), [
    ("VikyTL_DEV_green", "VikyTL_DEV_green"),  # by id
    ("2", "VikyTL_DEV_blue"),  # by serial number
    (0, "VikyTL_DEV_red"),  # by index
])
def test_a_device_is_chosen_by_id_serial_or_index(
        open_camera: Callable[..., GenICamCamera], device: str | int, expected_id: str) -> None:
    camera = open_camera(device=device, colour_rule="luma")
    assert camera.describe()["device"]["id"] == expected_id
    assert camera.describe()["device"]["model"] == "Viky"


@pytest.mark.parametrize(("device", "problem"), [
    ("VikyTL_DEV_purple", "no device 'VikyTL_DEV_purple'"),
    (3, "no device 3"),
    (None, "3 devices found and none chosen"),
])
def test_a_device_not_found_lists_the_devices_found(
        open_camera: Callable[..., GenICamCamera], device: str | int | None,
        problem: str) -> None:
    with pytest.raises(MachineError) as caught:
        open_camera(device=device, colour_rule="luma")
    message = str(caught.value)
    assert problem in message
    for index, colour in enumerate(("red", "green", "blue")):
        assert f"{index}: id 'VikyTL_DEV_{colour}', serial '{index}'" in message


def test_the_producer_comes_from_genicam_gentl64_path(
        monkeypatch: pytest.MonkeyPatch, tmp_path: Path,
        open_camera: Callable[..., GenICamCamera]) -> None:
    monkeypatch.setenv(GENTL_PATH_VARIABLE, os.pathsep.join((str(tmp_path), str(VIKY.parent))))
    assert producer_files(None) == [VIKY]
    camera = open_camera(cti=None, colour_rule="luma")
    assert camera.describe()["cti"] == [str(VIKY)]


def test_no_producer_says_what_to_set(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    monkeypatch.delenv(GENTL_PATH_VARIABLE, raising=False)
    with pytest.raises(MachineError, match="GENICAM_GENTL64_PATH is not set") as caught:
        producer_files(None)
    assert "cti in [camera.genicam]" in caught.value.hint
    monkeypatch.setenv(GENTL_PATH_VARIABLE, str(tmp_path))
    with pytest.raises(MachineError, match=f"GENICAM_GENTL64_PATH \\({tmp_path}\\) holds none"):
        producer_files(None)
    with pytest.raises(MachineError, match="is not a file"):
        producer_files(tmp_path / "vendor.cti")


def test_close_is_idempotent_and_a_closed_camera_captures_nothing(
        open_camera: Callable[..., GenICamCamera]) -> None:
    camera = open_camera(colour_rule="luma")
    camera.close()
    camera.close()
    with pytest.raises(MachineError, match="is no longer open"):
        camera.capture()
    # and the device is free again
    assert open_camera(colour_rule="luma").capture().bit_depth == 8


def test_orientation_and_description(open_camera: Callable[..., GenICamCamera]) -> None:
    camera = open_camera(colour_rule="green", orientation=ImageOrientation("+Z", "-Y"))
    description = camera.describe()
    assert (description["u_axis"], description["v_axis"]) == ("+Z", "-Y")
    assert description["driver"] == "genicam"
    assert description["bit_depth"] == 8 and description["full_scale"] == 255
    assert description["pixel_size_mm"] == K_MM
    assert description["device"] == {"id": "VikyTL_DEV_red", "serial": "0", "model": "Viky",
                                     "vendor": "Machine Vision Games Ltd.", "index": 0}
    assert camera.capture().pixels.shape == camera.shape == (400, 400)


@pytest.mark.parametrize(("settings", "wrong"), [
    ({"pixel_format": "BayerRG8"}, "pixel_format 'BayerRG8' is not one of"),
    ({"colour_rule": "cyan"}, "colour_rule 'cyan'"),
    ({"roi": (0, 0, 0, 10)}, "roi"),
    ({"roi": (-1, 0, 10, 10)}, "roi"),
    ({"device": -1}, "device -1"),
    ({"device": ""}, "device ''"),
    ({"frame_timeout_s": 0.0}, "frame_timeout_s"),
    ({"exposure_us": -5.0}, "exposure_us"),
    ({"pixel_size_mm": 0.0}, "pixel_size_mm"),
])
def test_bad_settings_are_refused(settings: dict[str, Any], wrong: str) -> None:
    with pytest.raises(ValueError, match=wrong.replace("(", r"\(").replace(")", r"\)")):
        GenICamSettings(**({"pixel_size_mm": K_MM} | settings))


# ---- grey pixels of the Mono formats ---------------------------------------------------------


@pytest.mark.parametrize(("pixel_format", "bits"), [("Mono8", 8), ("Mono10", 10),
                                                    ("Mono12", 12), ("Mono12p", 12),
                                                    ("Mono16", 16)])
def test_mono_formats_keep_their_full_scale(pixel_format: str, bits: int) -> None:
    dtype = np.uint8 if bits == 8 else np.uint16
    data = np.arange(6, dtype=dtype) * ((2**bits - 1) // 5)
    pixels, depth = grey_pixels(data, 3, 2, pixel_format, None, "camera")
    assert depth == bits
    assert pixels.shape == (2, 3) and pixels.dtype == dtype
    assert int(pixels.max()) == 2**bits - 1 - (2**bits - 1) % 5


def test_a_value_above_the_full_scale_is_an_error() -> None:
    data = np.array([0, 4095, 4096, 7], dtype=np.uint16)
    with pytest.raises(MachineError, match="4096 above Mono12's full scale 4095"):
        grey_pixels(data, 2, 2, "Mono12", None, "camera")


def test_a_buffer_of_the_wrong_size_or_format_is_an_error() -> None:
    with pytest.raises(MachineError, match="delivered 5 values for a 2 x 2 px Mono8 frame"):
        grey_pixels(np.zeros(5, dtype=np.uint8), 2, 2, "Mono8", None, "camera")
    with pytest.raises(MachineError, match="delivers BayerRG8, which this driver does not "
                       "convert"):
        grey_pixels(np.zeros(4, dtype=np.uint8), 2, 2, "BayerRG8", "luma", "camera")


def test_bgr_channels_are_read_in_their_order() -> None:
    bgr = np.array([[10, 20, 30], [200, 100, 0]], dtype=np.uint8)  # two pixels: B, G, R
    red, _ = grey_pixels(bgr.ravel(), 2, 1, "BGR8", "red", "camera")
    assert red.tolist() == [[30, 0]]
    luma, _ = grey_pixels(bgr.ravel(), 2, 1, "BGR8", "luma", "camera")
    # 0.299·30 + 0.587·20 + 0.114·10 = 21.85; 0.587·100 + 0.114·200 = 81.5 (half up)
    assert luma.tolist() == [[22, 82]]


# ---- the node-map logic on a node map that has what viky lacks -------------------------------


class FakeNode:
    """A GenApi-like node: `value` (checked on write as a device would), min/max/inc or
    symbolics; every write is logged in its node map."""

    def __init__(self, nodes: FakeNodeMap, name: str, value: Any) -> None:
        self._nodes, self._name, self._value = nodes, name, value
        self.locked = False

    @property
    def value(self) -> Any:
        return self._value

    @value.setter
    def value(self, value: Any) -> None:
        self._nodes.writes.append((self._name, value))
        if self.locked:
            raise ValueError(f"AccessException: {self._name} is not writable")
        self._value = self._accept(value)

    def _accept(self, value: Any) -> Any:
        return value


class FakeInteger(FakeNode):
    def __init__(self, nodes: FakeNodeMap, name: str, value: int, inc: int,
                 lowest: int, highest: Callable[[], int]) -> None:
        super().__init__(nodes, name, value)
        self.inc, self.min, self._highest = inc, lowest, highest

    @property
    def max(self) -> int:
        return self._highest()

    def _accept(self, value: Any) -> Any:
        if not self.min <= value <= self.max or (value - self.min) % self.inc:
            raise ValueError(f"OutOfRangeException: {self._name} {value}")
        return value


class FakeFloat(FakeNode):
    def __init__(self, nodes: FakeNodeMap, name: str, value: float, lowest: float,
                 highest: float, quantum: float, auto: str) -> None:
        super().__init__(nodes, name, value)
        self.min, self.max, self._quantum, self._auto = lowest, highest, quantum, auto

    def _accept(self, value: Any) -> Any:
        if getattr(self._nodes, self._auto).value != "Off":
            raise ValueError(f"AccessException: {self._name} is under {self._auto}")
        return round(value / self._quantum) * self._quantum  # the device's own steps


class FakeEnumeration(FakeNode):
    def __init__(self, nodes: FakeNodeMap, name: str, value: str,
                 symbolics: tuple[str, ...]) -> None:
        super().__init__(nodes, name, value)
        self.symbolics = symbolics

    def _accept(self, value: Any) -> Any:
        if value not in self.symbolics:
            raise ValueError(f"no entry {value}")
        return value


class FakeNodeMap:
    """A 2048 x 1536 px sensor: width and offset X in steps of 16 px, height and offset Y of
    2, each range bounded by the other (as SFNC devices do), exposure in 10 µs steps."""

    SENSOR = (2048, 1536)

    def __init__(self, roi: tuple[int, int, int, int] = (0, 0, 2048, 1536)) -> None:
        self.writes: list[tuple[str, Any]] = []
        offset_x, offset_y, width, height = roi
        sensor_w, sensor_h = self.SENSOR
        self.OffsetX = FakeInteger(self, "OffsetX", offset_x, 16, 0,
                                   lambda: sensor_w - int(self.Width.value))
        self.OffsetY = FakeInteger(self, "OffsetY", offset_y, 2, 0,
                                   lambda: sensor_h - int(self.Height.value))
        self.Width = FakeInteger(self, "Width", width, 16, 16,
                                 lambda: sensor_w - int(self.OffsetX.value))
        self.Height = FakeInteger(self, "Height", height, 2, 2,
                                  lambda: sensor_h - int(self.OffsetY.value))
        self.PixelFormat = FakeEnumeration(self, "PixelFormat", "Mono8",
                                           ("Mono8", "Mono10", "Mono12", "Mono16"))
        self.ExposureAuto = FakeEnumeration(self, "ExposureAuto", "Continuous",
                                            ("Off", "Once", "Continuous"))
        self.GainAuto = FakeEnumeration(self, "GainAuto", "Off", ("Off", "Continuous"))
        self.ExposureTime = FakeFloat(self, "ExposureTime", 5000.0, 20.0, 1e6, 10.0,
                                      "ExposureAuto")
        self.Gain = FakeFloat(self, "Gain", 0.0, 0.0, 24.0, 0.1, "GainAuto")


def _settings(**values: Any) -> GenICamSettings:
    return GenICamSettings(pixel_size_mm=K_MM, **values)


def test_roi_is_set_offsets_first_and_read_back() -> None:
    # the current ROI sits at the far right: the full width only fits with OffsetX at 0 first
    nodes = FakeNodeMap(roi=(1024, 512, 1024, 1024))
    features = configure_features(nodes, _settings(roi=(0, 0, 2048, 1536)), "camera")
    assert (features.offset_x, features.offset_y, features.width, features.height) == (
        0, 0, 2048, 1536)
    assert nodes.writes[:2] == [("OffsetX", 0), ("OffsetY", 0)]
    features = configure_features(nodes, _settings(roi=(512, 256, 1024, 768)), "camera")
    assert (features.offset_x, features.offset_y, features.width, features.height) == (
        512, 256, 1024, 768)
    assert nodes.writes[-4:] == [("Width", 1024), ("Height", 768), ("OffsetX", 512),
                                 ("OffsetY", 256)]


@pytest.mark.parametrize(("roi", "message"), [
    ((0, 0, 1000, 768), r"cannot take Width 1000 px: it takes 16 to 2048 px in steps of 16"),
    ((1100, 0, 1024, 768), r"cannot take OffsetX 1100 px: it takes 0 to 1024 px in steps "
     r"of 16"),
    ((0, 0, 4096, 768), r"cannot take Width 4096 px: it takes 16 to 2048 px"),
])
def test_a_roi_the_device_does_not_take_exactly_is_an_error(
        roi: tuple[int, int, int, int], message: str) -> None:
    with pytest.raises(MachineError, match=message) as caught:
        configure_features(FakeNodeMap(), _settings(roi=roi), "camera")
    assert "the nearest it takes is" in caught.value.hint


def test_the_nearest_roi_value_is_suggested() -> None:
    with pytest.raises(MachineError) as caught:
        configure_features(FakeNodeMap(), _settings(roi=(0, 0, 1000, 768)), "camera")
    assert "the nearest it takes is 1008 px" in caught.value.hint


def test_exposure_turns_auto_off_and_records_what_the_device_applied() -> None:
    nodes = FakeNodeMap()
    features = configure_features(nodes, _settings(exposure_us=1234.0, gain_db=6.04), "camera")
    assert nodes.ExposureAuto.value == "Off"
    assert nodes.writes.index(("ExposureAuto", "Off")) < nodes.writes.index(
        ("ExposureTime", 1234.0))
    assert features.exposure_us == pytest.approx(1230.0)  # the device's 10 µs steps
    assert features.gain_db == pytest.approx(6.0)


@pytest.mark.parametrize(("settings", "message"), [
    ({"exposure_us": 5.0}, r"cannot take ExposureTime 5 µs: it takes 20 to 1e\+06 µs"),
    ({"gain_db": 30.0}, r"cannot take Gain 30 dB: it takes 0 to 24 dB"),
])
def test_exposure_or_gain_out_of_range_is_an_error_before_writing(
        settings: dict[str, Any], message: str) -> None:
    nodes = FakeNodeMap()
    with pytest.raises(MachineError, match=message):
        configure_features(nodes, _settings(**settings), "camera")
    assert all(name not in ("ExposureTime", "Gain") for name, _ in nodes.writes)


def test_pixel_format_is_set_and_read_back() -> None:
    nodes = FakeNodeMap()
    assert configure_features(nodes, _settings(pixel_format="Mono12"),
                              "camera").pixel_format == "Mono12"
    with pytest.raises(MachineError, match="does not offer PixelFormat Mono12p; it offers "
                       "Mono8, Mono10, Mono12, Mono16"):
        configure_features(nodes, _settings(pixel_format="Mono12p"), "camera")


def test_nothing_configured_writes_nothing() -> None:
    nodes = FakeNodeMap(roi=(16, 2, 1024, 768))
    features = configure_features(nodes, _settings(), "camera")
    assert nodes.writes == []
    assert features.exposure_us == 5000.0 and features.gain_db == 0.0
    assert (features.offset_x, features.offset_y, features.width, features.height) == (
        16, 2, 1024, 768)


def test_a_refused_write_names_the_feature_and_the_devices_reason() -> None:
    nodes = FakeNodeMap()
    nodes.Width.locked = True
    with pytest.raises(MachineError, match=r"refused Width = 1024: ValueError: "
                       r"AccessException: Width is not writable"):
        configure_features(nodes, _settings(roi=(0, 0, 1024, 768)), "camera")


def test_an_automatic_exposure_that_cannot_be_turned_off_is_an_error() -> None:
    nodes = FakeNodeMap()
    nodes.ExposureAuto.symbolics = ("Continuous",)
    with pytest.raises(MachineError, match="does not offer ExposureAuto Off; it offers "
                       "Continuous"):
        configure_features(nodes, _settings(exposure_us=1000.0), "camera")


def test_a_file_that_is_no_producer_offers_no_device(tmp_path: Path) -> None:
    bogus = tmp_path / "vendor.cti"
    bogus.write_bytes(b"not a shared library")
    with pytest.raises(MachineError, match="no device found; devices found: none") as caught:
        GenICamCamera(GenICamSettings(cti=bogus, pixel_size_mm=K_MM))
    assert ".cti is the camera vendor's producer" in caught.value.hint


# ---- windows (issue 20): OffsetX, OffsetY, Width, Height per capture --------------------------


def _device_size(camera: GenICamCamera) -> tuple[int, int]:
    node_map = camera._acquirer.remote_device.node_map  # what the device was set to
    return int(node_map.Width.value), int(node_map.Height.value)


def test_a_window_is_read_as_the_device_s_width_and_height_then_the_whole_frame_again(
        open_camera: Callable[..., GenICamCamera]) -> None:
    """viky has Width and Height (100..800 px, steps of 1) and no offsets: a window from the
    first column and row is read as it is; the next whole frame sets the whole size back."""
    camera = open_camera(colour_rule="luma")
    window = Window(0, 0, 240, 130, camera.shape)
    frame = camera.capture(window)
    assert frame.window == window and frame.pixels.shape == (130, 240)
    assert _device_size(camera) == (240, 130)
    assert set(np.unique(frame.pixels).tolist()) <= {RED_LUMA, WHITE}
    whole = camera.capture()
    assert whole.window is None and whole.pixels.shape == (400, 400)
    assert _device_size(camera) == (400, 400)


def test_a_window_the_device_cannot_offset_is_cut_out_of_what_it_reads(
        open_camera: Callable[..., GenICamCamera]) -> None:
    """No OffsetX, OffsetY on viky: the device reads from its first column and row to the
    window's far edges, and the window is cut out of that; its minimum width (100 px) holds
    for a narrower window."""
    camera = open_camera(colour_rule="luma")
    frame = camera.capture(Window(150, 60, 50, 40, camera.shape))
    assert frame.pixels.shape == (40, 50)
    assert _device_size(camera) == (200, 100)
    with pytest.raises(MachineError, match=r"cannot read a window of a 800 x 800 px sensor"):
        camera.capture(Window(0, 0, 10, 10, (800, 800)))


def test_a_window_of_a_turned_camera_is_the_raw_window_turned(
        open_camera: Callable[..., GenICamCamera]) -> None:
    """u along +Z, v along −Y: the frame is the raw image transposed, its rows flipped. The
    frame's bottom 120 rows are the raw first 120 columns, its first 200 columns the raw
    first 200 rows: the device reads 120 px wide, 200 high, from its first pixel."""
    camera = open_camera(colour_rule="luma", orientation=ImageOrientation("+Z", "-Y"))
    frame = camera.capture(Window(0, 280, 200, 120, camera.shape))
    assert frame.pixels.shape == (120, 200)
    assert _device_size(camera) == (120, 200)


@given(st.integers(0, 40), st.integers(1, 40), st.integers(0, 3), st.integers(1, 16),
       st.integers(1, 16), st.booleans())
def test_a_device_span_holds_the_window_in_the_device_s_steps(
        start: int, length: int, first_steps: int, offset_step: int, size_step: int,
        has_offset: bool) -> None:
    """Within a configured span [first, end) that holds [start, stop), on the offset's and
    size's grids (both from 0; a size of at least its step), the least span holding
    [start, stop); or, where none fits, the configured span itself."""
    first = first_steps * offset_step
    start, stop = first + start, first + start + length
    end = first + 80 + 8 * offset_step * size_step
    offset = (0, offset_step) if has_offset else None
    begin, size = device_span(start, stop, (first, end), offset, (size_step, size_step))
    assert first <= begin <= start and stop <= begin + size <= end
    if (begin, size) != (first, end - first):
        assert size % size_step == 0 and (not has_offset or begin % offset_step == 0)
        assert size - size_step < stop - begin  # the least that holds it
        assert not has_offset or begin + offset_step > start
    if not has_offset:
        assert begin == first


def test_a_device_span_past_the_frame_is_the_frame() -> None:
    # width steps of 16 from 16: [1000, 1030) needs 32 px from 992, past the end 1010
    assert device_span(1000, 1030, (0, 1010), (0, 16), (16, 16)) == (0, 1010)
    assert device_span(100, 130, (0, 2048), (0, 16), (16, 16)) == (96, 48)
