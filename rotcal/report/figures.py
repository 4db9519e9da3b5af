"""The plotted figures: focus curves, checks against their tolerances, the journal timeline."""

from __future__ import annotations

from typing import Any

from rotcal.report.markup import as_float, esc, num, number_text, unit_text
from rotcal.report.run_data import RunData, as_dict, as_list
from rotcal.report.svg import Frame, Scale, line, nice_ticks, padded, text, tick_text


def where(event: dict[str, Any]) -> str:
    """`line N`, and the file when the event names one (a line inside an included file);
    inside a procedure, the calls that led there: `in P, called from line M of FILE`."""
    text = _line_of(event)
    for call in as_list(event.get("called_from")):
        call = as_dict(call)
        text += (f" in <code>{esc(call.get('procedure', '?'))}</code>, called from "
                 f"{_line_of(call)}")
    return text


def _line_of(place: dict[str, Any]) -> str:
    line_text = f"line {esc(place.get('line', '?'))}"
    return f"{line_text} of <code>{esc(place['file'])}</code>" if "file" in place else line_text


def figure(svg: str, caption: str) -> str:
    return f"<figure>{svg}<figcaption>{caption}</figcaption></figure>"


# ------------------------------------------------------------------ focus curves
def focus_figure(event: dict[str, Any], index: int) -> str | None:
    """The focus measure of each capture against the axis position, and the fitted peak."""
    samples = [(as_float(s[0]), as_float(s[1])) for s in as_list(event.get("samples"))
               if isinstance(s, list) and len(s) == 2]
    points = [(x, m) for x, m in samples if x is not None and m is not None]
    if not points:
        return None
    peak = max(m for _, m in points) or 1.0
    best = as_float(event.get("best_mm"))
    lower, upper = as_float(event.get("lower_mm")), as_float(event.get("upper_mm"))
    xs = [x for x, _ in points] + [v for v in (best, lower, upper) if v is not None]
    frame = Frame.make(460, 260, padded(min(xs), max(xs), 0.03), (0.0, 1.08))
    axis = str(event.get("axis", "?"))
    parts = [frame.axes(f"{axis} reading (mm)", "focus measure (relative to largest)")]
    for bound in (lower, upper):
        if bound is not None:
            px = frame.x(bound)
            parts.append(line(px, frame.y.px1, px, frame.y.px0, "range"))
    if best is not None:
        px = frame.x(best)
        parts.append(line(px, frame.y.px1, px, frame.y.px0, "peak"))
        parts.append(text(px + 4, frame.y.px1 + 12, f"peak {number_text(best, 'mm')} mm",
                          size=11, css="peak-label"))
    for x, m in points:
        parts.append(f"<circle cx=\"{frame.x(x):.2f}\" cy=\"{frame.y(m / peak):.2f}\" r=\"3\" "
                     f"class=\"sample\"><title>{esc(number_text(x, 'mm'))} mm: "
                     f"{m:.4g}</title></circle>")
    facts = [where(event), f"along {esc(axis)}"]
    if lower is not None and upper is not None:
        facts.append(f"range {num(lower, 'mm')} to {num(upper, 'mm')}")
    facts.append(f"{esc(event.get('captures', len(points)))} captures")
    facts.append(f"peak model <code>{esc(event.get('model', '?'))}</code>")
    if best is not None:
        facts.append(f"fitted peak {num(best, 'mm')}")
    reading = as_float(event.get("reading_mm"))
    if reading is not None:
        facts.append(f"axis stopped at {num(reading, 'mm')}")
    caption = f"<b>Focus {index}</b>: " + "; ".join(facts) + "."
    return figure(frame.svg("".join(parts), f"focus curve {index}"), caption)


# ------------------------------------------------------------------ checks
def _deviation_unit(unit: str, tolerance: float) -> tuple[str, float]:
    """Deviations in mm read better in µm when the tolerance is below half a millimetre."""
    if unit == "mm" and tolerance <= 0.5:
        return "µm", 1000.0
    return unit, 1.0


REPEATED = 3  # a check made this many times or more (same name and limits) is a series


