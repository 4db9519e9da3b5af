"""The focus-curve peak model: sub-step positions, and clear errors for curves without one."""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.vision import FocusError, fit_focus_peak, focus_peak

_CURVES = json.loads((Path(__file__).parent / "focus_curves.json").read_text("utf-8"))["curves"]


def _curve(x: np.ndarray, x0: float, w: float, p: float, floor: float) -> np.ndarray:
    result: np.ndarray = floor + (1.0 + ((x - x0) / w) ** 2) ** (-p)
    return result


@given(
    x0=st.floats(-0.3, 0.3),
    w=st.floats(0.15, 0.6),
    p=st.floats(1.0, 6.0),
    floor=st.floats(0.0, 0.2),
    step_per_width=st.floats(0.2, 0.5),
)
def test_model_curve_peak_is_found_far_below_the_step(
    x0: float, w: float, p: float, floor: float, step_per_width: float
) -> None:
    """(F1) itself, sampled at 0.2–0.5 of its Gaussian-like width w/√p, is fitted exactly."""
    x = np.arange(-1.0, 1.0 + 1e-9, step_per_width * w / np.sqrt(p))
    found = fit_focus_peak(x.tolist(), _curve(x, x0, w, p, floor).tolist())
    assert found.model == "lorentzian-power"
    assert found.position_mm == pytest.approx(x0, abs=1e-4)


@given(x0=st.floats(-0.2, 0.2), sigma=st.floats(0.1, 0.3), seed=st.integers(0, 1000))
def test_gaussian_curve_with_uneven_samples(x0: float, sigma: float, seed: int) -> None:
    """Another shape than the model's, sampled unevenly: still a small fraction of the step."""
    rng = np.random.default_rng(seed)
    x = np.sort(np.concatenate([np.linspace(-0.9, 0.9, 7), x0 + rng.uniform(-0.2, 0.2, 6)]))
    m = 0.05 + np.exp(-0.5 * ((x - x0) / sigma) ** 2)
    assert focus_peak(x.tolist(), m.tolist()) == pytest.approx(x0, abs=0.003)


def test_order_of_samples_does_not_matter() -> None:
    x = np.linspace(-1, 1, 11)
    m = _curve(x, 0.123, 0.3, 3.0, 0.05)
    order = np.random.default_rng(0).permutation(x.size)
    assert focus_peak(x[order].tolist(), m[order].tolist()) == pytest.approx(
        focus_peak(x.tolist(), m.tolist()), abs=1e-9)


def test_three_samples_use_the_gaussian_fallback() -> None:
    x = [-0.1, 0.0, 0.1]
    m = np.exp(-0.5 * ((np.array(x) - 0.02) / 0.1) ** 2).tolist()
    found = fit_focus_peak(x, m)
    assert found.model == "gaussian-3"
    assert found.position_mm == pytest.approx(0.02, abs=1e-9)


@pytest.mark.parametrize(
    ("x", "m", "message"),
    [
        ([0.0, 0.1, 0.2, 0.3], [1.0, 1.0, 1.0, 1.0], "flat"),
        ([0.0, 0.1, 0.2, 0.3], [4.0, 3.0, 2.0, 1.0], "lower end"),
        ([0.0, 0.1, 0.2, 0.3], [1.0, 2.0, 3.0, 4.0], "upper end"),
        ([0.0, 0.1], [1.0, 2.0], "at least 3"),
        ([0.0, 0.1, 0.1], [1.0, 2.0, 1.0], "share a position"),
        ([0.0, 0.1, 0.2], [1.0, float("nan"), 1.0], "finite"),
        ([0.0, 0.1, 0.2], [1.0, -2.0, 1.0], "negative"),
        ([0.0, 0.1, 0.2], [1.0, 2.0], "one length"),
        ([0.0, 0.1, 0.2], [0.0, 0.0, 0.0], "flat"),
    ],
)
def test_curves_without_a_peak_are_errors(x: list[float], m: list[float], message: str) -> None:
    with pytest.raises(FocusError, match=message):
        focus_peak(x, m)


def test_a_curve_of_noise_alone_is_rarely_taken_for_a_peak() -> None:
    """Noise alone can, by chance, look like a peak: about 1 curve in 1500 passes the
    MIN_EXPLAINED test (measured over 3000 seeds). Here: at most 2 of 100 fixed curves."""
    accepted = 0
    for seed in range(100):
        rng = np.random.default_rng(seed)
        x = np.sort(rng.uniform(-1.0, 1.0, 15))
        m = 1.0 + (0.005 + 0.045 * seed / 100) * rng.standard_normal(15)
        try:
            focus_peak(x.tolist(), m.tolist())
            accepted += 1
        except FocusError as exc:
            assert re.search(r"flat|end of the range", str(exc)), str(exc)
    assert accepted <= 2


@pytest.mark.parametrize("curve", _CURVES, ids=lambda c: c["source"].split(",")[0])
def test_the_fit_finds_the_peaks_scipy_least_squares_found(curve: dict[str, Any]) -> None:
    """Curves of the shipped programs on the virtual machine, of the synthetic focus stage
    and of the tests above, each with the peak scipy.optimize.least_squares (the fit before
    issue 20) found for it (focus_curves.json says how). Its minimum is ours: the position
    within 1e-6 µm, the half width within 1e-4 of itself. With its settings as they were,
    least_squares stopped short along the valley towards a Gaussian-like peak (p at its bound
    30): there its half width was up to 12 % off, its position still within 0.01 µm."""
    if "error" in curve:
        with pytest.raises(FocusError):
            fit_focus_peak(curve["positions_mm"], curve["measures"])
        return
    found = fit_focus_peak(curve["positions_mm"], curve["measures"])
    assert found.model == curve["model"]
    assert found.position_mm == pytest.approx(curve["position_mm"], abs=1e-9)
    assert found.half_width_mm == pytest.approx(curve["half_width_mm"], rel=1e-4)
    assert found.position_mm == pytest.approx(curve["position_mm_as_before"], abs=1e-5)
