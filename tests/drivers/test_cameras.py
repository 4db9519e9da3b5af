"""Cameras: orientation into the conventions, greyscale, replay of a folder, OpenCV capture,
and the windows each reads."""

from __future__ import annotations

import struct
import zlib
from pathlib import Path

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.cameras import ImageOrientation, OpenCVCamera, ReplayCamera, to_grey
from rotcal.machine import Camera, MachineError, Window
from rotcal.pngbits import with_significant_bits
from rotcal.record import RunRecord
from tests.strategies import sensor_windows

ORIENTATIONS = [
    ImageOrientation(u, v)
    for u in ("+Y", "-Y", "+Z", "-Z")
    for v in ("+Y", "-Y", "+Z", "-Z")
    if u[1] != v[1]
]
K_MM = 1.15e-3


def source_pixel(orientation: ImageOrientation, y: float, z: float,
                 centre: tuple[float, float]) -> tuple[int, int]:
    """Where a point at (y, z) from the optical axis lies in the raw image: (row, column)."""
    along = {"+Y": y, "-Y": -y, "+Z": z, "-Z": -z}
    cv, cu = centre
    return round(cv + along[orientation.v_axis]), round(cu + along[orientation.u_axis])


@pytest.mark.parametrize("orientation", ORIENTATIONS, ids=lambda o: f"{o.u_axis}{o.v_axis}")
def test_orientation_puts_every_point_where_the_conventions_say(
    orientation: ImageOrientation,
) -> None:
    raw = np.arange(5 * 7, dtype=np.uint16).reshape(5, 7)
    out = orientation.apply(raw)
    assert out.shape == orientation.shape((5, 7))
    rows, columns = out.shape
    cv_out, cu_out = (rows - 1) / 2, (columns - 1) / 2
    for v in range(rows):
        for u in range(columns):
            # conventions: y = Y - k (u - cu), z = Z - k (v - cv); here in pixels from the centre
            y, z = -(u - cu_out), -(v - cv_out)
            assert out[v, u] == raw[source_pixel(orientation, y, z, (2.0, 3.0))]


def test_the_default_orientation_leaves_the_image_alone() -> None:
    raw = np.arange(12, dtype=np.uint8).reshape(3, 4)
    assert np.array_equal(ImageOrientation().apply(raw), raw)


@pytest.mark.parametrize(("u", "v"), [("+Y", "-Y"), ("X", "-Z"), ("-Z", "+Z")])
def test_bad_orientations_are_refused(u: str, v: str) -> None:
    with pytest.raises(ValueError):
        ImageOrientation(u, v)


@given(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))
def test_colour_becomes_the_standard_luma(b: int, g: int, r: int) -> None:
    image = np.empty((2, 3, 3), np.uint8)
    image[:] = (b, g, r)
    grey, depth = to_grey(image, "test")
    assert depth == 8
    assert grey.shape == (2, 3)
    assert abs(int(grey[0, 0]) - (0.114 * b + 0.587 * g + 0.299 * r)) <= 1


def test_images_neither_8_nor_16_bit_are_refused() -> None:
    with pytest.raises(MachineError, match="neither 8- nor 16-bit"):
        to_grey(np.zeros((2, 2), np.float32), "test")


def write_images(folder: Path, names_and_images: list[tuple[str, np.ndarray]]) -> None:
    folder.mkdir(exist_ok=True)
    for name, image in names_and_images:
        assert cv2.imwrite(str(folder / name), image)


