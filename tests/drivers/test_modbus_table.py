"""The Modbus table driver against the served table: moves, limits, and the fault cases.

Each fault case must surface as a MachineError naming the device, the register and its
address, within the driver's stated bound (`ModbusTableSettings.move_bound_s` after the
move command, `connect_bound_s` for a connection); SCHEDULING_SLACK_S only absorbs a
loaded test machine's thread scheduling.
"""

from __future__ import annotations

import math
import socket
import threading
import time
from collections.abc import Callable, Iterator

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.modbus_registers import RegisterMap, Status
from rotcal.drivers.modbus_table import AngleLimits, ModbusTable, ModbusTableSettings
from rotcal.drivers.sim_table import Fault, SimTableServer
from rotcal.machine import MachineError, RotaryTable

from .test_sim_table import KinematicTable

SCHEDULING_SLACK_S = 0.5
TIME_SCALE = 0.5  # 90 deg takes 0.5 s of real time


def fast_settings(port: int, **overrides: object) -> ModbusTableSettings:
    values: dict[str, object] = {
        "port": port,
        "limits": AngleLimits(-370.0, 370.0),
        "request_timeout_s": 0.2,
        "move_timeout_s": 1.5,
        "connect_retries": 2,
        "retry_delay_s": 0.02,
        "poll_interval_s": 0.005,
    }
    values.update(overrides)
    return ModbusTableSettings(**values)  # type: ignore[arg-type]


@pytest.fixture
def table() -> KinematicTable:
    return KinematicTable()


@pytest.fixture
def server(table: KinematicTable) -> Iterator[SimTableServer]:
    with SimTableServer(table, time_scale=TIME_SCALE) as served:
        yield served


@pytest.fixture
def driver(server: SimTableServer) -> Iterator[ModbusTable]:
    with ModbusTable(fast_settings(server.port)) as modbus_table:
        yield modbus_table


def free_port() -> int:
    """A loopback port nobody listens on (bound, read, closed)."""
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port: int = sock.getsockname()[1]
    return port


def fails_within(bound_s: float, match: str, action: Callable[[], object]) -> MachineError:
    start = time.monotonic()
    with pytest.raises(MachineError, match=match) as caught:
        action()
    assert time.monotonic() - start <= bound_s + SCHEDULING_SLACK_S
    return caught.value


def on_a_count(angle_deg: float, regs: RegisterMap | None = None) -> float:
    regs = regs or RegisterMap()
    return regs.counts_to_deg(regs.deg_to_counts(angle_deg))


def test_it_is_a_rotary_table(driver: ModbusTable) -> None:
    assert isinstance(driver, RotaryTable)


def test_a_move_reaches_the_target_and_both_sides_agree(
    driver: ModbusTable, table: KinematicTable
) -> None:
    driver.rotate_to(30.0)
    assert driver.read_angle() == table.read_angle() == on_a_count(30.0)
    assert driver.status() is Status.IN_POSITION
    driver.home()
    assert driver.read_angle() == table.read_angle() == 0.0


def test_the_configured_speed_is_written_on_connect(
    driver: ModbusTable, server: SimTableServer
) -> None:
    driver.connect()
    regs = server.registers
    # read back through the driver's own register access
    words = driver._read(regs.speed_register)
    assert regs.decode_speed(words) == pytest.approx(driver.settings.speed_deg_s, abs=1e-3)


@given(
    st.one_of(
        st.floats(370.0, 1e9, exclude_min=True),
        st.floats(-1e9, -370.0, exclude_max=True),
        st.just(math.nan),
        st.just(math.inf),
    )
)
def test_targets_outside_the_limits_are_refused_before_any_traffic(angle_deg: float) -> None:
    # nobody listens: any attempt to talk would fail with "cannot connect" instead
    driver = ModbusTable(fast_settings(free_port()))
    with pytest.raises(MachineError, match=r"outside the limits|not a number"):
        driver.rotate_to(angle_deg)


def test_a_custom_map_with_little_word_order_is_understood_by_both_sides(
    table: KinematicTable,
) -> None:
    regs = RegisterMap(
        target_angle=100, actual_angle=110, command=120, status=121, fault_code=122,
        speed=130, word_order="little", counts_per_turn=2**17,
    )
    with (
        SimTableServer(table, registers=regs, device_id=7, time_scale=0.01) as served,
        ModbusTable(fast_settings(served.port, registers=regs, device_id=7)) as driver,
    ):
        driver.rotate_to(-123.4)
        assert driver.read_angle() == table.read_angle() == on_a_count(-123.4, regs)