def _verdict_class(c: dict[str, Any]) -> str:
    """The colour of a check's mark: pass, fail, or unproven (within its guard band)."""
    if c.get("passed"):
        return "pass"
    return "unproven" if c.get("verdict") == "not proven" else "fail"


def _verdict_word(c: dict[str, Any]) -> str:
    verdict = str(c.get("verdict") or ("pass" if c.get("passed") else "fail"))
    return verdict.upper()


def _guard(c: dict[str, Any], factor: float) -> float | None:
    """A guarded check's U in the deviation's unit (None for simple acceptance)."""
    guard = as_float(c.get("guard"))
    return None if guard is None else guard * factor


def _limits_key(c: dict[str, Any]) -> tuple[str, ...]:
    return tuple(repr(c.get(k)) for k in ("name", "nominal", "lower", "upper", "unit"))


def checks_figures(checks: list[dict[str, Any]]) -> str:
    """A series plot for each check repeated with the same limits (a verification's
    lengths), and one row per check for the others."""
    groups: dict[tuple[str, ...], list[dict[str, Any]]] = {}
    for c in checks:
        groups.setdefault(_limits_key(c), []).append(c)
    series = [series_figure(g) for g in groups.values() if len(g) >= REPEATED]
    single = [c for c in checks if len(groups[_limits_key(c)]) < REPEATED]
    return "".join(f for f in series if f) + (checks_figure(single) or "")


def series_figure(checks: list[dict[str, Any]]) -> str | None:
    """One check made again and again: each value's deviation from nominal in run order,
    against the tolerance zone."""
    first = checks[0]
    lower, upper = as_float(first.get("lower")), as_float(first.get("upper"))
    values = [as_float(c.get("value")) for c in checks]
    if lower is None or upper is None or any(v is None for v in values):
        return None
    nominal = as_float(first.get("nominal"))
    ref = (lower + upper) / 2 if nominal is None else nominal
    unit = unit_text(first.get("unit"))
    dev_unit, factor = _deviation_unit(unit, max(upper - ref, ref - lower, 0.0))
    devs = [((v or 0.0) - ref) * factor for v in values]
    lo, hi = (lower - ref) * factor, (upper - ref) * factor
    guards = [g for c in checks if (g := _guard(c, factor)) is not None]
    reach = max(guards, default=0.0)
    frame = Frame.make(760, 300, (0.5, len(devs) + 0.5),
                       padded(min(lo, *devs) - reach, max(hi, *devs) + reach, 0.08),
                       margin=(14, 16, 46, 70))
    ref_word = "midpoint" if nominal is None else "nominal"
    name = str(first.get("name", "?"))
    parts = [frame.axes("measurement, in run order", f"{name} − {ref_word} ({dev_unit})",
                        x_ticks=[float(i) for i in range(1, len(devs) + 1)]
                        if len(devs) <= 20 else None)]
    parts.append(f"<rect x=\"{frame.x.px0:.2f}\" y=\"{frame.y(hi):.2f}\" width=\""
                 f"{frame.x.px1 - frame.x.px0:.2f}\" height=\"{frame.y(lo) - frame.y(hi):.2f}\" "
                 "class=\"zone\"/>")
    parts.append(line(frame.x.px0, frame.y(0.0), frame.x.px1, frame.y(0.0), "nominal"))
    mean = sum(devs) / len(devs)
    parts.append(line(frame.x.px0, frame.y(mean), frame.x.px1, frame.y(mean), "mean"))
    parts.append(text(frame.x.px1 - 6, frame.y(mean) - 5,
                      f"mean {'+' if mean >= 0 else ''}{number_text(mean, dev_unit)} {dev_unit}",
                      anchor="end", size=11, css="mean-label"))
    for i, (c, dev) in enumerate(zip(checks, devs, strict=True), start=1):
        verdict = _verdict_class(c)
        guard = _guard(c, factor)
        if guard is not None:
            parts.append(line(frame.x(float(i)), frame.y(dev - guard), frame.x(float(i)),
                              frame.y(dev + guard), f"guard {verdict}"))
        parts.append(f"<circle cx=\"{frame.x(float(i)):.2f}\" cy=\"{frame.y(dev):.2f}\" r=\"5\" "
                     f"class=\"dot {verdict}\"><title>#{i}: {esc(number_text(dev, dev_unit))} "
                     f"{esc(dev_unit)}</title></circle>")
    passed = sum(1 for c in checks if c.get("passed"))
    spread = ""
    if len(devs) > 1:
        s_dev = (sum((d - mean) ** 2 for d in devs) / (len(devs) - 1)) ** 0.5
        spread = f", standard deviation {num(s_dev, dev_unit)} (n − 1)"
    guarded = (f"; each value drawn with its guard band ± U (guarded acceptance: it conforms "
               f"only when the whole bar lies in the zone; U up to {num(reach, dev_unit)})"
               if guards else "")
    caption = (f"<b>{esc(name)}</b>, checked {len(devs)} times against {esc(ref_word)} "
               f"{num(ref, unit)} with limits {num(lower, unit)} to {num(upper, unit)} (shaded)"
               f"{guarded}: {passed} of {len(devs)} pass; mean deviation "
               f"{num(mean, dev_unit)}{spread}, range {num(min(devs), dev_unit)} to "
               f"{num(max(devs), dev_unit)}.")
    return figure(frame.svg("".join(parts), f"{name} against tolerance, in run order"), caption)


