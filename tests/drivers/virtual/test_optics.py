"""The lens model: NA from the depth of field, blur levels, projection."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual.optics import Blur, View, na_from_depth_of_field


def test_na_reproduces_the_depth_of_field() -> None:
    na = na_from_depth_of_field()
    assert math.isclose(0.55e-3 / na ** 2 + 1.15e-3 / na, 0.44, rel_tol=1e-12)
    assert 0.036 < na < 0.038


def test_blur_grows_away_from_focus_and_is_clamped() -> None:
    blur = Blur(0.0367, 0.55e-3, 0.06)
    sigmas = [blur.sigma_mm(d) for d in (0.0, 0.05, 0.22, 1.0, 10.0)]
    assert sigmas == sorted(sigmas)
    assert math.isclose(sigmas[0], 0.21 * 0.55e-3 / 0.0367)
    assert sigmas[-1] == 0.06
    assert blur.sigma_mm(-0.3) == blur.sigma_mm(0.3)


@given(st.floats(-5.0, 5.0), st.floats(0.0, 5.0))
def test_levels_cover_the_span(lo: float, width: float) -> None:
    blur = Blur(0.0367, 0.55e-3, 0.06)
    levels = blur.levels(lo, lo + width)
    assert levels == sorted(levels)
    if len(levels) > 1:
        assert levels[0] <= lo + 1e-12 or blur.sigma_mm(lo) == blur.max_sigma_mm
        assert levels[-1] >= lo + width - 1e-12 or blur.sigma_mm(lo + width) == 0.06


@given(st.floats(-1.0, 1.0), st.floats(-1.0, 1.0), st.floats(-0.01, 0.01))
def test_projection_follows_the_conventions(dy: float, dz: float, roll: float) -> None:
    view = View((200.0, 300.0, 10.0), 1.15e-3, roll, 2048, 1536)
    u, v = view.to_px(300.0 + dy, 10.0 + dz)
    back = view.plane_affine() @ np.array([u, v, 1.0])
    assert np.allclose(back, [300.0 + dy, 10.0 + dz], atol=1e-9)
    if roll == 0.0:  # y = Y − k(u − cu), z = Z − k(v − cv)
        assert math.isclose(u, 1023.5 - dy / 1.15e-3, abs_tol=1e-6)
        assert math.isclose(v, 767.5 - dz / 1.15e-3, abs_tol=1e-6)
