"""Whatever shape a record's content has, the report is written (and says what it can)."""

from __future__ import annotations

import json
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.report import build_report, load_run

scalars = st.none() | st.booleans() | st.integers(-10**6, 10**6) | st.floats(
    allow_nan=False, allow_infinity=False) | st.text(max_size=8)
json_values = st.recursive(scalars, lambda inner: st.lists(inner, max_size=4) | st.dictionaries(
    st.text(max_size=6), inner, max_size=4), max_leaves=12)
KEYS = ("status", "error", "values", "checks", "calibration", "budgets", "provenance")


def records_of(*keys: str) -> st.SearchStrategy[dict[str, Any]]:
    """Objects with some of `keys`, each holding anything."""
    return st.fixed_dictionaries({}, optional={k: json_values for k in keys})


shaped = {
    "status": st.sampled_from(["completed", "aborted"]) | json_values,
    "error": records_of("message", "file", "line", "column") | json_values,
    "values": st.dictionaries(st.text(max_size=6), records_of("value", "unit", "kind"),
                              max_size=4),
    "checks": st.lists(records_of("name", "value", "nominal", "lower", "upper", "unit",
                                  "passed", "line"), max_size=3),
    "calibration": records_of("origin_mm", "direction", "store", "yaw_deg"),
    "budgets": st.lists(st.fixed_dictionaries({"components": st.lists(records_of(
        "component", "type", "value", "n", "u", "sensitivity", "contribution"), max_size=3)},
        optional={k: json_values for k in ("name", "unit", "uc", "k", "U", "monte_carlo")}),
        max_size=2),
    "provenance": records_of("program", "program_file", "program_text", "included_files",
                             "machine", "scene", "parameters", "overrides", "seed",
                             "calibrations_used", "start_time", "wall_time_s"),
}
FIELDS = ("line", "image", "samples", "offset_px", "angle_deg", "orientation", "polarity",
          "readings_mm", "table_deg", "best_mm", "lower_mm", "upper_mm", "t_s", "file",
          "name", "passed", "targets_mm", "message")
EVENTS = ("start", "move", "capture", "focus", "edge", "check", "report", "abort", "end",
          "lock", "call")
events = st.fixed_dictionaries({"event": st.sampled_from(EVENTS)},
                               optional={k: json_values for k in FIELDS})


@given(result=st.fixed_dictionaries({}, optional={k: json_values | shaped[k] for k in KEYS}),
       journal=st.lists(events, max_size=8))
def test_any_record_content_gives_a_report(tmp_path_factory: pytest.TempPathFactory,
                                           result: dict[str, Any],
                                           journal: list[dict[str, Any]]) -> None:
    folder = tmp_path_factory.mktemp("any")
    (folder / "result.json").write_text(json.dumps(result))
    (folder / "journal.jsonl").write_text("".join(json.dumps(e) + "\n" for e in journal))
    html = build_report(load_run(folder))
    assert html.startswith("<!DOCTYPE html>") and html.rstrip().endswith("</html>")
