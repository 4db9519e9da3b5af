"""Interoperability: Debian's `mbpoll`, a Modbus client that is not ours, drives the served table.

This proves the register map (PDU addresses, 32-bit word order, command and status codes)
against an independent implementation. `mbpoll` must be on PATH (`apt-get install mbpoll`).
"""

from __future__ import annotations

import re
import shutil
import subprocess
from collections.abc import Iterator

import pytest

from rotcal.drivers.modbus_registers import Command, RegisterMap, Status
from rotcal.drivers.modbus_table import ModbusTable
from rotcal.drivers.sim_table import SimTableServer

from .test_modbus_table import fast_settings
from .test_sim_table import KinematicTable

MBPOLL_TIMEOUT_S = 10.0
MAX_POLLS = 200
_VALUE = re.compile(r"^\[(\d+)\]:\s+(-?\d+)\s*$", re.MULTILINE)


def mbpoll(port: int, *args: str) -> str:
    """Run mbpoll once against 127.0.0.1:port with PDU (0-based) addressing."""
    executable = shutil.which("mbpoll")
    assert executable, "mbpoll is not on PATH: install Debian's package (apt-get install mbpoll)"
    done = subprocess.run(
        [executable, "-m", "tcp", "-p", str(port), "-a", "1", "-0", "-1", "-o", "1", *args],
        capture_output=True, text=True, timeout=MBPOLL_TIMEOUT_S, check=False,
    )
    assert done.returncode == 0, done.stdout + done.stderr
    return done.stdout


def read_values(port: int, *args: str) -> dict[int, int]:
    return {int(a): int(v) for a, v in _VALUE.findall(mbpoll(port, *args))}


def read_int32(port: int, address: int, big_endian: bool) -> int:
    order = ["-B"] if big_endian else []
    values = read_values(port, "-r", str(address), "-c", "1", "-t", "4:int", *order, "127.0.0.1")
    return values[address]


def read_register(port: int, address: int) -> int:
    return read_values(port, "-r", str(address), "-c", "1", "-t", "4", "127.0.0.1")[address]


@pytest.fixture
def table() -> KinematicTable:
    table = KinematicTable()
    table.angle_deg = 12.5
    return table


@pytest.fixture
def server(table: KinematicTable) -> Iterator[SimTableServer]:
    with SimTableServer(table, time_scale=0.1) as served:
        yield served


def test_mbpoll_reads_the_actual_angle_in_big_word_order(
    server: SimTableServer, table: KinematicTable
) -> None:
    regs = server.registers
    counts = read_int32(server.port, regs.actual_angle, big_endian=True)
    assert counts == regs.deg_to_counts(table.read_angle())


def test_mbpoll_reads_the_actual_angle_in_little_word_order(table: KinematicTable) -> None:
    table.angle_deg = -200.0  # negative: both words matter
    regs = RegisterMap(word_order="little")
    with SimTableServer(table, registers=regs) as served:
        assert read_int32(served.port, regs.actual_angle, big_endian=False) == regs.deg_to_counts(
            -200.0
        )


def test_mbpoll_writes_a_target_that_the_table_then_reaches(
    server: SimTableServer, table: KinematicTable
) -> None:
    regs = server.registers
    target_counts = regs.deg_to_counts(-90.0)
    mbpoll(server.port, "-r", str(regs.target_angle), "-t", "4:int", "-B", "127.0.0.1", "--",
           str(target_counts))
    mbpoll(server.port, "-r", str(regs.command), "-t", "4", "127.0.0.1", str(int(Command.MOVE)))
    for _ in range(MAX_POLLS):
        if read_register(server.port, regs.status) == Status.IN_POSITION:
            break
    assert read_register(server.port, regs.status) == Status.IN_POSITION
    assert read_int32(server.port, regs.actual_angle, big_endian=True) == target_counts
    assert table.read_angle() == regs.counts_to_deg(target_counts)


def test_mbpoll_sees_what_our_driver_did(server: SimTableServer) -> None:
    with ModbusTable(fast_settings(server.port)) as driver:
        driver.rotate_to(33.3)
        regs = server.registers
        assert read_int32(server.port, regs.target_angle, big_endian=True) == regs.deg_to_counts(
            33.3
        )
        assert read_int32(server.port, regs.actual_angle, big_endian=True) == regs.deg_to_counts(
            33.3
        )
        assert read_register(server.port, regs.status) == Status.IN_POSITION