def checks_figure(checks: list[dict[str, Any]]) -> str | None:
    """Each check as a row: its tolerance zone, the nominal and the measured value."""
    rows = []
    for c in checks:
        value, lower, upper = (as_float(c.get(k)) for k in ("value", "lower", "upper"))
        if value is None or lower is None or upper is None:
            continue
        nominal = as_float(c.get("nominal"))
        rows.append((c, value, lower, upper, (lower + upper) / 2 if nominal is None else nominal,
                     nominal is None))
    if not rows:
        return None
    width, row_h, left, right = 760, 58, 150, 150
    height = row_h * len(rows) + 10
    parts = []
    for i, (c, value, lower, upper, ref, midpoint) in enumerate(rows):
        unit = unit_text(c.get("unit"))
        tolerance = max(upper - ref, ref - lower, 0.0)
        dev_unit, factor = _deviation_unit(unit, tolerance)
        dev = (value - ref) * factor
        lo, hi = (lower - ref) * factor, (upper - ref) * factor
        guard = _guard(c, factor)
        reach = max(abs(lo), abs(hi), abs(dev) + (guard or 0.0), 1e-12) * 1.25
        x = Scale(-reach, reach, left, width - right)
        top = 8 + i * row_h
        mid = top + 18
        parts.append(f"<rect x=\"{x(lo):.2f}\" y=\"{mid - 9}\" width=\"{x(hi) - x(lo):.2f}\" "
                     f"height=\"18\" class=\"zone\"/>")
        parts.append(line(x.px0, mid, x.px1, mid, "baseline"))
        parts.append(line(x(0.0), mid - 13, x(0.0), mid + 13, "nominal"))
        verdict = _verdict_class(c)
        if guard is not None:
            parts.append(line(x(dev - guard), mid, x(dev + guard), mid, f"guard {verdict}"))
        parts.append(f"<circle cx=\"{x(dev):.2f}\" cy=\"{mid}\" r=\"6\" class=\"dot {verdict}\">"
                     f"<title>{esc(c.get('name', '?'))}: {esc(number_text(value, unit))} "
                     f"{esc(unit)}</title></circle>")
        ticks = nice_ticks(-reach, reach, 6)
        for t in ticks:
            parts.append(line(x(t), mid + 9, x(t), mid + 13, "tick"))
            parts.append(text(x(t), mid + 25, tick_text(t, ticks), anchor="middle", size=10))
        ref_word = "midpoint" if midpoint else "nominal"
        parts.append(text(left - 10, mid + 4, str(c.get("name", "?")), anchor="end", size=13,
                          css="check-name"))
        parts.append(text(left - 10, mid + 18, f"{ref_word} {number_text(ref, unit)} {unit}",
                          anchor="end", size=10, css="muted"))
        sign = "+" if dev >= 0 else ""
        parts.append(text(width - right + 10, mid + 4,
                          f"{sign}{number_text(dev, dev_unit)} {dev_unit}", size=13,
                          css=f"dev {verdict}"))
        zone = number_text(tolerance * factor, dev_unit)
        band = "" if guard is None else f", U {number_text(guard, dev_unit)} {dev_unit}"
        parts.append(text(width - right + 10, mid + 18,
                          f"{_verdict_word(c)}, ±{zone} {dev_unit} zone{band}", size=10,
                          css="muted"))
    svg = (f"<svg class=\"plot\" role=\"img\" viewBox=\"0 0 {width} {height}\" width=\"{width}\" "
           f"height=\"{height}\"><title>checks against tolerance</title>{''.join(parts)}</svg>")
    caption = ("Each check: the measured value's deviation from its nominal (or from the "
               "midpoint of its limits) with the tolerance zone shaded, and for guarded "
               "acceptance the value's guard band ± U as a bar; the scale of each row is its "
               "own, in the unit written at its right.")
    return figure(svg, caption)


