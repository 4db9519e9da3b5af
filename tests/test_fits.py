"""The least-squares fits: exact on noiseless data, honest uncertainties on noisy data."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.fits import FitError, fit_axis, fit_circle, fit_line

finite = st.floats(-1e3, 1e3, allow_nan=False)


@given(a=finite, b=st.floats(-50, 50), x0=st.floats(-300, 300), n=st.integers(3, 30))
def test_a_noiseless_line_is_recovered_exactly(a: float, b: float, x0: float, n: int) -> None:
    xs = [x0 + 0.37 * i for i in range(n)]
    fit = fit_line(xs, [a + b * x for x in xs])
    assert fit.slope == pytest.approx(b, abs=1e-9 * (1 + abs(b)))
    assert fit.intercept == pytest.approx(a, abs=1e-7 * (1 + abs(a) + abs(b * x0)))
    assert fit.residual_rms < 1e-7 * (1 + abs(a) + abs(b) * (abs(x0) + n))
    assert fit.n == n


@given(seed=st.integers(0, 2**32 - 1))
def test_the_slope_uncertainty_covers_the_error_as_often_as_it_should(seed: int) -> None:
    """Over 200 noisy lines, |slope error| ≤ 2·u_slope about 95 % of the time."""
    rng = np.random.default_rng(seed)
    xs = np.linspace(-1.0, 1.0, 21)
    hits = 0
    ratios = []
    for _ in range(200):
        fit = fit_line(list(xs), list(2.0 + 0.5 * xs + rng.normal(0.0, 0.01, xs.size)))
        hits += abs(fit.slope - 0.5) <= 2 * fit.u_slope
        ratios.append(fit.u_slope / (0.01 / math.sqrt(float(xs @ xs))))
    assert 0.85 <= hits / 200 <= 0.995  # t with 19 degrees of freedom: 0.94
    assert 0.9 < float(np.mean(ratios)) < 1.1  # u_slope estimates σ/√Sxx


@given(cx=st.floats(-300, 300), cy=st.floats(-300, 300), r=st.floats(0.5, 100),
       start=st.floats(0, 2 * math.pi), span=st.floats(math.pi / 2, 2 * math.pi),
       n=st.integers(3, 24))
def test_a_noiseless_circle_is_recovered_exactly(cx: float, cy: float, r: float, start: float,
                                                 span: float, n: int) -> None:
    phi = start + span * np.arange(n) / n
    fit = fit_circle(list(cx + r * np.cos(phi)), list(cy + r * np.sin(phi)))
    tol = 1e-9 * (abs(cx) + abs(cy) + r)
    assert fit.centre[0] == pytest.approx(cx, abs=tol)
    assert fit.centre[1] == pytest.approx(cy, abs=tol)
    assert fit.radius == pytest.approx(r, abs=tol)
    assert fit.max_residual <= tol


@given(seed=st.integers(0, 2**32 - 1))
def test_a_noisy_circle_is_refined_geometrically_with_sane_uncertainty(seed: int) -> None:
    """Noise σ on a full circle of 10 points: the centre is off by about σ·√(2/n) per axis,
    which u_centre states; the residual RMS is about σ·√((n − 3)/n)."""
    rng = np.random.default_rng(seed)
    phi = 2 * math.pi * np.arange(10) / 10
    sigma = 0.001
    errors, u = [], []
    for _ in range(100):
        x = 204.8 + 12.5 * np.cos(phi) + rng.normal(0, sigma, 10)
        y = 278.5 + 12.5 * np.sin(phi) + rng.normal(0, sigma, 10)
        fit = fit_circle(list(x), list(y))
        errors.append(fit.centre[0] - 204.8)
        u.append(fit.u_centre[0])
        assert fit.residual_rms < 4 * sigma
    spread = float(np.std(errors))
    assert spread == pytest.approx(sigma * math.sqrt(2 / 10), rel=0.3)
    assert float(np.mean(u)) == pytest.approx(spread, rel=0.35)


@given(o=st.tuples(finite, finite, finite),
       d=st.tuples(st.floats(-0.5, 0.5), st.floats(-0.5, 0.5), st.floats(0.5, 1)),
       n=st.integers(2, 10))
def test_a_noiseless_axis_is_recovered_exactly(o: tuple[float, float, float],
                                               d: tuple[float, float, float], n: int) -> None:
    unit = np.array(d) / np.linalg.norm(d)
    points = [tuple(np.array(o) + (3.0 * i - 5.0) * unit) for i in range(n)]
    fit = fit_axis(points)
    assert np.allclose(fit.direction, unit, atol=1e-9)
    assert fit.max_residual < 1e-9 * (1 + max(abs(c) for c in o))
    crossing = fit.point_at_z(o[2])
    assert np.allclose(crossing, o, atol=1e-8 * (1 + max(abs(c) for c in o)))


def test_the_axis_direction_points_up() -> None:
    fit = fit_axis([(0.0, 0.0, 10.0), (0.001, 0.0, 0.0)])
    assert fit.direction[2] > 0
    assert fit.direction[0] == pytest.approx(-1e-4, rel=1e-6)


@pytest.mark.parametrize(("call", "words"), [
    (lambda: fit_line([1.0, 2.0], [1.0, 2.0]), "at least 3"),
    (lambda: fit_line([1.0, 1.0, 1.0], [1.0, 2.0, 3.0]), "differ"),
    (lambda: fit_line([1.0, 2.0, 3.0], [1.0, 2.0]), "as many"),
    (lambda: fit_circle([0.0, 1.0, 2.0], [0.0, 1.0, 2.0]), "line"),
    (lambda: fit_circle([0.0, 1.0], [0.0, 1.0]), "at least 3"),
    (lambda: fit_axis([(1.0, 2.0, 3.0)]), "at least 2"),
    (lambda: fit_axis([(1.0, 2.0, 3.0), (1.0, 2.0, 3.0)]), "differ"),
    (lambda: fit_line([1.0, math.nan, 3.0], [1.0, 2.0, 3.0]), "finite"),
])
def test_data_that_cannot_determine_a_fit_is_refused_in_words(call: object, words: str) -> None:
    with pytest.raises(FitError, match=words):
        call()  # type: ignore[operator]