def test_a_stop_from_another_client_mid_move_is_reported(
    driver: ModbusTable, server: SimTableServer, table: KinematicTable
) -> None:
    other = ModbusTable(fast_settings(server.port))
    stopper = threading.Timer(0.1, other.stop)
    stopper.start()
    try:
        fails_within(
            driver.settings.move_bound_s,
            r"status \(holding register 5, 1 word\) reads stopped, .* during the move to 90 deg",
            lambda: driver.rotate_to(90.0),
        )
    finally:
        stopper.join()
        other.close()
    assert 0.0 < table.read_angle() < 90.0
    assert driver.read_angle() == table.read_angle()


def test_a_move_that_does_not_arrive_in_time_times_out_and_stops(
    server: SimTableServer, table: KinematicTable
) -> None:
    with ModbusTable(fast_settings(server.port, move_timeout_s=0.2)) as driver:
        fails_within(
            driver.settings.move_bound_s,
            r"not in position after 0\.2 s: status .* reads moving.*stop commanded",
            lambda: driver.rotate_to(180.0),  # needs 1 s
        )
        assert driver.status() is Status.STOPPED
        assert 0.0 < table.read_angle() < 180.0


# -- the fault cases of issue 6, part 6 ---------------------------------------------------


def test_no_answer_mid_move(driver: ModbusTable, server: SimTableServer) -> None:
    server.inject(Fault.NO_ANSWER, on_next_move=True, after_s=0.05)
    error = fails_within(
        driver.settings.move_bound_s, r"no answer within 0\.2 s reading",
        lambda: driver.rotate_to(90.0),
    )
    assert f"127.0.0.1:{server.port}" in error.device
    assert "holding register" in error.message
    assert "stop the table at the controller" in error.message  # no stop could be sent
    server.clear()
    driver.stop()  # reconnects by itself once the controller answers again
    assert server.snapshot()[0] is not Status.MOVING


def test_exception_response(driver: ModbusTable, server: SimTableServer) -> None:
    server.inject(Fault.EXCEPTION_RESPONSE, on_next_move=True, after_s=0.05)
    error = fails_within(
        driver.settings.move_bound_s,
        r"exception response 'server device failure' \(code 4\) reading (status|actual angle)",
        lambda: driver.rotate_to(90.0),
    )
    assert "could not command a stop" in error.message
    server.clear()
    driver.rotate_to(0.0)


def test_refused_connection() -> None:
    driver = ModbusTable(fast_settings(free_port()))
    error = fails_within(driver.settings.connect_bound_s, "cannot connect after 2 attempts",
                         driver.read_angle)
    assert "listens on 127.0.0.1:" in error.hint


def test_connection_dropped_mid_move(
    driver: ModbusTable, server: SimTableServer, table: KinematicTable
) -> None:
    server.inject(Fault.DROP_CONNECTION, on_next_move=True, after_s=0.05)
    error = fails_within(
        driver.settings.move_bound_s, r"connection lost reading .*\(holding register \d+",
        lambda: driver.rotate_to(90.0),
    )
    assert "stop commanded" in error.message
    assert server.snapshot()[0] is Status.STOPPED
    assert 0.0 < table.read_angle() < 90.0
    assert driver.read_angle() == table.read_angle()


def test_drive_fault_mid_move(
    driver: ModbusTable, server: SimTableServer, table: KinematicTable
) -> None:
    server.inject(Fault.DRIVE_FAULT, on_next_move=True, after_s=0.05)
    fails_within(
        driver.settings.move_bound_s,
        r"drive fault code 1 \(following error\) in fault code \(holding register 6",
        lambda: driver.rotate_to(90.0),
    )
    assert driver.read_fault() == 1
    with pytest.raises(MachineError, match=r"refusing to move .* fault code 1"):
        driver.rotate_to(10.0)
    driver.clear_fault()
    assert driver.read_fault() == 0
    driver.rotate_to(10.0)
    assert driver.read_angle() == table.read_angle() == on_a_count(10.0)


# -- reconnecting -------------------------------------------------------------------------


def test_a_connection_dropped_while_idle_is_reopened_transparently(
    driver: ModbusTable, server: SimTableServer, table: KinematicTable
) -> None:
    driver.rotate_to(5.0)
    server.inject(Fault.DROP_CONNECTION)
    assert driver.read_angle() == table.read_angle()


def test_the_driver_reconnects_once_a_server_comes_back(table: KinematicTable) -> None:
    port = free_port()
    driver = ModbusTable(fast_settings(port))
    with pytest.raises(MachineError, match="cannot connect"):
        driver.read_angle()
    with SimTableServer(table, port=port, time_scale=0.01):
        driver.rotate_to(1.0)
        assert driver.read_angle() == table.read_angle()
    driver.close()


def test_describe_names_the_address_and_map(driver: ModbusTable) -> None:
    described = driver.describe()
    assert described["driver"] == "modbus"
    assert described["registers"]["actual_angle"] == 2
    assert described["limits_deg"] == [-370.0, 370.0]
