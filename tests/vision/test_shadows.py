"""Shadows: the dark share and centroid of a blurred silhouette, however out of focus."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.vision import Region, VisionError, measure_shadow

SHAPE = (240, 320)  # rows, columns


def _bar(left_px: float, right_px: float, blur_px: float, seed: int,
         dtype: type = np.uint16) -> np.ndarray:
    """A dark vertical bar between columns `left_px` and `right_px` (image coordinates,
    pixel centres at integers) on a bright field, blurred by a Gaussian of `blur_px`, with
    1 % noise: a backlit pin seen out of focus."""
    u = np.arange(SHAPE[1], dtype=float)
    phi = np.vectorize(lambda z: 0.5 * (1 + math.erf(z / math.sqrt(2))))
    covered = phi((u - left_px) / blur_px) - phi((u - right_px) / blur_px)
    level = 0.95 - 0.9 * covered
    rng = np.random.default_rng(seed)
    image = np.clip(level[None, :] + rng.normal(0, 0.01, SHAPE), 0, 1)
    top = float(np.iinfo(dtype).max)
    bar: np.ndarray = np.round(image * top).astype(dtype)
    return bar


@given(centre=st.floats(-60.0, 60.0), width=st.floats(60.0, 120.0),
       blur=st.floats(0.5, 12.0), seed=st.integers(0, 2**16))
def test_a_whole_blurred_bar_is_found_at_its_centre_with_its_width(
        centre: float, width: float, blur: float, seed: int) -> None:
    middle = (SHAPE[1] - 1) / 2
    image = _bar(middle + centre - width / 2, middle + centre + width / 2, blur, seed)
    found = measure_shadow(image)
    # the half-level crossings of a symmetric blur stay at the bar's sides
    assert found.u_px == pytest.approx(centre, abs=0.6)
    assert found.v_px == pytest.approx(0.0, abs=0.6)
    assert found.fraction == pytest.approx(width / SHAPE[1], abs=1.5 / SHAPE[1])
    assert found.pixels == round(found.fraction * image.size)


def test_the_centroid_is_from_the_image_centre_whatever_the_region() -> None:
    middle = (SHAPE[1] - 1) / 2
    image = _bar(middle + 20, middle + 60, 2.0, seed=1)
    whole = measure_shadow(image)
    part = measure_shadow(image, region=Region(100, 50, 320, 200))
    assert part.u_px == pytest.approx(whole.u_px, abs=0.3)
    assert part.v_px == pytest.approx(50 + 75 - (SHAPE[0] - 1) / 2, abs=0.6)
    assert part.fraction == pytest.approx(40 / 220, abs=2 / 220)


def test_a_bar_half_out_of_view_pulls_the_centroid_inward() -> None:
    image = _bar(SHAPE[1] - 30.0, SHAPE[1] + 30.0, 4.0, seed=2)
    found = measure_shadow(image)
    middle = (SHAPE[1] - 1) / 2
    assert found.u_px == pytest.approx(SHAPE[1] - 15.5 - middle, abs=1.0)


def test_a_bright_field_has_no_shadow() -> None:
    image = np.full(SHAPE, 240, dtype=np.uint8)
    found = measure_shadow(image)
    assert (found.fraction, found.u_px, found.v_px, found.pixels) == (0.0, 0.0, 0.0, 0)


def test_full_scale_can_be_given_for_fewer_bits_than_the_word() -> None:
    image = np.full(SHAPE, 3000, dtype=np.uint16)   # 12-bit pixels: 3000 of 4095 is bright
    assert measure_shadow(image, full_scale_level=4095).fraction == 0.0
    assert measure_shadow(image).fraction == 1.0     # of 65535 it is dark


def test_a_float_image_is_judged_against_its_own_maximum() -> None:
    image = np.full(SHAPE, 0.8)
    image[:, :80] = 0.3
    assert measure_shadow(image).fraction == pytest.approx(0.25)


def test_a_region_outside_the_image_is_an_error() -> None:
    with pytest.raises(VisionError, match="outside"):
        measure_shadow(np.zeros(SHAPE), region=Region(0, 0, 400, 10))
