"""The plotter's scales and ticks."""

from __future__ import annotations

import itertools
import math

from hypothesis import given
from hypothesis import strategies as st

from rotcal.report.svg import Scale, nice_ticks, padded

finite = st.floats(min_value=-1e6, max_value=1e6, allow_nan=False)


@given(lo=finite, relative_width=st.floats(min_value=1e-5, max_value=1e6))
def test_ticks_are_round_evenly_spaced_and_inside(lo: float, relative_width: float) -> None:
    hi = lo + relative_width * max(1.0, abs(lo))  # spans as narrow as a focus range
    ticks = nice_ticks(lo, hi, 5)
    assert 2 <= len(ticks) <= 12
    step = ticks[1] - ticks[0]
    mantissa = step / 10 ** math.floor(math.log10(step))
    assert min(abs(mantissa - m) for m in (1, 2, 5, 10)) < 1e-4
    for a, b in itertools.pairwise(ticks):
        assert math.isclose(b - a, step, rel_tol=1e-4, abs_tol=step * 1e-4)
    assert lo - step * 1e-6 <= ticks[0] and ticks[-1] <= hi + step * 1e-6


@given(lo=finite, hi=finite)
def test_padding_always_gives_a_positive_width(lo: float, hi: float) -> None:
    a, b = padded(lo, hi)
    assert b > a and a <= min(lo, hi) and b >= max(lo, hi)


def test_scale_maps_ends_and_flips_for_y() -> None:
    y = Scale(0.0, 10.0, 200.0, 20.0)
    assert y(0.0) == 200.0 and y(10.0) == 20.0 and y(5.0) == 110.0
