"""The register map: 32-bit words in either order, counts and degrees."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.modbus_registers import (
    DEFAULT_COUNTS_PER_TURN,
    RegisterMap,
    WordOrder,
    decode_int32,
    decode_uint32,
    encode_int32,
    encode_uint32,
    fault_text,
)

orders = st.sampled_from(["big", "little"])
int32s = st.integers(-(2**31), 2**31 - 1)


@given(int32s, orders)
def test_int32_round_trips_in_either_word_order(value: int, order: WordOrder) -> None:
    words = encode_int32(value, order)
    assert all(0 <= w <= 0xFFFF for w in words)
    assert decode_int32(words, order) == value


@given(st.integers(0, 2**32 - 1), orders)
def test_uint32_round_trips_in_either_word_order(value: int, order: WordOrder) -> None:
    assert decode_uint32(encode_uint32(value, order), order) == value


def test_word_order_puts_the_high_word_first_when_big() -> None:
    assert encode_int32(0x12345678, "big") == [0x1234, 0x5678]
    assert encode_int32(0x12345678, "little") == [0x5678, 0x1234]
    assert encode_int32(-1, "big") == [0xFFFF, 0xFFFF]
    assert decode_int32([0xFFFF, 0xFFFE], "big") == -2


def test_values_beyond_32_bits_are_refused() -> None:
    with pytest.raises(ValueError):
        encode_int32(2**31, "big")
    with pytest.raises(ValueError):
        decode_int32([0x10000, 0], "big")


@given(st.floats(-720.0, 720.0))
def test_degrees_to_counts_is_within_half_a_count(angle_deg: float) -> None:
    regs = RegisterMap()
    back_deg = regs.counts_to_deg(regs.deg_to_counts(angle_deg))
    assert abs(back_deg - angle_deg) <= 0.5 * regs.deg_per_count
    assert regs.decode_angle(regs.encode_angle(angle_deg)) == back_deg


def test_a_turn_is_two_to_the_twenty_counts_by_default() -> None:
    regs = RegisterMap()
    assert regs.counts_per_turn == DEFAULT_COUNTS_PER_TURN == 1 << 20
    assert regs.deg_to_counts(360.0) == 1 << 20
    assert regs.deg_to_counts(-90.0) == -(1 << 18)


@given(st.floats(0.01, 1000.0), orders)
def test_speed_round_trips_to_a_count_rate(speed_deg_s: float, order: WordOrder) -> None:
    regs = RegisterMap(word_order=order)
    back = regs.decode_speed(regs.encode_speed(speed_deg_s))
    assert abs(back - speed_deg_s) <= 0.5 * regs.deg_per_count


def test_overlapping_registers_are_refused() -> None:
    with pytest.raises(ValueError, match=r"actual angle .* overlaps target angle"):
        RegisterMap(target_angle=10, actual_angle=11)


@pytest.mark.parametrize(
    "kwargs", [{"speed": 65535}, {"command": -1}, {"counts_per_turn": 0}, {"word_order": "mixed"}]
)
def test_bad_maps_are_refused(kwargs: dict[str, object]) -> None:
    with pytest.raises(ValueError):
        RegisterMap(**kwargs)  # type: ignore[arg-type]


def test_fault_texts_name_known_codes_and_point_to_the_manual_otherwise() -> None:
    assert "following error" in fault_text(1)
    assert "drive manual" in fault_text(4711)
