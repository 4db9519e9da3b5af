"""The statistics of a simulation, per reported value, in the value's unit.

Where a value has a truth, its figures are those of its error e = value − truth, trial by
trial (the truth itself varies when the scene's placement is drawn): `bias` the mean error,
`u` the errors' standard deviation (the task-specific standard uncertainty), `interval_95`
the errors' 2.5 and 97.5 percentiles. A value without a truth gets the same of its values.
`budget_uc` is the mean over the trials of the combined standard uncertainty the program's
own budget gave; `ratio` is u / budget_uc (above 1: the budget understates). Each
sensitivity is a coefficient of the least-squares regression of the errors (or values) on
the drawn sources, all at once, with an intercept.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from rotcal.simulate.trials import TrialResult


@dataclass(frozen=True)
class ValueStats:
    name: str
    unit: str | None
    n: int  # trials that reported it
    failed: int  # trials that did not (aborted, or the value missing)
    mean: float | None
    bias: float | None  # None: no truth
    u: float | None  # None: under two trials
    interval_95: tuple[float, float] | None
    of: str  # "error" (value − truth) or "value": what u and interval_95 describe
    budget_uc: float | None
    sensitivities: dict[str, float] = field(default_factory=dict)  # per source's unit
    samples: tuple[float, ...] = ()  # what u describes, by seed (for the histograms)

    @property
    def ratio(self) -> float | None:
        """u / budget_uc: how many times the simulation's spread is the budget's."""
        if self.u is None or not self.budget_uc:
            return None
        return self.u / self.budget_uc

    def to_json(self) -> dict[str, Any]:
        return {"n": self.n, "failed": self.failed, "mean": self.mean, "bias": self.bias,
                "u": self.u, "interval_95": None if self.interval_95 is None
                else list(self.interval_95), "of": self.of, "budget_uc": self.budget_uc,
                "ratio": self.ratio, "unit": self.unit,
                "sensitivities": {s: {"value": c, "unit": sensitivity_unit(self.unit, s)}
                                  for s, c in self.sensitivities.items()}}


def standard_uncertainty(samples: Sequence[float]) -> float | None:
    """The samples' standard deviation (n − 1 in the denominator); None under two."""
    return float(np.std(samples, ddof=1)) if len(samples) >= 2 else None


def coverage_interval(samples: Sequence[float]) -> tuple[float, float] | None:
    """The probabilistically symmetric 95 % interval: the 2.5 and 97.5 percentiles."""
    if not samples:
        return None
    lo, hi = np.percentile(np.asarray(samples, dtype=np.float64), [2.5, 97.5])
    return float(lo), float(hi)


def sensitivities(samples: Sequence[float], sources: Sequence[Mapping[str, float]]
                  ) -> dict[str, float]:
    """The least-squares coefficients of `samples` on the sources that vary, fitted with
    an intercept; none when there are not more trials than coefficients."""
    names = sorted({n for s in sources for n in s})
    columns: npt.NDArray[np.float64] = np.array(
        [[s.get(n, 0.0) for n in names] for s in sources], dtype=np.float64
    ).reshape(len(sources), len(names))
    varying = [i for i in range(len(names)) if np.ptp(columns[:, i]) > 0] if len(sources) else []
    if len(samples) <= len(varying) + 1:
        return {}
    design = np.column_stack([np.ones(len(samples)), columns[:, varying]])
    coefficients = np.linalg.lstsq(design, np.asarray(samples, dtype=np.float64), rcond=None)[0]
    return {names[i]: float(c) for i, c in zip(varying, coefficients[1:], strict=True)}


def sensitivity_unit(value_unit: str | None, source: str) -> str:
    """The unit of a sensitivity: the value's per the source's (its name's suffix)."""
    return f"{value_unit or '1'}/{source.rsplit('_', 1)[-1]}"


def value_stats(name: str, results: Sequence[TrialResult]) -> ValueStats:
    """The figures of one value over the trials (`results` all of them, failed included)."""
    reported = [r for r in results if r.ok and name in r.values]
    values = [r.values[name] for r in reported]
    with_truth = all(name in r.truths for r in reported) and bool(reported)
    samples = [r.values[name] - r.truths[name] for r in reported] if with_truth else values
    budgets = [r.budget_uc[name] for r in reported if name in r.budget_uc]
    unit = next((r.units.get(name) for r in reported), None)
    return ValueStats(
        name=name, unit=unit, n=len(reported), failed=len(results) - len(reported),
        mean=float(np.mean(values)) if values else None,
        bias=float(np.mean(samples)) if with_truth else None,
        u=standard_uncertainty(samples), interval_95=coverage_interval(samples),
        of="error" if with_truth else "value",
        budget_uc=float(np.mean(budgets)) if budgets else None,
        sensitivities=sensitivities(samples, [r.sources for r in reported]),
        samples=tuple(samples))


def summarise(results: Sequence[TrialResult]) -> dict[str, ValueStats]:
    """Every value any trial reported, in the order the first trial reported them."""
    names: dict[str, None] = {}
    for r in results:
        names.update(dict.fromkeys(r.values))
    return {name: value_stats(name, results) for name in names}
