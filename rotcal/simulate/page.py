"""`DIR/simulation.html`: the simulation's figures on one self-contained page.

Built with the run report's machinery (rotcal/report: the page, its markup and its SVG
plotter): the budget-versus-simulation table, a histogram per value with a truth or a
budget (of its errors where it has a truth; the budget's ±2·uc band drawn about zero), the
sensitivities, and the failed trials with their errors.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from rotcal.report.figures import figure
from rotcal.report.markup import esc, num, section, table
from rotcal.report.page import document
from rotcal.report.svg import Frame, line, padded
from rotcal.simulate.stats import ValueStats, sensitivity_unit
from rotcal.simulate.trials import TrialResult

MAX_BINS = 30


def simulation_page(summary: Mapping[str, Any], stats: Mapping[str, ValueStats],
                    results: Sequence[TrialResult]) -> str:
    """The page for `summary` (simulation.json's fields), its `stats` and its trials."""
    shown = [s for s in stats.values() if s.bias is not None or s.budget_uc is not None]
    failed = [r for r in results if not r.ok]
    header = (f"<header><h1>Simulation of {esc(summary['program'])}</h1><p>"
              f"{summary['finished']} of {summary['trials']} trials finished, "
              f"{len(failed)} failed; scene {esc(summary['scene'])}, decimation "
              f"{summary['decimation']}</p></header>")
    body = [section("budget", "Budget against simulation", _budget_table(shown or
                                                                         list(stats.values())))]
    if shown:
        body.append(section("histograms", "Histograms", "<div class=\"figures\">" +
                            "".join(_histogram(s) for s in shown) + "</div>"))
    body.append(section("sensitivities", "Sensitivities (regression over the trials)",
                        _sensitivity_table(shown)))
    body.append(section("draws", "What each trial draws", _draws(summary)))
    if failed:
        body.append(section("failed", "Failed trials", table(
            ["seed", "exit", "error"],
            [[str(r.seed), str(r.exit_code), f"<code>{esc(r.error)}</code>"] for r in failed])))
    nav = [("budget", "Budget"), ("histograms", "Histograms"),
           ("sensitivities", "Sensitivities"), ("draws", "Draws")]
    if failed:
        nav.append(("failed", "Failed"))
    return document(f"simulation of {summary['program']}", header, nav, "".join(body),
                    f"<p>rotcal simulate, {esc(summary['rotcal_version'])}</p>")


def _budget_table(stats: Sequence[ValueStats]) -> str:
    rows = []
    for s in stats:
        interval = ("" if s.interval_95 is None else
                    f"[{num(s.interval_95[0], s.unit, show_unit=False)}, "
                    f"{num(s.interval_95[1], s.unit, show_unit=False)}]")
        rows.append([esc(s.name), esc(s.unit or ""), str(s.n), str(s.failed),
                     _n(s.mean, s.unit), _n(s.bias, s.unit), _n(s.u, s.unit), interval,
                     esc(s.of), _n(s.budget_uc, s.unit),
                     "" if s.ratio is None else f"{s.ratio:.2f}"])
    return table(["value", "unit", "n", "failed", "mean", "bias", "u", "95 % interval", "of",
                  "budget uc", "u / budget uc"], rows)


def _n(value: float | None, unit: str | None) -> str:
    return "" if value is None else num(value, unit, show_unit=False)


def _histogram(s: ValueStats) -> str:
    samples = np.asarray(s.samples, dtype=np.float64)
    if samples.size == 0:
        return ""
    bins = max(1, min(MAX_BINS, int(np.sqrt(samples.size))))
    band = 2 * s.budget_uc if s.budget_uc is not None and s.of == "error" else None
    lo, hi = float(samples.min()), float(samples.max())
    if band is not None:
        lo, hi = min(lo, -band), max(hi, band)
    x_range = padded(lo, hi)
    counts, edges = np.histogram(samples, bins=bins)
    frame = Frame.make(460, 240, x_range, (0.0, float(counts.max()) * 1.1 or 1.0))
    what = f"{s.name} − truth" if s.of == "error" else s.name
    parts = [frame.axes(f"{what} ({s.unit or '1'})", "trials")]
    for count, left, right in zip(counts, edges[:-1], edges[1:], strict=True):
        x0, x1, y = frame.x(float(left)), frame.x(float(right)), frame.y(float(count))
        parts.append(f"<rect x=\"{x0:.1f}\" y=\"{y:.1f}\" width=\"{max(x1 - x0 - 1, 1):.1f}\""
                     f" height=\"{frame.y.px0 - y:.1f}\" class=\"sample\"/>")
    if band is not None:
        for edge in (-band, band):
            px = frame.x(edge)
            parts.append(line(px, frame.y.px1, px, frame.y.px0, "range"))
        px = frame.x(0.0)
        parts.append(line(px, frame.y.px1, px, frame.y.px0, "nominal"))
    caption = (f"<b>{esc(s.name)}</b>: {s.n} trials"
               + ("" if s.u is None else f", u = {num(s.u, s.unit)}")
               + ("" if band is None else "; dashed: the budget's ±2·uc about the truth"))
    return figure(frame.svg("".join(parts), f"histogram of {what}"), caption)


def _sensitivity_table(stats: Sequence[ValueStats]) -> str:
    rows = [[esc(s.name), esc(source), num(c), esc(sensitivity_unit(s.unit, source))]
            for s in stats for source, c in s.sensitivities.items()]
    if not rows:
        return "<p class=\"muted\">None: no source varied, or too few trials.</p>"
    return table(["value", "source", "sensitivity", "unit"], rows)


def _draws(summary: Mapping[str, Any]) -> str:
    draws = summary["draws"]
    items = [[esc(k), f"<code>{esc(v)}</code>"] for k, v in draws.items()]
    items += [[esc(f"truth of {k}"), f"<code>{esc(v)}</code>"]
              for k, v in summary["truths"].items()]
    return table(["key", "as used"], items)
