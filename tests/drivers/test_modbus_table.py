"""The Modbus table driver against the served table: moves, limits, and the fault cases.

Each fault case must surface as a MachineError naming the device, the register and its
address, within the driver's stated bound (`ModbusTableSettings.move_bound_s` after the
move command, `connect_bound_s` for a connection); SCHEDULING_SLACK_S only absorbs a
loaded test machine's thread scheduling.
"""

from __future__ import annotations

import errno
import math
import socket
import threading
import time
from collections.abc import Callable, Iterator

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.modbus_registers import Command, RegisterMap, Status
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
            r"not in position after 0\.2 s: status .* reads moving.*; stop sent",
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
    assert "stop not sent: exception response" in error.message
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
    assert "; stop sent" in error.message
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


# -- socket errors pymodbus lets through (issue 17, item 3) ------------------------------


class _Answer:
    """A register response as pymodbus hands it back."""

    def __init__(self, registers: list[int]) -> None:
        self.registers = registers

    def isError(self) -> bool:  # pymodbus names it so
        return False


class SocketFailingClient:
    """pymodbus's client as the driver uses it, over a socket that fails mid-move: it
    answers like a turning table until the first read after the move command, which raises
    `error` as pymodbus's recv lets it through; a reconnection then succeeds only if
    `reconnects`. It keeps every write, so a test sees whether the stop went out."""

    def __init__(self, error: OSError, *, reconnects: bool) -> None:
        self.error, self.reconnects = error, reconnects
        self.connected = False
        self.failed = False
        self.writes: list[tuple[int, list[int]]] = []

    def connect(self) -> bool:
        self.connected = not self.failed or self.reconnects
        return self.connected

    def close(self) -> None:
        self.connected = False

    def read_holding_registers(self, address: int, *, count: int, device_id: int) -> _Answer:
        regs = RegisterMap()
        if (regs.command, [Command.MOVE]) in self.writes and not self.failed:
            self.failed = True
            raise self.error
        return _Answer([Status.MOVING] if address == regs.status else [0] * count)

    def write_registers(self, address: int, values: list[int], *, device_id: int) -> _Answer:
        self.writes.append((address, values))
        return _Answer([])


SOCKET_ERRORS = (
    (ConnectionResetError(errno.ECONNRESET, "Connection reset by peer"),
     "connection lost reading .*: connection reset by peer"),
    (BrokenPipeError(errno.EPIPE, "Broken pipe"), "connection lost reading .*: broken pipe"),
    (ConnectionRefusedError(errno.ECONNREFUSED, "Connection refused"),
     "connection lost reading .*: connection refused"),
    (ConnectionAbortedError(errno.ECONNABORTED, "Software caused connection abort"),
     "connection lost reading .*: software caused connection abort"),
    (OSError(errno.EHOSTUNREACH, "No route to host"), "connection lost reading .*: no route"),
    (TimeoutError("timed out"), r"no answer within 0\.2 s reading"),  # socket.timeout
)


@pytest.mark.parametrize(("error", "words"), SOCKET_ERRORS)
@pytest.mark.parametrize("reconnects", [True, False])
def test_a_socket_error_mid_move_is_a_machine_error_that_says_whether_the_stop_was_sent(
    error: OSError, words: str, reconnects: bool
) -> None:
    driver = ModbusTable(fast_settings(free_port()))
    client = SocketFailingClient(error, reconnects=reconnects)
    driver._client = client
    with pytest.raises(MachineError, match=words) as caught:
        driver.rotate_to(90.0)
    stop = (RegisterMap().command, [Command.STOP])
    if reconnects:
        assert caught.value.message.endswith("during the move to 90 deg; stop sent")
        assert client.writes[-1] == stop
    else:
        assert caught.value.message.endswith(
            "during the move to 90 deg; stop not sent: cannot reconnect; "
            "stop the table at the controller")
        assert stop not in client.writes


@pytest.mark.parametrize(("overrides", "words"), [
    ({"host": ""}, "host '' must name the controller"),
    ({"host": "controller 1"}, "must name the controller"),
    ({"request_timeout_s": 1e308}, "request_timeout_s must be above 0 and at most 60 s"),
    ({"request_timeout_s": math.nan}, "request_timeout_s must be above 0"),
    ({"move_timeout_s": 1e308}, "move_timeout_s must be above 0 and at most 3600 s"),
    ({"retry_delay_s": 1e308}, "retry_delay_s must be from 0 to 60 s"),
    ({"poll_interval_s": math.inf}, "poll_interval_s must be above 0 and at most 1 s"),
    ({"limits": AngleLimits(-1e9, 1e9)}, "lower table limit -1e[+]09 deg does not fit"),
    ({"speed_deg_s": 1e12}, "speed_deg_s 1e[+]12 does not fit"),
])
def test_settings_a_socket_or_a_register_cannot_take_are_refused(
        overrides: dict[str, object], words: str) -> None:
    with pytest.raises(ValueError, match=words):
        fast_settings(5020, **overrides)
