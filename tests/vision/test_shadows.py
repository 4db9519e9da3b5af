"""Shadows: the dark share and centroid of a blurred silhouette, however out of focus."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.vision import Region, VisionError, measure_shadow

SHAPE = (240, 320)  # rows, columns
MIDDLE_U = (SHAPE[1] - 1) / 2


def _bars(sides_px: list[tuple[float, float]], blur_px: float, seed: int,
          dtype: type = np.uint16) -> np.ndarray:
    """Dark vertical bars between the given columns (pixel centres at integers) on a bright
    field at 95 % of full scale, blurred by a Gaussian of `blur_px`, with 1 % noise: backlit
    pins seen out of focus. Float images are scaled 0..1."""
    u = np.arange(SHAPE[1], dtype=float)
    phi = np.vectorize(lambda z: 0.5 * (1 + math.erf(z / math.sqrt(2))))
    covered = sum(phi((u - left) / blur_px) - phi((u - right) / blur_px)
                  for left, right in sides_px)
    level = 0.95 - 0.9 * covered
    rng = np.random.default_rng(seed)
    image = np.clip(level[None, :] + rng.normal(0, 0.01, SHAPE), 0, 1)
    if np.issubdtype(dtype, np.floating):
        bars: np.ndarray = image.astype(dtype)
    else:
        bars = np.round(image * float(np.iinfo(dtype).max)).astype(dtype)
    return bars


@given(centre=st.floats(-60.0, 60.0), width=st.floats(60.0, 120.0),
       blur=st.floats(0.5, 12.0), seed=st.integers(0, 2**16),
       dtype=st.sampled_from([np.uint8, np.uint16, np.float64]))
def test_a_whole_blurred_bar_is_found_at_its_centre_with_its_width(
        centre: float, width: float, blur: float, seed: int, dtype: type) -> None:
    left, right = MIDDLE_U + centre - width / 2, MIDDLE_U + centre + width / 2
    found = measure_shadow(_bars([(left, right)], blur, seed, dtype))
    # the half-level crossings of a symmetric blur stay at the bar's sides: the dark columns
    # are those whose centres lie between them
    columns = math.floor(right) - math.ceil(left) + 1
    assert abs(found.pixels - columns * SHAPE[0]) <= 2 * SHAPE[0]
    assert found.fraction == pytest.approx(found.pixels / (SHAPE[0] * SHAPE[1]))
    assert found.u_px == pytest.approx(centre, abs=0.6)
    assert found.v_px == pytest.approx(0.0, abs=0.3)   # noise flips a few rim pixels


def test_the_centroid_is_from_the_image_centre_whatever_the_region() -> None:
    image = _bars([(MIDDLE_U + 20, MIDDLE_U + 60)], 2.0, seed=1)
    whole = measure_shadow(image)
    part = measure_shadow(image, region=Region(100, 50, 320, 200))
    assert part.u_px == pytest.approx(whole.u_px, abs=1e-9)
    # rows 50..199: their middle, 124.5, from the image's, 119.5
    assert part.v_px == pytest.approx(50 + (150 - 1) / 2 - (SHAPE[0] - 1) / 2, abs=1e-9)
    assert part.fraction == pytest.approx(40 / 220, abs=1 / 220)


def test_a_bar_half_out_of_view_pulls_the_centroid_inward() -> None:
    found = measure_shadow(_bars([(SHAPE[1] - 30.0, SHAPE[1] + 30.0)], 4.0, seed=2))
    # the columns in view, 290..319: their middle
    assert found.u_px == pytest.approx((290 + 319) / 2 - MIDDLE_U, abs=0.6)


def test_two_dark_things_in_view_give_their_joint_centroid() -> None:
    found = measure_shadow(_bars([(40.0, 80.0), (200.0, 280.0)], 2.0, seed=3))
    # 40 columns about 60, 80 about 240: one centroid between them, nearer the wider
    assert found.u_px == pytest.approx((40 * 60 + 80 * 240) / 120 - MIDDLE_U, abs=0.6)
    assert found.fraction == pytest.approx(120 / SHAPE[1], abs=2 / SHAPE[1])


def test_a_bright_field_has_no_shadow() -> None:
    image = np.full(SHAPE, 240, dtype=np.uint8)
    found = measure_shadow(image)
    assert (found.fraction, found.u_px, found.v_px, found.pixels) == (0.0, 0.0, 0.0, 0)


def test_a_backlight_under_half_of_full_scale_is_all_shadow() -> None:
    image = np.full(SHAPE, 100, dtype=np.uint8)
    assert measure_shadow(image).fraction == 1.0


def test_full_scale_can_be_given_for_fewer_bits_than_the_word() -> None:
    image = np.full(SHAPE, 3000, dtype=np.uint16)   # 12-bit pixels: 3000 of 4095 is bright
    assert measure_shadow(image, full_scale_level=4095).fraction == 0.0
    assert measure_shadow(image).fraction == 1.0     # of 65535 it is dark


def test_a_float_image_is_judged_against_its_own_maximum() -> None:
    image = np.full(SHAPE, 0.3)
    image[:, 80:] = 0.8
    assert measure_shadow(image).fraction == pytest.approx(0.25)
    assert measure_shadow(np.full(SHAPE, 0.3)).fraction == 0.0   # uniform: its own maximum


def test_a_region_outside_the_image_is_an_error() -> None:
    with pytest.raises(VisionError, match="outside"):
        measure_shadow(np.zeros(SHAPE), region=Region(0, 0, 400, 10))


def test_a_window_s_centroid_is_from_the_whole_image_s_centre_when_given() -> None:
    """A window of the image (issue 20), given the whole image's centre in its pixels: the
    centroid as the region of the whole image gives it."""
    image = _bars([(MIDDLE_U + 20, MIDDLE_U + 60)], 2.0, seed=1)
    rows, columns = SHAPE
    part = measure_shadow(image[50:200, 100:320],
                          centre=((columns - 1) / 2 - 100, (rows - 1) / 2 - 50))
    assert part == measure_shadow(image, region=Region(100, 50, 320, 200))
