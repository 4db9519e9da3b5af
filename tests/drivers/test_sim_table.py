"""The served table: the controller behaviour behind the register map, seen over Modbus."""

from __future__ import annotations

import math
from collections.abc import Iterator
from typing import Any

import pytest
from pymodbus.client import ModbusTcpClient

from rotcal.drivers.modbus_registers import Command, FaultCode, RegisterMap, Status
from rotcal.drivers.sim_table import SimTableServer
from rotcal.machine import MachineError

SPEED_DEG_S = 90.0
LIMIT_DEG = 400.0


class KinematicTable:
    """A constant-speed table with hard limits: the served object of the driver tests."""

    def __init__(self, speed_deg_s: float = SPEED_DEG_S, limit_deg: float = LIMIT_DEG) -> None:
        self.angle_deg = 0.0
        self.speed_deg_s = speed_deg_s
        self.limit_deg = limit_deg
        self.moves = 0

    def rotate_to(self, angle_deg: float) -> None:
        if not (math.isfinite(angle_deg) and abs(angle_deg) <= self.limit_deg):
            raise MachineError("kinematic table", f"{angle_deg} deg is beyond its travel")
        self.angle_deg = angle_deg
        self.moves += 1

    def read_angle(self) -> float:
        return self.angle_deg

    def motion_time_s(self, target_deg: float) -> float:
        if abs(target_deg) > self.limit_deg:
            raise MachineError("kinematic table", f"{target_deg} deg is beyond its travel")
        return abs(target_deg - self.angle_deg) / self.speed_deg_s


@pytest.fixture
def served() -> Iterator[tuple[SimTableServer, KinematicTable]]:
    table = KinematicTable()
    with SimTableServer(table, time_scale=1.0) as server:
        yield server, table


@pytest.fixture
def raw(served: tuple[SimTableServer, KinematicTable]) -> Iterator[Any]:
    client: Any = ModbusTcpClient("127.0.0.1", port=served[0].port, timeout=1.0, retries=0)
    assert client.connect()
    yield client
    client.close()


REGS = RegisterMap()


def command(client: Any, value: int) -> Any:
    return client.write_registers(REGS.command, [value], device_id=1)


def read_status(client: Any) -> Status:
    return Status(client.read_holding_registers(REGS.status, count=1, device_id=1).registers[0])


def read_deg(client: Any) -> float:
    words = client.read_holding_registers(REGS.actual_angle, count=2, device_id=1).registers
    return REGS.decode_angle(words)


def test_binds_loopback_on_a_free_port(served: tuple[SimTableServer, KinematicTable]) -> None:
    server, _ = served
    assert server.host == "127.0.0.1"
    assert server.port > 0


def test_a_move_takes_time_and_a_stop_holds_where_the_table_is(
    served: tuple[SimTableServer, KinematicTable], raw: Any
) -> None:
    server, table = served
    # 180 deg at 90 deg/s: two seconds of motion, of which the test sees only the start
    assert not raw.write_registers(REGS.target_angle, REGS.encode_angle(180.0)).isError()
    assert not command(raw, Command.MOVE).isError()
    assert read_status(raw) is Status.MOVING
    assert table.angle_deg == 0.0  # the served object moves once, when the motion ends
    assert not command(raw, Command.STOP).isError()
    assert read_status(raw) is Status.STOPPED
    held_deg = read_deg(raw)
    assert 0.0 < held_deg < 180.0
    assert table.angle_deg == held_deg
    assert server.snapshot() == (Status.STOPPED, held_deg)


def test_a_move_ends_in_position_at_the_target_count(raw: Any) -> None:
    target_deg = 0.9  # 10 ms at 90 deg/s
    raw.write_registers(REGS.target_angle, REGS.encode_angle(target_deg))
    command(raw, Command.MOVE)
    for _ in range(500):
        if read_status(raw) is Status.IN_POSITION:
            break
    assert read_status(raw) is Status.IN_POSITION
    assert read_deg(raw) == REGS.counts_to_deg(REGS.deg_to_counts(target_deg))


def test_the_command_register_reads_back_zero_once_taken(raw: Any) -> None:
    command(raw, Command.STOP)
    assert raw.read_holding_registers(REGS.command, count=1).registers == [Command.NONE]


def test_read_only_registers_refuse_writes(raw: Any) -> None:
    for address in (REGS.actual_angle, REGS.status, REGS.fault_code):
        response = raw.write_registers(address, [1])
        assert response.isError()
        assert response.exception_code == 2  # illegal data address


def test_an_unknown_command_is_an_illegal_value(raw: Any) -> None:
    response = command(raw, 99)
    assert response.isError()
    assert response.exception_code == 3


def test_registers_outside_the_map_are_illegal_addresses(raw: Any) -> None:
    response = raw.read_holding_registers(100, count=1)
    assert response.isError()
    assert response.exception_code == 2


def test_a_target_the_table_refuses_becomes_a_drive_fault(
    served: tuple[SimTableServer, KinematicTable], raw: Any
) -> None:
    _, table = served
    raw.write_registers(REGS.target_angle, REGS.encode_angle(LIMIT_DEG + 1.0))
    command(raw, Command.MOVE)
    assert read_status(raw) is Status.FAULT
    fault = raw.read_holding_registers(REGS.fault_code, count=1).registers[0]
    assert fault == FaultCode.TARGET_REFUSED
    assert table.moves == 0
    command(raw, Command.CLEAR_FAULT)
    assert read_status(raw) is Status.STOPPED


def test_a_port_in_use_is_a_machine_error(served: tuple[SimTableServer, KinematicTable]) -> None:
    with (
        pytest.raises(MachineError, match="cannot listen"),
        SimTableServer(KinematicTable(), port=served[0].port),
    ):
        pass
