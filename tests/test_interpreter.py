"""The interpreter over the scripted fake machine: values, control, locks, abort."""

from __future__ import annotations

import contextlib
import errno
import math
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any
from unittest import mock

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, initialize, invariant, precondition, rule

from rotcal.check import check
from rotcal.interpreter import RunOutcome
from rotcal.loader import load_program
from rotcal.pngbits import read_significant_bits
from rotcal.store import SqliteStore
from rotcal.vision import Region, read_grey
from tests.fakes import FakeMachine, FakeVision
from tests.helpers import journal, result_json, run_text, write


def _shown(entry: Any) -> dict[str, object]:
    """A reported value's figure and unit (its description and uncertainty left out)."""
    return {"value": entry["value"], "unit": entry["unit"]}


def test_values_units_and_report(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
program "values"
param L = 20 mm "thickness"
k = 1.15 um/px
a = k * 4 px
lengths = []
repeat 3 as i
    append lengths L + i * 1 um
end
m = mean(lengths)
s_um = stdev(lengths)
v = (1 mm, 2 mm, 3 mm) * 2
n = v.z
ok = n > 5 mm and not (n > 7 mm)
report a, m, s_um, v, n, ok
""")
    assert outcome.status == "completed" and outcome.exit_code == 0
    values = outcome.result["values"]
    assert _shown(values["a"]) == {"value": pytest.approx(0.0046), "unit": "mm"}
    assert values["m"]["value"] == pytest.approx(20.001)
    assert _shown(values["s_um"]) == {"value": pytest.approx(1.0), "unit": "µm"}
    assert _shown(values["v"]) == {"value": [2.0, 4.0, 6.0], "unit": "mm"}
    assert _shown(values["ok"]) == {"value": True, "unit": None}


def test_records_written_by_the_program_are_listed_appended_and_reported(
        tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
program "holes"
names = ["H1", "H2"]
holes = []
repeat 2 as i
    p = (i * 1 mm, 2 mm, -0.5 mm)
    append holes {name: names[i], diameter: 0.5 mm + i * 10 um, position: p, \\
                  axis_angle: 30 deg + i * 1 deg}
end
d1 = holes[1].diameter
same = holes[0] == {position: (0 mm, 2 mm, -0.5 mm), name: "H1", diameter: 0.5 mm, \\
                    axis_angle: 30 deg}
gap_um = {gap_um: 3 um}
report holes, d1, same, gap_um
""")
    assert outcome.status == "completed" and outcome.exit_code == 0
    values = outcome.result["values"]
    assert _shown(values["d1"]) == {"value": pytest.approx(0.51), "unit": "mm"}
    assert values["same"]["value"] is True
    holes = values["holes"]
    assert holes["unit"] is None and len(holes["value"]) == 2
    second = holes["value"][1]
    assert second["kind"] == "record" and second["unit"] is None
    assert list(second["value"]) == ["name", "diameter", "position", "axis_angle"]
    fields = second["value"]
    assert fields["name"] == {"value": "H2", "unit": None}
    assert fields["diameter"] == {"value": pytest.approx(0.51), "unit": "mm"}
    assert fields["position"] == {"value": [1.0, 2.0, -0.5], "unit": "mm"}
    assert fields["axis_angle"] == {"value": pytest.approx(31.0), "unit": "deg"}
    assert values["gap_um"]["value"]["gap_um"] == {"value": pytest.approx(3.0), "unit": "µm"}
    assert result_json(tmp_path)["values"]["holes"]["value"][0]["value"]["name"]["value"] == "H1"


def test_procedures_if_for(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
procedure half(a, b)
    return (a + b) / 2
end
procedure sign(x)
    if x > 0 mm
        return 1
    elif x < 0 mm
        return -1
    else
        return 0
    end
end
total = 0
for x in [3 mm, -2 mm, 0 mm]
    total = total + sign(x)
end
h = half(1 mm, 2 mm)
report total, h
""")
    assert outcome.result["values"]["total"]["value"] == 0
    assert _shown(outcome.result["values"]["h"]) == {"value": 1.5, "unit": "mm"}


def test_checks_are_recorded_and_failing_gives_exit_4(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
length = 80.004 mm
check length within 80 mm ± 10 um
check length between 79.99 mm and 80.003 mm
""")
    checks = outcome.result["checks"]
    assert [c["passed"] for c in checks] == [True, False]
    assert [c["verdict"] for c in checks] == ["pass", "fail"]
    assert {c["rule"] for c in checks} == {"simple acceptance"}
    # shown in the tolerance's unit (µm), the second in its limits' (mm)
    assert checks[0]["lower"] == pytest.approx(79990) and checks[0]["unit"] == "µm"
    assert checks[1]["upper"] == pytest.approx(80.003) and checks[1]["unit"] == "mm"
    assert outcome.exit_code == 4


