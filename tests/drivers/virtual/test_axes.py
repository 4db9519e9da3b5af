"""CMM axes: 0.5 µm readings, limits refused before anything moves, locks, scale errors
inside the MPE (2.5 + 3·L/1000) µm, motion time."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual.machine import reveal_truth
from rotcal.drivers.virtual.timing import trapezoid_s
from rotcal.machine import LinearAxes, MachineError
from tests.drivers.virtual.scenes import machine, scene_text

RESOLUTION_MM = 0.0005
targets = st.fixed_dictionaries({"X": st.floats(0.0, 500.0), "Y": st.floats(0.0, 500.0),
                                 "Z": st.floats(-300.0, 200.0)})


def is_quantised(reading_mm: float) -> bool:
    steps = reading_mm / RESOLUTION_MM
    return abs(steps - round(steps)) < 1e-6


@given(targets, st.booleans(), st.integers(0, 2 ** 32))
def test_readings_are_quantised_to_half_a_micrometre(target: dict[str, float], errors: bool,
                                                     seed: int) -> None:
    vm = machine(scene_text(errors=errors, seed=seed), decimation=16)
    assert isinstance(vm.axes, LinearAxes)
    vm.axes.move_to(target)
    for name, value in target.items():
        reading = vm.axes.read(name)
        assert is_quantised(reading)
        assert abs(reading - value) <= RESOLUTION_MM / 2 + (0.002 if errors else 1e-12)


@given(targets, st.integers(0, 2 ** 32))
def test_the_truth_tells_what_the_scales_read_at_the_true_position(
        target: dict[str, float], seed: int) -> None:
    vm = machine(scene_text(seed=seed), decimation=16)
    vm.axes.move_to(target)
    truth = reveal_truth(vm)
    expected = truth.scale_reading_mm(truth.focal_point_mm)
    for name, value in zip("XYZ", expected, strict=True):
        assert abs(vm.axes.read(name) - value) <= RESOLUTION_MM / 2 + 1e-9


@given(st.sampled_from(["X", "Y", "Z"]), st.sampled_from(["below", "above", "nan"]),
       st.floats(1e-6, 1000.0))
def test_a_target_past_a_limit_moves_nothing(axis: str, where: str, by_mm: float) -> None:
    vm = machine(scene_text(), decimation=16)
    limits = vm.axes.limits(axis)
    bad = {"below": limits.lower_mm - by_mm, "above": limits.upper_mm + by_mm,
           "nan": math.nan}[where]
    before = {n: vm.axes.read(n) for n in "XYZ"}
    clock = vm.clock_s()
    with pytest.raises(MachineError) as err:
        vm.axes.move_to({"X": 100.0, "Y": 100.0, "Z": 0.0} | {axis: bad})
    assert f"axis {axis}" in str(err.value)
    assert {n: vm.axes.read(n) for n in "XYZ"} == before
    assert vm.clock_s() == clock


def test_a_locked_axis_refuses_to_move_and_says_which() -> None:
    vm = machine(scene_text(), decimation=16)
    vm.axes.lock("Z")
    assert vm.axes.is_locked("Z")
    before = vm.axes.read("X")
    with pytest.raises(MachineError, match="CMM axis Z: is locked"):
        vm.axes.move_to({"X": 150.0, "Z": 10.0})
    assert vm.axes.read("X") == before  # nothing moved, not even the free axis
    vm.axes.move_to({"X": 150.0})
    vm.axes.unlock("Z")
    vm.axes.move_to({"Z": 10.0})
    assert vm.axes.read("Z") == 10.0


def test_an_unknown_axis_is_a_machine_error() -> None:
    vm = machine(scene_text(), decimation=16)
    with pytest.raises(MachineError, match="CMM axis W: no such axis"):
        vm.axes.read("W")


@given(st.integers(0, 2 ** 32), st.sampled_from(["X", "Y", "Z"]), st.floats(0.0, 1.0),
       st.floats(0.0, 1.0))
def test_length_errors_stay_inside_the_mpe(seed: int, axis: str, a: float, b: float) -> None:
    vm = machine(scene_text(errors=True, seed=seed), decimation=16)
    lim = vm.axes.limits(axis)
    index = "XYZ".index(axis)
    p1 = lim.lower_mm + a * (lim.upper_mm - lim.lower_mm)
    p2 = lim.lower_mm + b * (lim.upper_mm - lim.lower_mm)
    vm.axes.move_to({axis: p1})
    r1, t1 = vm.axes.read(axis), reveal_truth(vm).focal_point_mm[index]
    vm.axes.move_to({axis: p2})
    r2, t2 = vm.axes.read(axis), reveal_truth(vm).focal_point_mm[index]
    length = abs(t2 - t1)
    error_um = abs((r2 - r1) - (t2 - t1)) * 1e3
    assert error_um <= 2.5 + 3.0 * length / 1000.0


def test_moves_take_trapezoid_time_plus_settle() -> None:
    vm = machine(scene_text(), decimation=16)
    start = vm.clock_s()
    vm.axes.move_to({"X": 100.0, "Y": 10.0})  # from home (0, 0, 200): X is the long one
    assert math.isclose(vm.clock_s() - start, trapezoid_s(100.0, 50.0, 200.0) + 0.1)
    again = vm.clock_s()
    vm.axes.move_to({"X": 100.0})
    assert vm.clock_s() == again  # no move, no time


def test_trapezoid_reaches_speed_only_on_long_moves() -> None:
    assert math.isclose(trapezoid_s(0.01, 50.0, 200.0), 2.0 * math.sqrt(0.01 / 200.0))
    assert math.isclose(trapezoid_s(100.0, 50.0, 200.0), 100.0 / 50.0 + 50.0 / 200.0)
    assert trapezoid_s(0.0, 50.0, 200.0) == 0.0


def test_home_returns_to_the_configured_position() -> None:
    vm = machine(scene_text(), decimation=16)
    vm.axes.move_to({"X": 50.0, "Y": 60.0, "Z": 0.0})
    vm.axes.home()
    assert [vm.axes.read(n) for n in "XYZ"] == [0.0, 0.0, 200.0]