# ------------------------------------------------------------------ timeline
_LANES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("motion", ("move", "rotate", "home")),
    ("capture", ("capture",)),
    ("focus", ("focus",)),
    ("edge", ("edge", "shadow")),
    ("lock", ("lock", "unlock")),
    ("call", ("call", "use_calibration")),
    ("result", ("report", "check", "budget", "save_calibration")),
    ("stop", ("abort", "internal_error", "end")),
)


def _event_title(event: dict[str, Any]) -> str:
    t = as_float(event.get("t_s")) or 0.0
    kind = event.get("event", "?")
    where = f" line {event['line']}" if "line" in event else ""
    extra = ""
    if kind == "move" and isinstance(event.get("targets_mm"), dict):
        extra = " " + ", ".join(f"{k} {number_text(v, 'mm') if isinstance(v, float) else v}"
                                for k, v in event["targets_mm"].items())
    elif kind in ("report", "check", "call") or kind == "budget":
        extra = f" {event.get('name', event.get('procedure', ''))}"
    elif kind == "capture":
        extra = f" {event.get('image') or '(not saved)'}"
    elif kind == "abort":
        extra = f": {event.get('message', '')}"
    return f"{number_text(t, 's')} s: {kind}{where}{extra}"


def timeline_figure(run: RunData) -> str | None:
    """The journal's events on wall-clock time, one lane per kind of event."""
    events = [e for e in run.journal if as_float(e.get("t_s")) is not None]
    if not events:
        return None
    t_end = max(as_float(e.get("t_s")) or 0.0 for e in events)
    lane_h, width = 24, 900
    height = lane_h * len(_LANES) + 60
    frame = Frame.make(width, height, (0.0, max(t_end, 1e-3) * 1.02), (0.0, float(len(_LANES))),
                       margin=(10, 16, 46, 80))
    parts = [frame.axes("wall-clock time since the start (s)", None, y_ticks=False)]
    lane_of = {name: i for i, (_, names) in enumerate(_LANES) for name in names}
    for i, (label, _) in enumerate(_LANES):
        y = frame.y(len(_LANES) - i - 0.5)
        parts.append(text(frame.x.px0 - 8, y + 4, label, anchor="end", size=11))
        parts.append(line(frame.x.px0, y, frame.x.px1, y, "lane"))
    # an abort is drawn last, so the end mark beside it cannot hide it
    for e in sorted(events, key=lambda e: e.get("event") in ("abort", "internal_error")):
        kind = str(e.get("event", ""))
        if kind not in lane_of:
            continue
        i = lane_of[kind]
        y = frame.y(len(_LANES) - i - 0.5)
        x = frame.x(as_float(e.get("t_s")) or 0.0)
        css = kind
        if kind == "capture" and e.get("image"):
            css = "capture saved"
        elif kind == "check" and e.get("passed") is False:
            css = "check failed"
        parts.append(f"<rect x=\"{x - 1.5:.2f}\" y=\"{y - 8:.1f}\" width=\"3\" height=\"16\" "
                     f"class=\"ev {esc(css)}\"><title>{esc(_event_title(e))}</title></rect>")
    caption = (f"The journal: {len(events)} events over {number_text(t_end, 's')} s of wall-clock "
               "time (hover a mark for its details). Saved captures are drawn dark, focus and "
               "seek frames light; a failed check or an abort is red.")
    return figure(frame.svg("".join(parts), "journal timeline"), caption)
