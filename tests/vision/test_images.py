"""Reading images: 8/16-bit PNG and TIFF, colour to grey, clear errors."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from rotcal.vision import VisionError, read_grey
from rotcal.vision.images import full_scale


@pytest.mark.parametrize("suffix", [".png", ".tif"])
@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_grey_images_round_trip(tmp_path: Path, suffix: str, dtype: type) -> None:
    ramp = np.arange(40 * 30).reshape(30, 40) * 37 % np.iinfo(dtype).max
    image: np.ndarray = ramp.astype(dtype)
    path = tmp_path / f"grey{suffix}"
    assert cv2.imwrite(str(path), image)
    read = read_grey(path)
    assert read.dtype == dtype and read.shape == (30, 40)
    assert np.array_equal(read, image)


def test_colour_becomes_grey(tmp_path: Path) -> None:
    colour = np.zeros((10, 12, 3), np.uint16)
    colour[..., 1] = 1000  # green only
    path = tmp_path / "colour.png"
    assert cv2.imwrite(str(path), colour)
    read = read_grey(path)
    assert read.shape == (10, 12) and read.dtype == np.uint16
    assert int(read[0, 0]) == pytest.approx(587, abs=1)  # BT.601 green weight 0.587


def test_missing_and_broken_files_are_vision_errors(tmp_path: Path) -> None:
    with pytest.raises(VisionError, match="no image file"):
        read_grey(tmp_path / "absent.png")
    broken = tmp_path / "broken.png"
    broken.write_text("not an image")
    with pytest.raises(VisionError, match="cannot read"):
        read_grey(broken)


def test_full_scale() -> None:
    assert full_scale(np.zeros((2, 2), np.uint8)) == 255
    assert full_scale(np.zeros((2, 2), np.uint16)) == 65535
    assert full_scale(np.array([[0.5, 2.0]])) == 2.0
    assert full_scale(np.zeros((2, 2))) == 1.0