def test_replay_serves_recorded_images_in_natural_order_then_stops(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    images = [rng.integers(0, 65535, (6, 8), dtype=np.uint16) for _ in range(3)]
    write_images(tmp_path, [("img10.tif", images[2]), ("img2.png", images[1]),
                            ("img1.png", images[0])])
    (tmp_path / "notes.txt").write_text("not an image")
    camera = ReplayCamera(tmp_path, pixel_size_mm=K_MM)
    assert isinstance(camera, Camera)
    assert camera.shape == (6, 8)
    assert camera.pixel_size_mm == K_MM
    for expected in images:
        frame = camera.capture()
        assert frame.bit_depth == 16
        assert np.array_equal(frame.pixels, expected)
    with pytest.raises(MachineError, match="all 3 recorded images have been served"):
        camera.capture()


def test_replay_reads_8_bit_colour_as_grey_and_can_loop(tmp_path: Path) -> None:
    colour = np.zeros((4, 5, 3), np.uint8)
    colour[:, :, 1] = 200  # green
    write_images(tmp_path, [("a.png", colour)])
    camera = ReplayCamera(tmp_path, pixel_size_mm=K_MM, loop=True)
    first, second = camera.capture(), camera.capture()
    assert first.bit_depth == 8
    assert first.pixels.shape == (4, 5)
    assert int(first.pixels[0, 0]) == round(0.587 * 200)
    assert np.array_equal(first.pixels, second.pixels)


def test_replay_takes_the_bits_a_recorded_frame_states(tmp_path: Path) -> None:
    """A Mono12 run's saved frames (16-bit PNGs stating 12 bits in sBIT) replay as 12-bit;
    a 16-bit file that states none, as 16-bit."""
    record = RunRecord(tmp_path / "run", {})
    mono12 = np.random.default_rng(5).integers(0, 4096, (6, 8), dtype=np.uint16)
    record.save_image(mono12, 12)
    record.save_image(mono12, 16)
    record.close()
    camera = ReplayCamera(tmp_path / "run" / "images", pixel_size_mm=K_MM)
    first, second = camera.capture(), camera.capture()
    assert (first.bit_depth, first.full_scale, second.bit_depth) == (12, 4095, 16)
    assert np.array_equal(first.pixels, mono12) and np.array_equal(second.pixels, mono12)
    write_images(tmp_path / "plain", [("a.png", mono12)])
    assert ReplayCamera(tmp_path / "plain", pixel_size_mm=K_MM).capture().bit_depth == 16


@pytest.mark.parametrize(("bits", "message"), [
    (12, r"states 12 significant bits \(sBIT, full scale 4095\) but holds a pixel of 4096"),
    (11, r"states 11 significant bits \(sBIT\); a frame has 8, 10, 12, 16"),
])
def test_replay_refuses_bits_a_frame_cannot_have(tmp_path: Path, bits: int,
                                                 message: str) -> None:
    ok, encoded = cv2.imencode(".png", np.full((4, 4), 4096, np.uint16))
    assert ok
    (tmp_path / "a.png").write_bytes(with_significant_bits(encoded.tobytes(), bits))
    with pytest.raises(MachineError, match=message):
        ReplayCamera(tmp_path, pixel_size_mm=K_MM).capture()


def test_replay_applies_the_orientation(tmp_path: Path) -> None:
    raw = np.arange(6, dtype=np.uint8).reshape(2, 3)
    write_images(tmp_path, [("a.png", raw)])
    camera = ReplayCamera(tmp_path, pixel_size_mm=K_MM, orientation=ImageOrientation("-Z", "-Y"))
    assert camera.shape == (3, 2)
    assert np.array_equal(camera.capture().pixels, raw.T)


def test_replay_refuses_an_image_of_another_shape(tmp_path: Path) -> None:
    write_images(tmp_path, [("1.png", np.zeros((4, 4), np.uint8)),
                            ("2.png", np.zeros((4, 5), np.uint8))])
    camera = ReplayCamera(tmp_path, pixel_size_mm=K_MM)
    camera.capture()
    with pytest.raises(MachineError, match=r"2\.png is 5x4 px"):
        camera.capture()


def test_replay_of_an_empty_folder_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(MachineError, match="holds no PNG or TIFF images"):
        ReplayCamera(tmp_path, pixel_size_mm=K_MM)


def write_video(path: Path, levels_bgr: list[tuple[int, int, int]]) -> None:
    # FFV1 is lossless, so the frames come back as written
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter.fourcc(*"FFV1"), 10, (16, 12), True)
    assert writer.isOpened(), "this OpenCV build cannot write FFV1 video"
    for level in levels_bgr:
        frame = np.empty((12, 16, 3), np.uint8)
        frame[:] = level
        frame[0, 0] = (255, 255, 255)  # a marker in the top-left corner
        writer.write(frame)
    writer.release()


def test_opencv_camera_reads_a_video_as_grey_frames(tmp_path: Path) -> None:
    video = tmp_path / "run.avi"
    levels = [(10, 20, 30), (100, 50, 0), (0, 0, 250)]
    write_video(video, levels)
    camera = OpenCVCamera(str(video), pixel_size_mm=K_MM)
    assert isinstance(camera, Camera)
    assert camera.shape == (12, 16)
    for b, g, r in levels:
        frame = camera.capture()
        assert frame.bit_depth == 8
        assert frame.pixels.shape == (12, 16)
        assert abs(int(frame.pixels[5, 5]) - (0.114 * b + 0.587 * g + 0.299 * r)) <= 1
        assert frame.pixels[0, 0] == 255
    with pytest.raises(MachineError, match="delivered no frame"):
        camera.capture()
    camera.close()