def test_a_reported_value_carries_its_description_and_uncertainty(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
length = 80.0021 mm
again = length
gap = 3 mm
budget length_um "one length"
    gauge = type B normal 4 um
    coverage 2
end
report length ± length_um "the block's length", gap ± 0.5 um, length_um
report gap "the gap, unstated", again ± length_um.U
""")
    values = outcome.result["values"]
    length = values["length"]
    assert length["description"] == "the block's length"
    # from a budget: its U (normal half-width 4 µm is u = 2 µm, U = 4 µm) and k, in µm
    assert length["uncertainty"] == {"U": pytest.approx(4.0), "k": 2.0, "unit": "µm",
                                     "budget": "length_um"}
    assert values["again"]["uncertainty"]["k"] == 2.0  # `length_um.U` is the budget's U too
    assert values["length_um"]["uncertainty"] is None and values["length_um"][
        "description"] is None
    # reported twice, the gap keeps the last: no uncertainty stated then
    assert values["gap"]["uncertainty"] is None
    assert values["gap"]["description"] == "the gap, unstated"
    first_gap = next(e for e in journal(tmp_path) if e["event"] == "report"
                     and e["name"] == "gap")
    # a plain quantity: k not known; shown in the unit it is written in
    assert first_gap["uncertainty"] == {"U": pytest.approx(0.5), "k": None, "unit": "µm",
                                        "budget": None}


def test_guarded_acceptance_decides_after_iso_14253_1(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
U = 2 um
inside = 80.006 mm
near_inside = 80.009 mm
near_outside = 80.011 mm
outside = 80.013 mm
check inside within 80 mm ± 10 um guard U
check near_inside within 80 mm ± 10 um guard U
check near_outside between 79.99 mm and 80.01 mm guard U
check outside within 80 mm ± 10 um guard U
check near_inside within 80 mm ± 10 um
""")
    checks = outcome.result["checks"]
    assert [(c["passed"], c["verdict"]) for c in checks] == [
        (True, "conforms"), (False, "not proven"), (False, "not proven"),
        (False, "does not conform"), (True, "pass")]
    assert [c["rule"] for c in checks] == ["guarded acceptance"] * 4 + ["simple acceptance"]
    assert checks[0]["guard"] == pytest.approx(2.0) and checks[0]["unit"] == "µm"
    assert checks[2]["guard"] == pytest.approx(0.002) and checks[2]["unit"] == "mm"
    assert checks[4]["guard"] is None
    assert outcome.exit_code == 4


def test_a_guard_band_of_another_unit_or_negative_aborts_at_run_time(tmp_path: Path) -> None:
    store = SqliteStore(tmp_path / "cal.sqlite")
    run_text(tmp_path / "a", 'program "spread"\nsave calibration spread_deg 2 deg\n',
             store=store)
    # a stored calibration's fields are known only at run time
    outcome, _ = run_text(tmp_path / "b", """\
gap = 3 mm
check gap within 3 mm ± 10 um guard calibration().spread_deg
""", store=store)
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["line"] == 2 and outcome.error["column"] == 37
    assert outcome.error["message"] == (
        "'gap' is a quantity in mm but its guard band is a quantity in deg")
    outcome, _ = run_text(tmp_path / "c", """\
gap = 3 mm
g = reading X - 1 mm
check gap within 3 mm ± 10 um guard g
""")
    assert outcome.error is not None and outcome.error["line"] == 3
    assert outcome.error["message"] == "a guard band cannot be negative (-1 mm)"


def test_an_uncertainty_on_a_value_that_is_no_quantity_is_refused(tmp_path: Path) -> None:
    """Refused by the checker where it knows the value's type, else at run time."""
    text = """\
procedure label()
    return "block A"
end
name = label()
report name ± 1 um
"""
    message = "only a quantity carries an uncertainty; 'name' is a string"
    path = write(tmp_path, text)
    loaded = load_program(path, path.name)
    assert loaded.unit is not None
    errors = check(loaded.unit).errors
    if errors:
        assert [(d.message, d.span.line) for d in errors] == [(message, 5)]
        return
    outcome, _ = run_text(tmp_path, text)
    assert outcome.error is not None and outcome.exit_code == 3
    assert (outcome.error["message"], outcome.error["line"]) == (message, 5)


