"""The synthetic edge is exactly pixel-integrated: each row holds the right area."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.vision.synthetic import FocusScene, step_fraction


@given(offset=st.floats(-5, 5), angle=st.floats(-3, 3), blur=st.floats(0.5, 3.0))
def test_area_right_of_the_line_is_exact(offset: float, angle: float, blur: float) -> None:
    rows, cols = 9, 64
    frac = step_fraction((rows, cols), offset, angle, blur)
    # Row v covers v − ½..v + ½; the line's mean u over it is its u at v (it is straight).
    line_u = (cols - 1) / 2 + offset + np.tan(np.radians(angle)) * (np.arange(rows) - 4)
    assert frac.sum(axis=1) == pytest.approx((cols - 0.5) - line_u, abs=1e-9)
    assert np.all((frac >= -1e-12) & (frac <= 1 + 1e-12))


def test_defocus_blur_grows_by_root_two_at_the_depth_of_field() -> None:
    scene = FocusScene(focus_mm=5.0, shape=(8, 8))
    assert scene.blur_sigma_px(5.0) == pytest.approx(scene.sigma0_px)
    assert scene.blur_sigma_px(5.22) == pytest.approx(scene.sigma0_px * np.sqrt(2))
    assert scene.blur_sigma_px(4.78) == scene.blur_sigma_px(5.22)
