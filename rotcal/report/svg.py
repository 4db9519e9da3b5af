"""A minimal SVG plotter written as text: linear scales, ticks, axes with labels.

Figures are inline SVG so the report needs no plotting library and fetches nothing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from rotcal.report.markup import MINUS, esc

FONT = "font-family=\"system-ui, sans-serif\""


@dataclass(frozen=True)
class Scale:
    """Data interval [lo, hi] onto pixel interval [px0, px1] (px1 < px0 for a y axis)."""

    lo: float
    hi: float
    px0: float
    px1: float

    def __call__(self, value: float) -> float:
        span = self.hi - self.lo
        t = 0.5 if span == 0 else (value - self.lo) / span
        return self.px0 + t * (self.px1 - self.px0)


def padded(lo: float, hi: float, fraction: float = 0.06) -> tuple[float, float]:
    """[lo, hi] widened by `fraction` each side; a zero-width interval gets a width."""
    if not (math.isfinite(lo) and math.isfinite(hi)):
        return 0.0, 1.0
    if hi < lo:
        lo, hi = hi, lo
    span = hi - lo
    if span == 0:
        span = abs(lo) * 0.1 or 1.0
        return lo - span / 2, hi + span / 2
    return lo - fraction * span, hi + fraction * span


def nice_ticks(lo: float, hi: float, count: int = 5) -> list[float]:
    """Round tick values (1, 2, 5 × 10ⁿ apart) inside [lo, hi]."""
    span = hi - lo
    if not (span > 0 and math.isfinite(span)):
        return [lo]
    raw = span / max(count, 1)
    magnitude = 10.0 ** math.floor(math.log10(raw))
    step = next(m * magnitude for m in (1, 2, 5, 10) if m * magnitude >= raw)
    first = math.ceil(lo / step - 1e-9) * step
    ticks = []
    value = first
    while value <= hi + step * 1e-9:
        ticks.append(0.0 if abs(value) < step * 1e-9 else value)
        value += step
    return ticks


def tick_text(value: float, ticks: list[float]) -> str:
    step = abs(ticks[1] - ticks[0]) if len(ticks) > 1 else abs(value) or 1.0
    decimals = max(0, -math.floor(math.log10(step) + 1e-9)) if step > 0 else 0
    return f"{value:.{decimals}f}".replace("-", MINUS)


def text(x: float, y: float, content: str, *, anchor: str = "start", size: float = 12,
         css: str = "", rotate: bool = False) -> str:
    transform = f" transform=\"rotate(-90 {x:.1f} {y:.1f})\"" if rotate else ""
    cls = f" class=\"{css}\"" if css else ""
    return (f"<text x=\"{x:.1f}\" y=\"{y:.1f}\" text-anchor=\"{anchor}\" font-size=\"{size}\""
            f" {FONT}{cls}{transform}>{esc(content)}</text>")


def line(x0: float, y0: float, x1: float, y1: float, css: str) -> str:
    return (f"<line x1=\"{x0:.2f}\" y1=\"{y0:.2f}\" x2=\"{x1:.2f}\" y2=\"{y1:.2f}\" "
            f"class=\"{css}\"/>")


@dataclass(frozen=True)
class Frame:
    """A plot area inside a figure of `width` × `height` px, with its two scales."""

    width: float
    height: float
    x: Scale
    y: Scale

    @classmethod
    def make(cls, width: float, height: float, x_range: tuple[float, float],
             y_range: tuple[float, float], margin: tuple[float, float, float, float] = (
                 16, 16, 46, 64)) -> Frame:
        """`margin` is (top, right, bottom, left) in px."""
        top, right, bottom, left = margin
        return cls(width, height, Scale(x_range[0], x_range[1], left, width - right),
                   Scale(y_range[0], y_range[1], height - bottom, top))

    def axes(self, x_label: str, y_label: str | None, *, y_ticks: bool = True,
             x_ticks: list[float] | None = None) -> str:
        """Grid, ticks with values, and axis titles (each title names its unit); `x_ticks`
        replaces the automatic round ticks of x."""
        parts = []
        top, bottom = self.y.px1, self.y.px0
        left, right = self.x.px0, self.x.px1
        xt = x_ticks or nice_ticks(self.x.lo, self.x.hi, max(3, int((right - left) / 80)))
        for v in xt:
            px = self.x(v)
            parts.append(line(px, top, px, bottom, "grid"))
            parts.append(text(px, bottom + 16, tick_text(v, xt), anchor="middle", size=11))
        if y_ticks:
            yt = nice_ticks(self.y.lo, self.y.hi, max(2, int((bottom - top) / 50)))
            for v in yt:
                py = self.y(v)
                parts.append(line(left, py, right, py, "grid"))
                parts.append(text(left - 6, py + 4, tick_text(v, yt), anchor="end", size=11))
        parts.append(f"<rect x=\"{left:.1f}\" y=\"{top:.1f}\" width=\"{right - left:.1f}\" "
                     f"height=\"{bottom - top:.1f}\" class=\"frame\"/>")
        parts.append(text((left + right) / 2, bottom + 36, x_label, anchor="middle", size=12,
                          css="label"))
        if y_label:
            parts.append(text(16, (top + bottom) / 2, y_label, anchor="middle", size=12,
                              css="label", rotate=True))
        return "".join(parts)

    def svg(self, body: str, title: str) -> str:
        return (f"<svg class=\"plot\" role=\"img\" "
                f"viewBox=\"0 0 {self.width:.0f} {self.height:.0f}\" width=\"{self.width:.0f}\""
                f" height=\"{self.height:.0f}\"><title>{esc(title)}</title>{body}</svg>")