def test_a_check_is_shown_in_its_tolerance_unit(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
param tol = 10 um "the tolerance"
param lengths = (80 mm, 40 mm, 20 mm) "nominal lengths"
E = -29.6 nm
gap_mm = 0.0031 mm
tilt = 0.004 deg
L = 40.0021 mm
check E within 0 mm ± tol
check E between -2 * tol and 2 * tol
check gap_mm within 0 mm ± 10 um
check tilt within 0 deg ± 30 arcsec
check L within lengths.y ± 0.1 mm / 2
""")
    checks = outcome.result["checks"]
    assert [c["unit"] for c in checks] == ["µm", "µm", "mm", "arcsec", "mm"]
    assert checks[0]["value"] == pytest.approx(-0.0296)
    assert checks[1]["lower"] == pytest.approx(-20.0)
    assert checks[3]["upper"] == pytest.approx(30.0)


def test_motion_goes_through_the_machine_in_order(tmp_path: Path) -> None:
    outcome, machine = run_text(tmp_path, """\
rotate table to 90 deg
move X to 10 mm, Y to 20 mm
move Z by 5 mm
lock X
unlock X
rotate table by -45 deg
y = reading Y
t = reading table
report y, t
""")
    assert outcome.status == "completed"
    calls = machine.motion_calls()
    assert calls[0] == ("rotate", pytest.approx(90.0))
    assert calls[1] == ("move", {"X": 10.0, "Y": 20.0})
    assert calls[2] == ("move", {"Z": 5.0})
    assert calls[3:5] == [("lock", "X"), ("unlock", "X")]
    assert calls[5] == ("rotate", pytest.approx(45.0))
    assert outcome.result["values"]["t"]["value"] == pytest.approx(45.0)


def test_focus_and_seek(tmp_path: Path) -> None:
    machine = FakeMachine()
    vision = FakeVision(focus_at_mm=120.0, edge_band_mm=(3.0, 4.0), machine=machine)
    outcome, _ = run_text(tmp_path, """\
move X to 119 mm
x1 = focus along X within ± 2 mm
e = seek Y by 1 mm until edge vertical within 10 mm
y1 = reading Y
off = e.offset
report x1, y1, off
""", machine, vision)
    values = outcome.result["values"]
    assert _shown(values["x1"]) == {"value": 120.0, "unit": "mm"}
    assert _shown(values["y1"]) == {"value": 3.0, "unit": "mm"}
    assert _shown(values["off"]) == {"value": 3.25, "unit": "px"}


def test_shadow_measures_the_last_capture_and_is_journalled(tmp_path: Path) -> None:
    vision = FakeVision(shadow_fraction=0.4, shadow_u_px=-20.0)
    outcome, _ = run_text(tmp_path, """\
capture
s = shadow in region(0 px, 0 px, 8 px, 8 px)
fraction = s.fraction
u = s.u
report fraction, u
""", vision=vision)
    values = outcome.result["values"]
    assert values["fraction"]["value"] == pytest.approx(0.4)
    assert _shown(values["u"]) == {"value": -20.0, "unit": "px"}
    logged = [e for e in journal(tmp_path) if e["event"] == "shadow"]
    assert len(logged) == 1 and logged[0]["fraction"] == pytest.approx(0.4)
    assert logged[0]["image"] is not None
    # the region, in pixels, and the fake camera's 8-bit full scale reach the vision module
    assert vision.shadow_asked == [(Region(0, 0, 8, 8), 255.0)]


def test_each_frame_s_bit_depth_is_journaled_and_stated_in_its_saved_image(
        tmp_path: Path) -> None:
    """A Mono12 camera's frames: every capture event (saved or not) carries 12, each saved
    image states it in its sBIT chunk with the pixels as they came, and the vision module
    measures against 4095."""
    frame = np.full((48, 64), 3000, np.uint16)
    machine = FakeMachine(frame_pixels=frame, frame_bits=12)
    vision = FakeVision(edge_band_mm=(2.0, 4.0), machine=machine)
    outcome, _ = run_text(tmp_path, """\
capture
s = shadow
e = seek Y by 1 mm until edge vertical within 10 mm
report s, e
""", machine, vision)
    assert outcome.exit_code == 0, outcome.error
    events = journal(tmp_path)
    captures = [e for e in events if e["event"] == "capture"]
    assert len(captures) == 4 and {c["bit_depth"] for c in captures} == {12}
    saved = [captures[0]["image"], next(e for e in events if e["event"] == "seek_found")[
        "image"]]
    assert saved == ["images/capture_0001.png", "images/capture_0002.png"]
    for name in saved:
        assert read_significant_bits(tmp_path / "run" / name) == 12
        assert np.array_equal(read_grey(tmp_path / "run" / name), frame)
    assert vision.shadow_asked == [(None, 4095.0)]


def test_shadow_before_any_capture_aborts(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, "s = shadow\nreport s\n")
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["line"] == 1 and "before 'shadow'" in outcome.error["message"]


def test_a_focus_capture_count_reaches_the_autofocus(tmp_path: Path) -> None:
    vision = FakeVision(focus_at_mm=120.0)
    outcome, _ = run_text(tmp_path, """\
n = 4
move X to 119 mm
a = focus along X within ± 2 mm
b = focus along X within ± 2 mm captures 2 * n + 1
report a, b
c = focus along X within ± 2 mm captures n
""", vision=vision)
    assert vision.focus_captures == [15, 9]   # the default, then the program's
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["line"] == 6
    assert "capture count must be a whole number of at least 7, not 4" in outcome.error[
        "message"]


def test_seek_that_runs_out_aborts_naming_the_statement(tmp_path: Path) -> None:
    machine = FakeMachine()
    vision = FakeVision(edge_band_mm=(50.0, 60.0), machine=machine)
    outcome, _ = run_text(tmp_path, "x = 1\nreport x\n"
                          "e = seek Y by 1 mm until edge vertical within 5 mm\nreport e\n",
                          machine, vision)
    assert outcome.status == "aborted" and outcome.exit_code == 3
    assert outcome.error is not None
    assert outcome.error["line"] == 3 and "no vertical edge within 5 mm" in outcome.error[
        "message"]
    assert outcome.result["values"]["x"]["value"] == 1  # kept


def test_fault_mid_run_keeps_journal_and_partial_record(tmp_path: Path) -> None:
    machine = FakeMachine(fail_on_call=3)
    outcome, _ = run_text(tmp_path, """\
move X to 1 mm
a = reading X
report a
move X to 2 mm
move X to 3 mm
move X to 4 mm
""", machine)
    assert outcome.exit_code == 3
    result = result_json(tmp_path)
    assert result["status"] == "aborted"
    assert result["error"]["line"] == 5 and result["error"]["column"] == 1
    assert "scripted fault" in result["error"]["message"]
    assert result["values"]["a"]["value"] == 1.0
    events = [e["event"] for e in journal(tmp_path)]
    assert events[:4] == ["start", "move", "report", "move"]
    assert events[-2:] == ["abort", "end"]
    assert ("stop",) in machine.calls  # motion stopped on abort


class WarningMachine(FakeMachine):
    """A machine whose server warns on every move, as an I++ DME server may."""

    def move_to(self, targets: Mapping[str, float]) -> None:
        self.notices.append(f"CMM: warning on the move to {dict(targets)}")
        super().move_to(targets)


def test_driver_warnings_are_journaled_at_the_statement_that_drew_them(tmp_path: Path) -> None:
    machine = WarningMachine(fail_on_call=2)
    outcome, _ = run_text(tmp_path, """\
move X to 1 mm
a = reading X
move X to 2 mm
""", machine)
    assert outcome.exit_code == 3  # the second move fails, after its warning
    warnings = [e for e in journal(tmp_path) if e["event"] == "machine_warning"]
    assert [(w["line"], w["message"]) for w in warnings] == [
        (1, "CMM: warning on the move to {'X': 1.0}"),
        (3, "CMM: warning on the move to {'X': 2.0}")]  # journaled though its move failed
    assert machine.take_notices() == []


class WarnedMachine(FakeMachine):
    """A machine warned while it connected, and again by its own stop."""

    def stop(self) -> None:
        super().stop()
        self.notices.append("CMM: warning answering AbortE()")


def test_warnings_from_connecting_and_from_the_stop_are_journaled(tmp_path: Path) -> None:
    machine = WarnedMachine(fail_on_call=1, notices=["CMM: the GoTo speed is 50 mm/s"])
    outcome, _ = run_text(tmp_path, "move X to 1 mm\n", machine)
    assert outcome.exit_code == 3
    events = [(e["event"], e.get("message")) for e in journal(tmp_path)]
    assert events[:2] == [("start", None), ("machine_warning", "CMM: the GoTo speed is 50 mm/s")]
    stop = events.index(("machine_stop", None))
    assert events[stop + 1] == ("machine_warning", "CMM: warning answering AbortE()")


def test_assert_aborts_with_its_message(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, 'x = 3 mm\nassert x < 1 mm "x too large"\nreport x\n')
    assert outcome.error is not None and outcome.error["message"] == (
        "assertion failed: x too large")
    assert outcome.error["line"] == 2


def test_runtime_unit_error_is_located(tmp_path: Path) -> None:
    """A unit the checker cannot know (a stored calibration's field) is refused at run time."""
    store = SqliteStore(tmp_path / "store.sqlite")
    store.save("offsets", str(tmp_path), {"offset": {"value": 2.0, "unit": "deg"}}, {})
    outcome, _ = run_text(tmp_path, """\
procedure f(a)
    return a + 1 mm
end
x = f(calibration("offsets").offset)
report x
""", store=store)
    assert outcome.error is not None
    assert outcome.error["line"] == 2 and outcome.error["column"] == 12
    assert "cannot add deg and mm" in outcome.error["message"]


def test_save_calibration(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, """\
o = (204.8 mm, 278.5 mm, -10.3 mm)
k_mm = 1.15 um/px * 1 px
save calibration origin o, direction (0, 0, 2), k_mm k_mm
""")
    calibration = outcome.result["calibration"]
    assert calibration["origin_mm"] == pytest.approx([204.8, 278.5, -10.3])
    assert calibration["direction"] == [0.0, 0.0, 1.0]
    assert calibration["k_mm"]["value"] == pytest.approx(0.00115)


def test_overrides_replace_defaults(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, 'param L = 20 mm "thickness"\nx = L\nreport x\n',
                          overrides={"L": "20.0012mm"})
    assert outcome.result["values"]["x"]["value"] == pytest.approx(20.0012)


# ---------------------------------------------------------------- stateful reference model

AXES = ("X", "Y", "Z")


class ProgramsAgainstAModel(RuleBasedStateMachine):
    """Grows a program statement by statement beside a plain model of what it must do.

    The model tracks positions, locks, table angle and variables in plain floats and writes
    the machine calls it expects; `run` executes the program on a fresh fake machine and
    compares the call trace and the reported values.
    """

    def __init__(self) -> None:
        super().__init__()
        self.lines: list[str] = []
        self.expected: list[tuple[object, ...]] = []
        self.positions = {a: 0.0 for a in AXES}
        self.locked: set[str] = set()
        self.variables: dict[str, float] = {}
        self.angle = 0.0
        self.runs = 0

    @initialize()
    def start(self) -> None:
        self.lines.append('program "model"')

    @rule(axis=st.sampled_from(AXES), position=st.integers(0, 500_000))
    def move_to(self, axis: str, position: int) -> None:
        if axis in self.locked:
            return
        value = position / 1000
        self.lines.append(f"move {axis} to {value!r} mm")
        self.expected.append(("move", {axis: value}))
        self.positions[axis] = value

    @rule(axis=st.sampled_from(AXES), delta=st.integers(-5_000, 5_000))
    def move_by(self, axis: str, delta: int) -> None:
        target = self.positions[axis] + delta / 1000
        if axis in self.locked or not 0.0 <= target <= 500.0:
            return
        self.lines.append(f"move {axis} by {delta / 1000!r} mm")
        self.expected.append(("move", {axis: target}))
        self.positions[axis] = target

    @rule(axis=st.sampled_from(AXES))
    def lock(self, axis: str) -> None:
        self.lines.append(f"lock {axis}")
        self.expected.append(("lock", axis))
        self.locked.add(axis)

    @rule(axis=st.sampled_from(AXES))
    def unlock(self, axis: str) -> None:
        self.lines.append(f"unlock {axis}")
        self.expected.append(("unlock", axis))
        self.locked.discard(axis)

    @rule(angle=st.integers(-360, 360))
    def rotate(self, angle: int) -> None:
        self.lines.append(f"rotate table to {angle} deg")
        value = math.degrees(angle * (math.pi / 180.0))
        self.expected.append(("rotate", value))
        self.angle = value

    @rule(name=st.sampled_from(["p", "q", "r"]), a=st.integers(-1000, 1000),
          b=st.integers(1, 1000), op=st.sampled_from(["+", "-", "*", "/"]))
    def assign(self, name: str, a: int, b: int, op: str) -> None:
        self.lines.append(f"{name} = {a} um {op} {b} um" if op in "+-" else
                          f"{name} = {a} {op} {b}")
        x, y = (a * 1e-3, b * 1e-3) if op in "+-" else (float(a), float(b))
        self.variables[name] = {"+": x + y, "-": x - y, "*": x * y, "/": x / y}[op]

    @precondition(lambda self: self.runs < 3 and len(self.lines) > 1)
    @rule()
    def run(self) -> None:
        self.runs += 1

        names = sorted(self.variables)
        report = [f"report {', '.join(names)}"] if names else []
        text = "\n".join([*self.lines, *report]) + "\n"
        with tempfile.TemporaryDirectory() as tmp:
            machine = FakeMachine()
            outcome, _ = run_text(Path(tmp), text, machine, FakeVision(machine=machine))
        assert outcome.status == "completed", outcome.error
        assert machine.motion_calls() == self.expected
        for name in names:
            assert outcome.result["values"][name]["value"] == pytest.approx(
                self.variables[name], rel=1e-12, abs=1e-15)

    @invariant()
    def locked_axes_never_planned_to_move(self) -> None:
        moved_while_locked = set()
        locked: set[str] = set()
        for call in self.expected:
            if call[0] == "lock":
                locked.add(str(call[1]))
            elif call[0] == "unlock":
                locked.discard(str(call[1]))
            elif call[0] == "move":
                targets = call[1]
                assert isinstance(targets, dict)
                moved_while_locked |= set(targets) & locked
        assert not moved_while_locked


TestProgramsAgainstAModel = ProgramsAgainstAModel.TestCase
TestProgramsAgainstAModel.settings = settings(max_examples=15, stateful_step_count=25)


def test_later_defaults_follow_an_override(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, 'param W = 40 mm "width"\nparam span = W / 2 - 6.5 mm "s"\n'
                          "x = span\nreport x\n", overrides={"W": "30mm"})
    assert outcome.result["values"]["x"]["value"] == pytest.approx(8.5)


@pytest.mark.parametrize(("line", "message"), [
    ("check W within c.nominal ± c.angle", "the nominal is a quantity in mm but the tolerance "
                                          "is a quantity in deg"),
    ("check W within c.nominal ± c.plain", "the nominal is a quantity in mm but the tolerance "
                                          "is a number"),
    ("check W between c.nominal and c.angle", "'W' is a quantity in mm but a limit is a "
                                             "quantity in deg"),
    ("s = sin(c.plain)", "sin() takes an angle, not a number (3): write 3 deg"),
    ("w_deg = c.nominal", "'w_deg' says deg but its value is in mm"),
    ("b = c.nominal < c.angle", "cannot compare mm and deg"),
])
def test_units_never_guessed_at_run_time(tmp_path: Path, line: str, message: str) -> None:
    """Where the checker cannot know a unit (a stored calibration's fields), the run aborts
    (exit 3) rather than guess: a tolerance, a limit, an angle, a name's suffix."""
    store = SqliteStore(tmp_path / "store.sqlite")
    store.save("limits", str(tmp_path), {"nominal": {"value": 20.0, "unit": "mm"},
                                         "angle": {"value": 5.0, "unit": "deg"},
                                         "plain": {"value": 3.0, "unit": "1"}}, {})
    outcome, _ = run_text(tmp_path, f'c = calibration("limits")\nW = 20.001 mm\n{line}\n'
                                    "report W\n", store=store)
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["line"] == 3
    assert message in outcome.error["message"]
    assert result_json(tmp_path)["checks"] == []


CHAIN_LIBRARY = """\
procedure inner(d)
    here = reading X
    move X by d
    return here
end

procedure outer(d)
    twice = 2 * d
    return inner(twice)
end
"""
CHAIN_MAIN = """\
include "lib/moves.mprog"
x = 3 mm
report x
y = 4 mm
move X to 100 mm
r = outer(300 mm)
report r, y
"""


def _chain_run(tmp: Path) -> tuple[dict[str, object], list[dict[str, object]]]:
    write(tmp, CHAIN_LIBRARY, "lib/moves.mprog")
    outcome, _ = run_text(tmp, CHAIN_MAIN)  # the fake's X travel ends at 500 mm
    assert outcome.exit_code == 3
    return result_json(tmp), journal(tmp)


def test_an_error_in_a_procedure_names_the_calls_that_led_there(tmp_path: Path) -> None:
    result, _ = _chain_run(tmp_path)
    error = result["error"]
    assert isinstance(error, dict)
    assert (error["file"], error["line"], error["column"]) == ("lib/moves.mprog", 3, 5)
    assert error["called_from"] == [
        {"file": "lib/moves.mprog", "line": 9, "column": 12, "procedure": "inner"},
        {"file": "prog.mprog", "line": 6, "column": 5, "procedure": "outer"}]


def test_journal_events_inside_a_procedure_carry_the_chain(tmp_path: Path) -> None:
    _, events = _chain_run(tmp_path)
    by_kind = {str(e["event"]): e for e in events}
    assert "called_from" not in by_kind["report"]  # the main program's own line
    assert by_kind["call"]["procedure"] == "inner"  # the last call: made inside outer
    assert by_kind["call"]["called_from"] == [
        {"file": "prog.mprog", "line": 6, "column": 5, "procedure": "outer"}]
    failing_move = [e for e in events if e["event"] == "move"][-1]
    assert (failing_move["file"], failing_move["line"]) == ("lib/moves.mprog", 3)
    assert [c["procedure"] for c in failing_move["called_from"]] == ["inner", "outer"]  # type: ignore[attr-defined]
    assert by_kind["abort"]["called_from"] == result_json(tmp_path)["error"]["called_from"]


def test_an_aborted_run_keeps_its_values_marked_not_reported(tmp_path: Path) -> None:
    result, _ = _chain_run(tmp_path)
    values = result["values"]
    assert isinstance(values, dict)
    assert {k: _shown(v) for k, v in values.items()} == {
        "x": {"value": 3.0, "unit": "mm"}}  # reported: as before
    assert result["unreported_values"] == [
        {"name": "y", "procedure": None, "value": 4.0, "unit": "mm"},
        {"name": "d", "procedure": "outer", "value": 300.0, "unit": "mm"},
        {"name": "twice", "procedure": "outer", "value": 600.0, "unit": "mm"},
        {"name": "d", "procedure": "inner", "value": 600.0, "unit": "mm"},
        {"name": "here", "procedure": "inner", "value": 100.0, "unit": "mm"}]


def test_a_value_changed_after_its_report_is_kept_too(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, "x = 1 mm\nreport x\nx = 2 mm\nassert x < 1 mm \"big\"\n")
    assert outcome.exit_code == 3
    assert outcome.result["values"]["x"]["value"] == 1.0
    assert outcome.result["unreported_values"] == [
        {"name": "x", "procedure": None, "value": 2.0, "unit": "mm"}]


def test_a_completed_run_has_no_unreported_values(tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, "x = 1 mm\ny = x * 2\nreport y\n")
    assert outcome.status == "completed" and "unreported_values" not in outcome.result


def test_calibrations_used_are_listed_once_with_their_saved_values(tmp_path: Path) -> None:
    store = SqliteStore(tmp_path / "cal.sqlite")
    run_text(tmp_path / "a", """\
program "calibrate"
save calibration origin (204.8 mm, 278.5 mm, -10.3 mm), direction (0, 0, 1), u_X0_um 0.5 um
""", store=store)
    outcome, _ = run_text(tmp_path / "b", """\
first = calibration("calibrate")
again = calibration()
x = first.origin.x + again.origin.x
report x
""", store=store)
    (used,) = outcome.result["provenance"]["calibrations_used"]
    assert used["id"] == 1 and used["program"] == "calibrate"
    assert used["values"] == {"origin_mm": [204.8, 278.5, -10.3], "direction": [0.0, 0.0, 1.0],
                              "u_X0_um": {"value": pytest.approx(0.5), "unit": "µm"}}


def test_a_nominal_pixel_size_is_flagged_unless_a_pixel_calibration_is_read(
        tmp_path: Path) -> None:
    program = """\
k = camera_pixel_size()
if has_calibration("pixel")
    k = k * calibration("pixel").k_ratio
end
report k
"""
    store = SqliteStore(tmp_path / "cal.sqlite")
    outcome, _ = run_text(tmp_path / "a", program, store=store)
    flagged = outcome.result["provenance"]["nominal_pixel_size"]
    assert flagged == {"value": 0.00115, "unit": "mm/px", "read_at": ["prog.mprog:1"]}
    events = [e for e in journal(tmp_path / "a") if e["event"] == "nominal_pixel_size"]
    assert [(e["line"], e["value"]) for e in events] == [(1, 0.00115)]
    run_text(tmp_path / "b", 'program "pixel"\nsave calibration pixel_size 1.1 um/px, '
                             "k_ratio 1.1 um/px / camera_pixel_size()\n", store=store)
    outcome, _ = run_text(tmp_path / "c", program, store=store)
    assert "nominal_pixel_size" not in outcome.result["provenance"]
    assert outcome.result["values"]["k"]["value"] == pytest.approx(0.0011)


_ENDING = """\
program "ending"
repeat 4 as i
    rotate table to i * 90 deg
    move X to 190 mm + i * 1 mm, Y to 280 mm, Z to 5 mm
    capture
    e = edge vertical
end
x = reading X
report x
check x within 193 mm ± 1 um
save calibration origin (x, x, x), direction (0, 0, 1)
"""


class _FailingWrites:
    """Every write of a run record (journal lines, images, result.json) counted; the n-th
    fails once with a full disk."""

    def __init__(self, fail_at: int | None) -> None:
        self.fail_at = fail_at
        self.count = 0
        self.patches = contextlib.ExitStack()

    def _counted(self, write: Any) -> Any:
        def counted(*args: Any, **kwargs: Any) -> Any:
            self.count += 1
            if self.count == self.fail_at:
                raise OSError(errno.ENOSPC, "No space left on device")
            return write(*args, **kwargs)

        return counted

    def __enter__(self) -> _FailingWrites:
        from rotcal import record

        for owner, name in ((record.RunRecord, "journal"), (record.RunRecord, "save_image"),
                            (record, "write_json_atomic")):
            self.patches.enter_context(mock.patch.object(
                owner, name, autospec=True, side_effect=self._counted(getattr(owner, name))))
        return self

    def __exit__(self, *exc: object) -> None:
        self.patches.close()


def _ending_run(folder: Path, fail_at: int | None) -> tuple[RunOutcome, FakeMachine, int]:
    store = SqliteStore(folder / "store.sqlite")
    with _FailingWrites(fail_at) as writes:
        try:
            outcome, machine = run_text(folder, _ENDING, store=store)
        finally:
            count = writes.count
    return outcome, machine, count


@given(data=st.data())
def test_a_failed_write_at_any_write_leaves_a_true_record(data: st.DataObject) -> None:
    """Issue 17: a full disk at any one write of the record. The run ends 0, 3 or 4; its
    result.json is whole and its journal parses; the calibration is in the store exactly when
    result.json says completed; a run that moved and did not complete stopped the machine."""
    with tempfile.TemporaryDirectory() as clean:
        _, _, writes = _ending_run(Path(clean), None)
    fail_at = data.draw(st.integers(1, writes), label="failed write")
    with tempfile.TemporaryDirectory() as name:
        folder = Path(name)
        outcome, machine, _ = _ending_run(folder, fail_at)
        assert outcome.exit_code in (0, 3, 4)
        result = result_json(folder)
        lines = journal(folder)
        completed = result["status"] == "completed"
        assert SqliteStore(folder / "store.sqlite").has("ending") == completed
        assert outcome.status == result["status"]
        if not completed and machine.motion_calls():
            assert ("stop",) in machine.calls
        if not completed and result.get("error", {}).get("line"):
            assert "No space left on device" in result["error"]["message"]
        assert all(isinstance(line, dict) for line in lines)


@pytest.mark.parametrize(("text", "message"), [
    ('f = fit_line([0 mm, 1 mm, 2 mm], [1e308 mm, -1e308 mm, 1e308 mm])\n',
     "the result is not a finite number"),
    ("budget b_mm \"x\"\n    big = type B uniform 1e200 mm\nend\n", "arithmetic overflow"),
    ("budget b_mm \"x\"\n    one = type A single [1 mm]\nend\n", "needs at least two values"),
    ("procedure pick(flag)\n    if flag\n        return 5 mm\n    end\nend\nx = pick(false)\n",
     "procedure 'pick' ended without returning a value, and this call uses one"),
])
def test_what_a_run_cannot_compute_aborts_at_its_line(tmp_path: Path, text: str,
                                                      message: str) -> None:
    """Review of issue 16-17: a non-finite result, an overflowing or too small budget, a
    procedure that falls off its end where its value is used: each a located abort (exit 3),
    never an internal error, never a list `()` taken for a value."""
    outcome, _ = run_text(tmp_path, text + "y = 1 mm\nreport y\n")
    assert outcome.exit_code == 3 and outcome.error is not None
    assert message in outcome.error["message"]
    assert "internal error" not in outcome.error["message"]
    assert result_json(tmp_path)["status"] == "aborted"


def test_a_procedure_called_on_a_line_of_its_own_may_end_without_a_value(
        tmp_path: Path) -> None:
    outcome, _ = run_text(tmp_path, "procedure pick(flag)\n    if flag\n        return 5 mm\n"
                                    "    end\nend\npick(false)\nx = pick(true)\nreport x\n")
    assert outcome.exit_code == 0
    assert outcome.result["values"]["x"]["value"] == pytest.approx(5.0)


@pytest.mark.parametrize(("line", "message"), [
    ("xs = [1 mm, c.angle]", "a list's items are of one kind and one unit, not mm and deg"),
    ("xs = [1 mm]\nappend xs c.angle", "a list's items are of one kind and one unit"),
    ("procedure show(offset_um)\n    return offset_um\nend\nxs = show(c.angle)",
     "'offset_um' says µm but its value is in deg"),
    ("xs = c.angle\nsave calibration origin (1 mm, 1 mm, 1 mm), direction (0, 0, 1), "
     "tilt_um xs", "'tilt_um' says µm but its value is in deg"),
    ("v = (c.nominal, c.nominal, c.nominal)\nw = (c.angle, c.angle, c.angle)\nxs = v == w",
     "cannot compare mm and deg"),
    ('xs = [{name: "H1", d: c.nominal}, {name: "H2", d: c.angle}]',
     "a list's items are of one kind and one unit, not records whose d differ (mm and deg)"),
    ('xs = [{name: "H1", d: c.nominal}]\nappend xs {name: "H2", d: c.angle}',
     "not records whose d differ (mm and deg)"),
])
def test_one_unit_per_list_name_and_comparison_at_run_time(tmp_path: Path, line: str,
                                                           message: str) -> None:
    """Where the checker cannot know the units (a stored calibration's fields), lists,
    procedure parameters, saved values and equality keep the same rules at run time."""
    store = SqliteStore(tmp_path / "store.sqlite")
    store.save("limits", str(tmp_path), {"nominal": {"value": 20.0, "unit": "mm"},
                                         "angle": {"value": 5.0, "unit": "deg"}}, {})
    outcome, _ = run_text(tmp_path, f'c = calibration("limits")\n{line}\nreport xs\n',
                          store=store)
    assert outcome.exit_code == 3 and outcome.error is not None
    assert message in outcome.error["message"]


# -- capture in REGION (issue 20): the camera reads that window, the record says so ----------


@given(st.integers(0, 63), st.integers(0, 47), st.integers(1, 64), st.integers(1, 48))
@settings(max_examples=10)
def test_a_capture_in_a_region_saves_that_window_and_journals_it(
        u0: int, v0: int, width: int, height: int) -> None:
    width, height = min(width, 64 - u0), min(height, 48 - v0)
    pixels = np.arange(48 * 64, dtype=np.uint16).reshape(48, 64)
    machine = FakeMachine(frame_pixels=pixels, frame_bits=12)
    with tempfile.TemporaryDirectory() as tmp:
        outcome, _ = run_text(Path(tmp), f"capture in region({u0} px, {v0} px, "
                              f"{u0 + width} px, {v0 + height} px)\ncapture\n", machine)
        assert outcome.status == "completed", outcome.error
        first, second = (e for e in journal(Path(tmp)) if e["event"] == "capture")
        assert first["window"] == {"u0": u0, "v0": v0, "width": width, "height": height,
                                   "sensor": [64, 48]}
        assert second["window"] == {"u0": 0, "v0": 0, "width": 64, "height": 48,
                                    "sensor": [64, 48]}
        saved = read_grey(Path(tmp) / "run" / first["image"])
        assert np.array_equal(saved, pixels[v0:v0 + height, u0:u0 + width])


def test_a_capture_region_outside_the_sensor_aborts_at_the_region(tmp_path: Path) -> None:
    outcome, machine = run_text(tmp_path, "capture in region(60 px, 0 px, 70 px, 8 px)\n")
    assert outcome.exit_code == 3 and outcome.error is not None
    assert outcome.error["message"] == ("the region u 60..70, v 0..8 px reaches outside the "
                                        "64 x 48 px sensor")
    assert (outcome.error["line"], outcome.error["column"]) == (1, 12)
    assert not [c for c in machine.calls if c[0] == "capture"]


def test_a_capture_region_that_is_not_a_region_is_refused_through_a_procedure(
        tmp_path: Path) -> None:
    """The checker follows the value into the procedure: nothing runs."""
    path = write(tmp_path, "procedure shot(r)\n    capture in r\nend\nshot(3)\n")
    loaded = load_program(path, path.name)
    assert loaded.unit is not None
    messages = [d.message for d in check(loaded.unit).errors]
    assert messages == ["'in' takes a region(u0, v0, u1, v1), not a number (in shot, called "
                        "from prog.mprog:4:1)"]
