"""Circle fits of a multi-angle calibration: the points about the fitted circle, and each
point's radial residual against its angle about the centre.

A reported `fit_circle` result (a record of kind "circle fit") is drawn with the reported
list of points it was fitted to, recognised as the list of as many 3-D points in mm as the
fit used, at the fit's height. Without such a list the figure shows the circle alone.
"""

from __future__ import annotations

import math
from typing import Any

from rotcal.report.figures import figure
from rotcal.report.markup import as_float, esc, num
from rotcal.report.run_data import RunData, as_dict, as_list
from rotcal.report.svg import Frame, line, padded

Point = tuple[float, float, float]


def _entry_number(record: dict[str, Any], name: str) -> float | None:
    return as_float(as_dict(record.get(name)).get("value"))


def _micrometres(record: dict[str, Any], name: str) -> float | None:
    """A length field of the record in µm, whatever unit the record shows it in."""
    entry = as_dict(record.get(name))
    value = as_float(entry.get("value"))
    factor = {"mm": 1000.0, "µm": 1.0, "um": 1.0, "nm": 0.001}.get(str(entry.get("unit")))
    return None if value is None or factor is None else value * factor


def _point_lists(values: dict[str, Any]) -> dict[str, list[Point]]:
    lists: dict[str, list[Point]] = {}
    for name, entry in values.items():
        entry = as_dict(entry)
        items = as_list(entry.get("value"))
        if entry.get("unit") != "mm" or not items:
            continue
        points = [p for p in items if isinstance(p, list) and len(p) == 3
                  and all(as_float(c) is not None for c in p)]
        if len(points) == len(items):
            lists[name] = [(float(p[0]), float(p[1]), float(p[2])) for p in points]
    return lists


def _match(circle: dict[str, Any], lists: dict[str, list[Point]]) -> tuple[str, list[Point]]:
    count = _entry_number(circle, "points")
    centre = as_list(as_dict(circle.get("centre")).get("value"))
    z = as_float(centre[2]) if len(centre) == 3 else None
    for name, points in lists.items():
        mean_z = sum(p[2] for p in points) / len(points)
        if (count is None or len(points) == round(count)) and (
                z is None or abs(mean_z - z) < 1e-6):
            return name, points
    return "", []


def circle_figure(name: str, circle: dict[str, Any], points_name: str,
                  points: list[Point]) -> str | None:
    centre = as_list(as_dict(circle.get("centre")).get("value"))
    radius = _entry_number(circle, "radius")
    if len(centre) != 3 or radius is None or as_float(centre[0]) is None:
        return None
    cx, cy = float(centre[0]), float(centre[1])
    # the X–Y view, equal scales
    reach = radius * 1.15
    view = Frame.make(330, 306, (cx - reach, cx + reach), (cy - reach, cy + reach),
                      margin=(14, 14, 46, 70))  # a square plot area: one scale for X and Y
    parts = [view.axes("X (mm)", "Y (mm)")]
    r_px = abs(view.x(cx + radius) - view.x(cx))
    parts.append(f"<circle cx=\"{view.x(cx):.2f}\" cy=\"{view.y(cy):.2f}\" r=\"{r_px:.2f}\" "
                 "class=\"fitted\"/>")
    parts.append(f"<path d=\"M{view.x(cx) - 5:.1f} {view.y(cy):.1f}h10M{view.x(cx):.1f} "
                 f"{view.y(cy) - 5:.1f}v10\" class=\"centre-mark\"/>")
    residuals: list[tuple[float, float]] = []  # (angle deg, residual µm)
    for x, y, _ in points:
        parts.append(f"<circle cx=\"{view.x(x):.2f}\" cy=\"{view.y(y):.2f}\" r=\"3.5\" "
                     "class=\"sample\"/>")
        angle = math.degrees(math.atan2(y - cy, x - cx)) % 360.0
        residuals.append((angle, (math.hypot(x - cx, y - cy) - radius) * 1000.0))
    plots = view.svg("".join(parts), f"circle {name}")
    if residuals:
        worst = max(abs(r) for _, r in residuals) or 1.0
        res = Frame.make(420, 306, (0.0, 360.0), padded(-worst, worst, 0.15),
                         margin=(14, 14, 46, 70))
        rparts = [res.axes("angle about the centre (deg)", "radial residual (µm)",
                           x_ticks=[0.0, 90.0, 180.0, 270.0, 360.0])]
        rparts.append(line(res.x.px0, res.y(0.0), res.x.px1, res.y(0.0), "nominal"))
        for angle, r in residuals:
            rparts.append(line(res.x(angle), res.y(0.0), res.x(angle), res.y(r), "stem"))
            rparts.append(f"<circle cx=\"{res.x(angle):.2f}\" cy=\"{res.y(r):.2f}\" r=\"3.5\" "
                          f"class=\"sample\"><title>{angle:.1f} deg: {r:.3f} µm</title>"
                          "</circle>")
        plots += res.svg("".join(rparts), f"residuals of {name}")
    facts = [f"centre ({num(cx, 'mm', show_unit=False)}, {num(cy, 'mm', show_unit=False)}, "
             f"{num(as_float(centre[2]), 'mm')})", f"radius {num(radius, 'mm')}"]
    for field, label in (("residual", "RMS residual"), ("max_residual", "largest residual")):
        value = _micrometres(circle, field)
        if value is not None:
            facts.append(f"{label} {num(value, 'µm')}")
    u_radius = _micrometres(circle, "u_radius")
    if u_radius is not None:
        facts.append(f"u(radius) {num(u_radius, 'µm')}")
    source = (f"{len(points)} points from <code>{esc(points_name)}</code>" if points else
              "the points were not reported, so only the circle is drawn")
    caption = (f"<b>Circle <code>{esc(name)}</code></b>: " + "; ".join(facts) +
               f". {source}. Left: the points about the fitted circle (X–Y, mm); right: each "
               "point's distance from the circle, µm.")
    return figure(f"<div class=\"pair\">{plots}</div>", caption)


def circle_figures(run: RunData) -> list[str]:
    values = as_dict(run.result.get("values"))
    lists = _point_lists(values)
    figures = []
    for name, entry in values.items():
        entry = as_dict(entry)
        if entry.get("kind") != "circle fit" or not isinstance(entry.get("value"), dict):
            continue
        points_name, points = _match(entry["value"], lists)
        made = circle_figure(name, entry["value"], points_name, points)
        if made is not None:
            figures.append(made)
    return figures
