"""Reading images from files, and the grey-level scale of an array.

Images are 8- or 16-bit greyscale PNG/TIFF (conventions.md); colour input is converted to
grey with the ITU-R BT.601 weights (OpenCV's), keeping the bit depth. A float image (a
32-bit TIFF) is accepted as it is. A 16-bit file may hold fewer significant bits (a Mono12
camera's frame stops at 4095): a PNG may say so in its sBIT chunk (`stated_bits`), and
`check_bits` refuses a pixel above the top of the bits a caller takes.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.pngbits import PngError, read_significant_bits
from rotcal.vision.types import Region, VisionError


def read_grey(path: str | Path) -> npt.NDArray[Any]:
    """The image at `path` as a 2-D greyscale array of its own dtype (uint8, uint16, float32).

    Raises VisionError when the file is missing or is not an image OpenCV can decode.
    """
    file = Path(path)
    if not file.is_file():
        raise VisionError(f"no image file {str(file)!r}")
    image = cv2.imread(str(file), cv2.IMREAD_UNCHANGED)
    if image is None:
        raise VisionError(f"cannot read {str(file)!r} as an image (PNG or TIFF expected)")
    if image.ndim == 3:
        channels = image.shape[2]
        if channels == 1:
            image = image[:, :, 0]
        elif channels == 3:
            image = cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        elif channels == 4:
            image = cv2.cvtColor(image, cv2.COLOR_BGRA2GRAY)
        else:
            raise VisionError(f"{str(file)!r} has {channels} channels; grey or colour expected")
    if image.dtype not in (np.uint8, np.uint16, np.float32, np.float64):
        raise VisionError(f"{str(file)!r} has pixels of type {image.dtype}; 8/16-bit expected")
    return np.ascontiguousarray(image)


def full_scale(image: npt.NDArray[Any]) -> float:
    """The grey level that counts as full scale: the dtype's maximum for an integer image,
    the image's own maximum for a float image (1.0 if it has no positive pixel)."""
    if np.issubdtype(image.dtype, np.integer):
        return float(np.iinfo(image.dtype).max)
    peak = float(np.max(image)) if image.size else 0.0
    return peak if peak > 0 and np.isfinite(peak) else 1.0


def container_bits(image: npt.NDArray[Any]) -> int | None:
    """The bits of an integer image's pixel type (8 for uint8, 16 for uint16); None for a
    float image."""
    if np.issubdtype(image.dtype, np.integer):
        return 8 * image.dtype.itemsize
    return None


def stated_bits(path: str | Path) -> int | None:
    """The significant bits the image file at `path` states: a PNG's sBIT chunk; None when
    it states none (no sBIT, or a TIFF, whose BitsPerSample is the container's)."""
    try:
        return read_significant_bits(path)
    except PngError as exc:
        raise VisionError(f"{str(path)!r}: {exc}") from None
    except OSError as exc:
        raise VisionError(f"cannot read {str(path)!r}: {exc.strerror}") from None


def check_bits(image: npt.NDArray[Any], bits: int, said_by: str) -> None:
    """VisionError unless `image` is an integer image with room for `bits` and no pixel
    above 2^bits − 1; `said_by` names where the bits came from, for the message."""
    container = container_bits(image)
    if container is None:
        raise VisionError(f"{said_by} gives {bits} significant bits, but the pixels are "
                          f"{image.dtype}, not 8- or 16-bit integers")
    if bits > container:
        raise VisionError(f"{said_by} gives {bits} significant bits, more than the "
                          f"{container} bits of the pixels")
    top = int(np.max(image)) if image.size else 0
    if top > 2**bits - 1:
        raise VisionError(f"{said_by} gives {bits} significant bits (full scale "
                          f"{2**bits - 1}), but a pixel is {top}")


def scale_words(level: float) -> str:
    """A full scale in words, for a message: "full scale 4095, 12-bit", or for a level
    that is no whole number of bits (a float image's maximum) "full scale 0.873"."""
    bits = math.log2(level + 1) if level > 0 else 0.0
    if bits.is_integer() and bits >= 1:
        return f"full scale {level:.0f}, {bits:.0f}-bit"
    return f"full scale {level:.4g}"


def integer_full_scale(image: npt.NDArray[Any]) -> float:
    """The dtype's maximum for an integer image, 1.0 for a float one (taken as it comes).

    Focus measures use this rather than `full_scale`: a float image's own maximum falls as
    it blurs, and dividing by it would bend the focus curve."""
    if np.issubdtype(image.dtype, np.integer):
        return float(np.iinfo(image.dtype).max)
    return 1.0


def as_grey_2d(image: npt.NDArray[Any], what: str) -> npt.NDArray[Any]:
    """Check that `image` is a non-empty 2-D numeric array; raise VisionError if not."""
    array = np.asarray(image)
    if array.ndim != 2 or array.size == 0:
        raise VisionError(f"{what}: a 2-D greyscale image expected, got shape {array.shape}")
    if not (np.issubdtype(array.dtype, np.integer) or np.issubdtype(array.dtype, np.floating)):
        raise VisionError(f"{what}: numeric pixels expected, got {array.dtype}")
    if np.issubdtype(array.dtype, np.floating) and not np.all(np.isfinite(array)):
        raise VisionError(f"{what}: the image holds NaN or infinite pixels")
    return array


def image_centre(image: npt.NDArray[Any]) -> tuple[float, float]:
    """The image centre ((W − 1)/2, (H − 1)/2), (u, v) px: where conventions.md measures
    offsets from, unless a caller gives another point (a window's sensor centre)."""
    rows, cols = image.shape[:2]
    return ((cols - 1) / 2.0, (rows - 1) / 2.0)


def crop(image: npt.NDArray[Any], region: Region | None, what: str) -> npt.NDArray[Any]:
    """The part of `image` inside `region` (all of it for None); VisionError if it is empty
    or reaches outside the image."""
    if region is None:
        return image
    rows, cols = image.shape[:2]
    if not (0 <= region.u0 < region.u1 <= cols and 0 <= region.v0 < region.v1 <= rows):
        raise VisionError(
            f"{what}: region u {region.u0}..{region.u1}, v {region.v0}..{region.v1} is empty "
            f"or outside the {cols} x {rows} image"
        )
    return image[region.v0 : region.v1, region.u0 : region.u1]
