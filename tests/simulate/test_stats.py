"""The statistics: each function against what it must give, over drawn samples."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.simulate.stats import (
    coverage_interval,
    sensitivities,
    sensitivity_unit,
    standard_uncertainty,
    summarise,
    value_stats,
)
from rotcal.simulate.trials import TrialResult

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
samples = st.lists(finite, min_size=2, max_size=60)


@given(samples)
def test_interval_is_ordered_and_inside_the_samples(xs: list[float]) -> None:
    interval = coverage_interval(xs)
    assert interval is not None
    lo, hi = interval
    assert min(xs) <= lo <= hi <= max(xs)


@given(samples, finite, st.floats(0.01, 100.0))
def test_u_and_interval_follow_a_shift_and_a_scale(xs: list[float], shift: float,
                                                    scale: float) -> None:
    moved = [shift + scale * x for x in xs]
    u, u_moved = standard_uncertainty(xs), standard_uncertainty(moved)
    assert u is not None and u_moved is not None
    assert u_moved == pytest.approx(scale * u, rel=1e-6, abs=1e-9)
    (lo, hi), (mlo, mhi) = coverage_interval(xs) or (0, 0), coverage_interval(moved) or (0, 0)
    assert mlo == pytest.approx(shift + scale * lo, rel=1e-6, abs=1e-6)
    assert mhi == pytest.approx(shift + scale * hi, rel=1e-6, abs=1e-6)


def test_u_needs_two_samples() -> None:
    assert standard_uncertainty([1.0]) is None
    assert coverage_interval([]) is None
    assert standard_uncertainty([1.0, 3.0]) == pytest.approx(math.sqrt(2.0))


def _trial(seed: int, value: float, truth: float | None = None, uc: float | None = None,
           sources: dict[str, float] | None = None) -> TrialResult:
    return TrialResult(seed, True, 0, values={"X0": value}, units={"X0": "mm"},
                       truths={} if truth is None else {"X0": truth},
                       budget_uc={} if uc is None else {"X0": uc}, sources=sources or {})


@given(st.lists(finite, min_size=3, max_size=30), st.floats(-1.0, 1.0))
def test_bias_of_a_known_shift(truths: list[float], shift: float) -> None:
    """Values that are their truths plus a constant: the bias is that constant and the
    errors do not spread, however the truths themselves vary."""
    trials = [_trial(i, t + shift, t) for i, t in enumerate(truths)]
    s = value_stats("X0", trials)
    assert s.of == "error" and s.bias == pytest.approx(shift, abs=1e-9)
    assert s.u is not None and s.u < 1e-9


def test_failed_trials_are_counted_not_dropped() -> None:
    trials = [_trial(1, 1.0, 1.0, 0.5), _trial(2, 2.0, 1.5, 0.7),
              TrialResult(3, False, 3, "x.mprog:3:1: the edge was not found")]
    s = value_stats("X0", trials)
    assert (s.n, s.failed) == (2, 1)
    assert s.budget_uc == pytest.approx(0.6)
    assert s.ratio == pytest.approx((s.u or 0) / 0.6)
    assert summarise(trials)["X0"].to_json()["failed"] == 1


def test_a_value_without_truth_describes_its_values() -> None:
    s = value_stats("X0", [_trial(1, 1.0), _trial(2, 3.0)])
    assert s.of == "value" and s.bias is None and s.mean == 2.0
    assert s.u == pytest.approx(math.sqrt(2.0))


@given(st.floats(-5, 5), st.floats(-5, 5), st.floats(-5, 5))
def test_regression_recovers_linear_sensitivities(a: float, b: float, c0: float) -> None:
    rng = np.random.default_rng(1)
    sources = [{"p_mm": float(rng.normal()), "q_ppm": float(rng.normal()), "fixed_mm": 1.0}
               for _ in range(12)]
    ys = [c0 + a * s["p_mm"] + b * s["q_ppm"] for s in sources]
    found = sensitivities(ys, sources)
    assert set(found) == {"p_mm", "q_ppm"}  # a source that never varies has none
    assert found["p_mm"] == pytest.approx(a, abs=1e-7)
    assert found["q_ppm"] == pytest.approx(b, abs=1e-7)


def test_too_few_trials_give_no_sensitivities() -> None:
    assert sensitivities([1.0, 2.0], [{"p_mm": 0.0}, {"p_mm": 1.0}]) == {}
    assert sensitivity_unit("mm", "scale.X_ppm") == "mm/ppm"
