"""What every benchmark returns: a titled table of figures, ours beside a baseline."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any


@dataclass(frozen=True)
class Row:
    """One measured figure. `ours` and `baseline` are in `unit`; `target` is prose."""

    metric: str
    ours: float | None
    unit: str
    baseline: float | None = None
    target: str = ""
    met: bool | None = None  # whether `ours` meets the target, when there is one
    note: str = ""


@dataclass
class Section:
    title: str
    rows: list[Row] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def to_json(self) -> dict[str, Any]:
        return {"title": self.title, "rows": [asdict(r) for r in self.rows], "notes": self.notes}


def rms(values: Sequence[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan


def max_abs(values: Sequence[float]) -> float:
    return max((abs(v) for v in values), default=math.nan)
