"""The rotary table's Modbus register map, as data.

One map is shared by the client (`modbus_table`) and the served virtual table (`sim_table`),
so both sides agree by construction and a real controller is described by configuration,
not code. All registers are holding registers (function 3 to read, 6/16 to write) at PDU
addresses (0-based, as on the wire; `mbpoll -0` uses the same numbering).

Angles travel as signed 32-bit encoder counts in two consecutive registers; `word_order`
says which word comes first ("big": the high word, as `mbpoll -B`; "little": the low word,
`mbpoll`'s default). Speed travels as an unsigned 32-bit count rate, counts/s.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from typing import Literal

WordOrder = Literal["big", "little"]

DEFAULT_COUNTS_PER_TURN = 2**20  # the paper's direct-drive table has a 20-bit encoder
MAX_PDU_ADDRESS = 0xFFFF


class Command(enum.IntEnum):
    """Values written to the command register. The controller acknowledges by reading 0."""

    NONE = 0
    MOVE = 1  # go to the target angle at the set speed
    STOP = 2  # decelerate and hold where the table is
    CLEAR_FAULT = 3  # leave the fault state, if the cause is gone


class Status(enum.IntEnum):
    """Values of the status register."""

    IN_POSITION = 0  # at rest at the last target
    MOVING = 1
    STOPPED = 2  # at rest after a stop, not at the target
    FAULT = 3  # the drive refuses to move until the fault is cleared


class FaultCode(enum.IntEnum):
    """Fault codes the served virtual table raises; a real drive has its own list."""

    NONE = 0
    FOLLOWING_ERROR = 1  # the injected drive fault
    TARGET_REFUSED = 2  # the table refused the target (its own limits)


FAULT_TEXT: Mapping[int, str] = {
    FaultCode.FOLLOWING_ERROR: "following error",
    FaultCode.TARGET_REFUSED: "target refused by the controller",
}


def fault_text(code: int) -> str:
    """A reader's words for a fault code; unknown codes point to the drive's manual."""
    known = FAULT_TEXT.get(code)
    return f"fault code {code} ({known})" if known else f"fault code {code} (see the drive manual)"


@dataclass(frozen=True)
class Register:
    """One value in the map: its PDU address and how many 16-bit words it spans."""

    name: str
    address: int
    words: int  # 1 or 2

    @property
    def addresses(self) -> range:
        return range(self.address, self.address + self.words)

    def describe(self) -> str:
        """How error messages name it: 'actual angle (holding register 2, 2 words)'."""
        plural = "s" if self.words > 1 else ""
        return f"{self.name} (holding register {self.address}, {self.words} word{plural})"


def encode_int32(value: int, word_order: WordOrder) -> list[int]:
    """A signed 32-bit integer as two 16-bit register values in `word_order`."""
    if not -(2**31) <= value < 2**31:
        raise ValueError(f"{value} does not fit a signed 32-bit register pair")
    raw = value & 0xFFFFFFFF
    high, low = raw >> 16, raw & 0xFFFF
    return [high, low] if word_order == "big" else [low, high]


def decode_int32(words: Sequence[int], word_order: WordOrder) -> int:
    """The signed 32-bit integer held by two 16-bit register values in `word_order`."""
    if len(words) != 2 or not all(0 <= w <= 0xFFFF for w in words):
        raise ValueError(f"expected two 16-bit words, got {list(words)}")
    high, low = (words[0], words[1]) if word_order == "big" else (words[1], words[0])
    raw = (high << 16) | low
    return raw - 2**32 if raw >= 2**31 else raw


def encode_uint32(value: int, word_order: WordOrder) -> list[int]:
    """An unsigned 32-bit integer as two 16-bit register values in `word_order`."""
    if not 0 <= value < 2**32:
        raise ValueError(f"{value} does not fit an unsigned 32-bit register pair")
    high, low = value >> 16, value & 0xFFFF
    return [high, low] if word_order == "big" else [low, high]


def decode_uint32(words: Sequence[int], word_order: WordOrder) -> int:
    return decode_int32(words, word_order) & 0xFFFFFFFF


@dataclass(frozen=True)
class RegisterMap:
    """Where each value lives, the word order of 32-bit values and the encoder resolution.

    Defaults: target 0-1, actual 2-3, command 4, status 5, fault code 6, speed 7-8.
    """

    target_angle: int = 0
    actual_angle: int = 2
    command: int = 4
    status: int = 5
    fault_code: int = 6
    speed: int = 7
    word_order: WordOrder = "big"
    counts_per_turn: int = DEFAULT_COUNTS_PER_TURN

    def __post_init__(self) -> None:
        if self.word_order not in ("big", "little"):
            raise ValueError(f"word_order must be 'big' or 'little', got {self.word_order!r}")
        if self.counts_per_turn < 1:
            raise ValueError(f"counts_per_turn must be positive, got {self.counts_per_turn}")
        taken: dict[int, str] = {}
        for reg in self.registers():
            if reg.address < 0 or reg.addresses[-1] > MAX_PDU_ADDRESS:
                raise ValueError(f"{reg.name} address {reg.address} is outside 0..65535")
            for address in reg.addresses:
                if address in taken:
                    raise ValueError(
                        f"{reg.name} (register {address}) overlaps {taken[address]}"
                    )
                taken[address] = reg.name

    @classmethod
    def field_names(cls) -> tuple[str, ...]:
        return tuple(f.name for f in fields(cls))

    # The registers, by role. Angles and speed span two words.
    @property
    def target(self) -> Register:
        return Register("target angle", self.target_angle, 2)

    @property
    def actual(self) -> Register:
        return Register("actual angle", self.actual_angle, 2)

    @property
    def command_register(self) -> Register:
        return Register("command", self.command, 1)

    @property
    def status_register(self) -> Register:
        return Register("status", self.status, 1)

    @property
    def fault_register(self) -> Register:
        return Register("fault code", self.fault_code, 1)

    @property
    def speed_register(self) -> Register:
        return Register("speed", self.speed, 2)

    def registers(self) -> tuple[Register, ...]:
        return (
            self.target,
            self.actual,
            self.command_register,
            self.status_register,
            self.fault_register,
            self.speed_register,
        )

    @property
    def deg_per_count(self) -> float:
        return 360.0 / self.counts_per_turn

    def deg_to_counts(self, angle_deg: float) -> int:
        """The nearest encoder count to `angle_deg`."""
        if not math.isfinite(angle_deg):
            raise ValueError(f"angle {angle_deg} deg is not finite")
        return round(angle_deg * self.counts_per_turn / 360.0)

    def counts_to_deg(self, counts: int) -> float:
        return counts * 360.0 / self.counts_per_turn

    def encode_angle(self, angle_deg: float) -> list[int]:
        return encode_int32(self.deg_to_counts(angle_deg), self.word_order)

    def decode_angle(self, words: Sequence[int]) -> float:
        return self.counts_to_deg(decode_int32(words, self.word_order))

    def encode_speed(self, speed_deg_s: float) -> list[int]:
        if not (math.isfinite(speed_deg_s) and speed_deg_s > 0):
            raise ValueError(f"speed {speed_deg_s} deg/s must be positive and finite")
        return encode_uint32(round(speed_deg_s * self.counts_per_turn / 360.0), self.word_order)

    def decode_speed(self, words: Sequence[int]) -> float:
        """The speed register, deg/s."""
        return self.counts_to_deg(decode_uint32(words, self.word_order))
