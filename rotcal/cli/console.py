"""The run's results as console lines: values field by field, checks with their decision
rule, the calibrations used, and a nominal pixel size flagged.

Numbers are shown to the resolution of their unit (the report's: mm to 10 nm, µm to 1 nm,
deg to 10⁻⁵ deg), uncertainties to two significant digits (the GUM, 7.2.6), a list of
quantities with its unit once, and a record (an edge, a fit) as an indented block of its
fields, one a line.
"""

from __future__ import annotations

from typing import Any

from rotcal.report.markup import is_number, plain_number, significant, unit_text
from rotcal.report.run_data import (
    as_dict,
    as_list,
    calibration_entries,
    lacks_uncertainty,
    saves_uncertainty,
)

INDENT = "    "


def quantity_text(value: object, unit: object) -> str:
    """A record value that is no record: a number, a vector or list of numbers, a list of
    vectors, a string or truth value; with its unit once."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if value is None:
        return "none"
    shown = unit_text(unit)
    text = _figures(value, shown)
    if text is None:
        return str(value)
    return f"{text} {shown}" if shown else text


def _figures(value: object, unit: str) -> str | None:
    """Numbers to the resolution of `unit` (without it), vectors and lists in brackets."""
    if is_number(value):
        return plain_number(value, unit)
    if isinstance(value, list) and all(is_number(v) for v in value):
        return "(" + ", ".join(plain_number(v, unit) for v in value) + ")"
    if isinstance(value, list):
        items = [_figures(v, unit) for v in value]
        return None if None in items else "[" + ", ".join(str(i) for i in items) + "]"
    return None


def value_lines(name: str, entry: dict[str, Any], depth: int = 0) -> list[str]:
    """`name = 1.23450 mm`, or for a record `name: line fit` and its fields below it, each
    as `name.field = …`; a list of records item by item (`name[0]: …`)."""
    pad = INDENT * depth
    value = entry.get("value")
    if isinstance(value, dict):
        kind = entry.get("kind") or "record"
        lines = [f"{pad}{name}: {kind}"]
        for key, item in value.items():
            lines += value_lines(f"{name}.{key}", _entry(item), depth + 1)
        return lines
    if isinstance(value, list) and any(isinstance(v, dict) for v in value):
        lines = [f"{pad}{name}: a list of {len(value)}"]
        for i, item in enumerate(value):
            lines += value_lines(f"{name}[{i}]", _entry(item), depth + 1)
        return lines
    return [f"{pad}{name} = {quantity_text(value, entry.get('unit'))}"]


def reported_lines(name: str, entry: dict[str, Any]) -> list[str]:
    """A reported value: its lines, the first with its uncertainty (or a mark that it has
    none, run_data.lacks_uncertainty) and its description."""
    lines = value_lines(name, entry)
    uncertainty = entry.get("uncertainty")
    if isinstance(uncertainty, dict):
        lines[0] += " " + uncertainty_text(uncertainty)
    elif lacks_uncertainty(name, entry):
        lines[0] += " (no uncertainty)"
    description = entry.get("description")
    if isinstance(description, str) and description:
        lines[0] += f" — {description}"
    return lines


def uncertainty_text(uncertainty: dict[str, Any]) -> str:
    """`± 0.98 µm (k = 2)`: the expanded uncertainty and its coverage factor."""
    expanded = uncertainty.get("U")
    shown = significant(expanded) if is_number(expanded) else "?"
    unit = unit_text(uncertainty.get("unit"))
    k = uncertainty.get("k")
    coverage = f"k = {k:g}" if is_number(k) else "k not stated"
    return f"± {shown}{' ' + unit if unit else ''} ({coverage})"


def check_line(check: dict[str, Any]) -> str:
    """`check X0 (line 112): 204.83312 mm, limits [202.3, 207.3] mm: pass (simple acceptance)`"""
    unit = unit_text(check.get("unit"))
    tail = f" {unit}" if unit else ""
    value = check.get("value")
    measured = plain_number(value, unit) if is_number(value) else "?"
    limits = ", ".join(_limit(check.get(k), unit) for k in ("lower", "upper"))
    guard = check.get("guard")
    guarded = f", guard band {significant(guard)}{tail}" if is_number(guard) else ""
    passed = bool(check.get("passed"))
    verdict = str(check.get("verdict") or ("pass" if passed else "fail"))
    rule = check.get("rule") or "simple acceptance"
    line = f" (line {check['line']})" if "line" in check else ""
    return (f"check {check.get('name', '?')}{line}: {measured}{tail}, limits [{limits}]{tail}"
            f"{guarded}: {verdict if passed else verdict.upper()} ({rule})")


def calibration_lines(used: dict[str, Any]) -> list[str]:
    """A stored calibration the run read, and every value the store holds for it."""
    head = (f"calibration #{used.get('id', '?')} used: {used.get('program', '?')}, saved "
            f"{used.get('saved_at', '?')}")
    values = as_dict(used.get("values"))
    lines = [head + ("" if saves_uncertainty(values) else " (no uncertainty saved with it)")]
    for name, entry in calibration_entries(values):
        lines += value_lines(name, entry, 1)
    return lines


def nominal_pixel_line(nominal: dict[str, Any]) -> str:
    places = ", ".join(str(p) for p in as_list(nominal.get("read_at")))
    value = nominal.get("value")
    shown = plain_number(value, "mm/px") if is_number(value) else "?"
    return (f"note: the pixel size is the camera's nominal {shown} mm/px (its data sheet, "
            f"camera_pixel_size() at {places}), not a calibrated one: no stored pixel-size "
            "calibration was read")


def _limit(value: object, unit: str) -> str:
    """A limit or guard as the program gave it: the unit's resolution, trailing zeros cut."""
    if not is_number(value):
        return "?"
    text = plain_number(value, unit)
    return text.rstrip("0").rstrip(".") if "." in text and "e" not in text else text


def _entry(item: object) -> dict[str, Any]:
    return item if isinstance(item, dict) and "value" in item else {"value": item, "unit": None}