def test_opencv_camera_orients_its_frames(tmp_path: Path) -> None:
    video = tmp_path / "run.avi"
    write_video(video, [(0, 0, 0)])
    camera = OpenCVCamera(str(video), pixel_size_mm=K_MM,
                          orientation=ImageOrientation("+Y", "+Z"))
    frame = camera.capture()
    assert frame.pixels[-1, -1] == 255  # the marker, turned half a turn
    camera.close()


def test_an_exposure_the_backend_cannot_set_is_an_error(tmp_path: Path) -> None:
    video = tmp_path / "run.avi"
    write_video(video, [(0, 0, 0)])
    with pytest.raises(MachineError, match="does not set exposure"):
        OpenCVCamera(str(video), pixel_size_mm=K_MM, exposure=10.0)


def test_a_camera_that_cannot_open_is_an_error(tmp_path: Path) -> None:
    with pytest.raises(MachineError, match="cannot open"):
        OpenCVCamera(str(tmp_path / "missing.avi"), pixel_size_mm=K_MM)


def png_header_only(width: int, height: int) -> bytes:
    """A PNG that claims `width` x `height` pixels and holds almost none."""
    def chunk(kind: bytes, data: bytes) -> bytes:
        body = kind + data
        return struct.pack(">I", len(data)) + body + struct.pack(">I", zlib.crc32(body))

    header = struct.pack(">IIBBBBB", width, height, 8, 0, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header)
            + chunk(b"IDAT", zlib.compress(b"\x00" * 10)) + chunk(b"IEND", b""))


def test_an_image_opencv_refuses_to_decode_is_a_machine_error(tmp_path: Path) -> None:
    """10^10 claimed pixels: OpenCV raises its own cv2.error, which must not leak."""
    (tmp_path / "1.png").write_bytes(png_header_only(100_000, 100_000))
    with pytest.raises(MachineError, match=r"OpenCV failed to read 1\.png: pixels <="):
        ReplayCamera(tmp_path, pixel_size_mm=K_MM)


@pytest.mark.parametrize("source", [-1, 2**31, ""])
def test_a_source_that_names_no_camera_is_refused_before_opencv_sees_it(
        source: int | str) -> None:
    # a negative index crashes this OpenCV build (a segmentation fault); 2^31 is its cv2.error
    with pytest.raises(MachineError, match=r"device index must be from 0|names no camera"):
        OpenCVCamera(source, pixel_size_mm=K_MM)


# -- windows (issue 20) ------------------------------------------------------------------------


@given(st.sampled_from(ORIENTATIONS), sensor_windows(max_side=12))
def test_a_frame_s_window_is_the_raw_window_turned(
        orientation: ImageOrientation,
        drawn: tuple[tuple[int, int], tuple[int, int, int, int]]) -> None:
    """What a camera reads of its raw sensor for a window of its (turned) frame."""
    (rows, columns), (u0, v0, width, height) = drawn
    raw_shape = (columns, rows) if orientation.transposed else (rows, columns)
    raw = np.arange(rows * columns, dtype=np.uint16).reshape(raw_shape)
    window = Window(u0, v0, width, height, (rows, columns))
    part = orientation.raw_window(window)
    assert part.sensor == raw_shape
    assert np.array_equal(orientation.apply(raw)[v0:v0 + height, u0:u0 + width],
                          orientation.apply(raw[part.v0:part.v1, part.u0:part.u1]))


def test_replay_cuts_a_window_out_of_each_image(tmp_path: Path) -> None:
    raw = np.arange(20, dtype=np.uint8).reshape(4, 5)
    write_images(tmp_path, [("a.png", raw), ("b.png", raw + 100)])
    camera = ReplayCamera(tmp_path, pixel_size_mm=K_MM)
    window = Window(1, 2, 3, 2, camera.shape)
    frame = camera.capture(window)
    assert frame.window == window and np.array_equal(frame.pixels, raw[2:4, 1:4])
    with pytest.raises(MachineError, match="cannot read a window of a 4 x 5 px sensor"):
        camera.capture(Window(0, 0, 2, 2, (5, 4)))
    assert np.array_equal(camera.capture().pixels, raw + 100)  # the refusal used no image


def test_opencv_camera_cuts_a_window_out_of_its_frame(tmp_path: Path) -> None:
    video = tmp_path / "run.avi"
    write_video(video, [(0, 0, 0)])
    camera = OpenCVCamera(str(video), pixel_size_mm=K_MM)
    frame = camera.capture(Window(0, 0, 4, 3, camera.shape))
    assert frame.pixels.shape == (3, 4) and frame.pixels[0, 0] == 255  # the marker
    assert frame.window == Window(0, 0, 4, 3, (12, 16))
    camera.close()
