"""Rotary table: 20-bit encoder readings, ~1″ positioning, motion time."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual.machine import reveal_truth
from rotcal.drivers.virtual.timing import trapezoid_s
from rotcal.machine import MachineError, RotaryTable
from tests.drivers.virtual.scenes import machine, scene_text

STEP_DEG = 360.0 / 2 ** 20


@given(st.floats(-720.0, 720.0), st.booleans(), st.integers(0, 2 ** 32))
def test_readings_are_encoder_counts_and_truth_is_within_about_an_arcsecond(
        angle: float, errors: bool, seed: int) -> None:
    vm = machine(scene_text(errors=errors, seed=seed), decimation=16)
    assert isinstance(vm.table, RotaryTable)
    vm.table.rotate_to(angle)
    reading = vm.table.read_angle()
    counts = reading / STEP_DEG
    assert abs(counts - round(counts)) < 1e-6
    assert abs(reading - angle) <= STEP_DEG / 2 + 1e-9
    error_arcsec = abs(reveal_truth(vm).table_deg - reading) * 3600.0
    assert error_arcsec <= (1.2 if errors else 1e-6)


def test_motion_time_is_what_the_clock_advances() -> None:
    vm = machine(scene_text(), decimation=16)
    predicted = vm.table.motion_time_s(180.0)
    start = vm.clock_s()
    vm.table.rotate_to(180.0)
    assert math.isclose(vm.clock_s() - start, predicted)
    assert math.isclose(predicted, trapezoid_s(180.0, 90.0, 360.0) + 0.2, rel_tol=1e-6)
    assert vm.table.motion_time_s(180.0) == 0.0


def test_a_bad_angle_is_a_machine_error() -> None:
    vm = machine(scene_text(), decimation=16)
    with pytest.raises(MachineError, match="rotary table"):
        vm.table.rotate_to(math.inf)
