"""Uncertainty budgets after the GUM (JCGM 100:2008) and its Monte Carlo supplement
(JCGM 101:2008). Pure functions over floats in one consistent set of units.

A budget combines components for a measurand that depends linearly (to first order) on its
inputs: uc² = Σ (c_i · u_i)² (JCGM 100 eq. (10), uncorrelated inputs), U = k · uc.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

Distribution = Literal["uniform", "triangular", "normal"]
SampleUse = Literal["single", "mean"]

_DIVISORS: dict[str, float] = {
    "uniform": math.sqrt(3.0),  # JCGM 100 4.3.7: a/√3
    "triangular": math.sqrt(6.0),  # JCGM 100 4.3.9: a/√6
    "normal": 2.0,  # a half-width read as a 95 % interval, ≈ 2σ (an assumption stated)
}


class BudgetError(Exception):
    """A budget cannot be evaluated; the message says why."""


@dataclass(frozen=True)
class Component:
    name: str
    kind: Literal["A", "B"]
    distribution: str  # "normal" for type A ("t" in the Monte Carlo of a mean)
    value: float  # type A: the sample standard deviation s; type B: the half-width a
    u: float  # standard uncertainty
    sensitivity: float
    n: int | None = None  # type A: the number of observations

    @property
    def contribution(self) -> float:
        return abs(self.sensitivity) * self.u


def type_a(values: Sequence[float], use: SampleUse, name: str,
           sensitivity: float = 1.0) -> Component:
    """Type A from repeated observations: s with n − 1 (JCGM 100 eq. (4)); for a mean,
    u = s/√n (eq. (5)); for one reading, u = s."""
    if len(values) < 2:
        raise BudgetError(f"type A '{name}' needs at least two values, got {len(values)}")
    s = statistics.stdev(values)
    u = s / math.sqrt(len(values)) if use == "mean" else s
    return Component(name, "A", "t" if use == "mean" else "normal", s, u, sensitivity,
                     len(values))


def type_b(half_width: float, distribution: Distribution, name: str,
           sensitivity: float = 1.0) -> Component:
    """Type B from a half-width a and a distribution (JCGM 100 4.3.7, 4.3.9)."""
    if half_width < 0:
        raise BudgetError(f"type B '{name}': a half-width cannot be negative")
    return Component(name, "B", distribution, half_width,
                     half_width / _DIVISORS[distribution], sensitivity)


@dataclass(frozen=True)
class Combined:
    uc: float
    k: float
    U: float


def combine(components: Sequence[Component], k: float = 2.0) -> Combined:
    """uc = √Σ(c_i u_i)² (JCGM 100 eq. (10)); U = k · uc (eq. (18))."""
    if k <= 0:
        raise BudgetError(f"the coverage factor must be positive, not {k:g}")
    uc = math.sqrt(math.fsum(c.contribution**2 for c in components))
    return Combined(uc, k, k * uc)


@dataclass(frozen=True)
class MonteCarlo:
    trials: int
    seed: int
    mean: float  # of the output's deviation from its estimate (≈ 0 for a linear model)
    u: float  # standard deviation of the output
    low: float  # the probabilistically symmetric 95 % coverage interval, relative
    high: float


def monte_carlo(components: Sequence[Component], trials: int, seed: int) -> MonteCarlo:
    """Propagation of distributions (JCGM 101 7): draw each input, sum c_i · X_i.

    Inputs: uniform on ±a, triangular on ±a, normal with σ = u, and for a type A mean the
    scaled and shifted t-distribution with n − 1 degrees of freedom (JCGM 101 6.4.9).
    """
    if trials < 1000:
        raise BudgetError(f"a Monte Carlo evaluation needs at least 1000 trials, not {trials}")
    rng = np.random.default_rng(seed)
    total = np.zeros(trials)
    for c in components:
        total += c.sensitivity * _draw(c, rng, trials)
    low, high = np.quantile(total, [0.025, 0.975])
    return MonteCarlo(trials, seed, float(total.mean()), float(total.std(ddof=1)), float(low),
                      float(high))


def _draw(c: Component, rng: np.random.Generator, n: int) -> np.ndarray:
    if c.distribution == "uniform":
        return rng.uniform(-c.value, c.value, n)
    if c.distribution == "triangular":
        return rng.triangular(-c.value, 0.0, c.value, n)
    if c.distribution == "t" and c.n is not None:
        nu = c.n - 1
        return c.u * rng.standard_t(nu, n) if nu > 0 else np.zeros(n)
    return rng.normal(0.0, c.u, n)
