"""The rotary table over Modbus TCP: a `rotcal.machine.RotaryTable` on pymodbus's sync client.

Every failure becomes a `MachineError` naming the device (host, port, Modbus device id),
the register and its address, and what to check. Time bounds, with t_r the request timeout:
a connection attempt takes at most `connect_retries` x t_r plus the delays between tries;
one read or write at most t_r (2 t_r when an idle connection closed by the controller is
reopened); a move, once commanded, fails at most `move_timeout_s` + 5 t_r after the command
(one poll of up to three reads in flight, then one reconnect and one stop).

Any failure mid-move aborts the move: the driver commands a stop (reconnecting once if the
link broke) and raises, saying whether the stop was sent. The next call reconnects, with
bounded retries, by itself. Whatever the socket or pymodbus raise (a reset, a broken pipe,
a timeout, pymodbus's own exceptions) is a `MachineError` by the time it leaves here.
"""

from __future__ import annotations

import contextlib
import logging
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, cast

from pymodbus.client import ModbusTcpClient
from pymodbus.exceptions import ConnectionException, ModbusException

from rotcal.drivers.modbus_registers import (
    Command,
    Register,
    RegisterMap,
    Status,
    fault_text,
)
from rotcal.machine import MachineError

# pymodbus logs every timeout at ERROR; our MachineError already says it, once.
logging.getLogger("pymodbus").addHandler(logging.NullHandler())

# Bounds of the settings: past these a value is a mistake, and some would overflow the
# socket's or the sleep's clock (a request timeout of 1e308 s does).
MAX_REQUEST_TIMEOUT_S = 60.0
MAX_MOVE_TIMEOUT_S = 3600.0
MAX_RETRY_DELAY_S = 60.0
MAX_POLL_INTERVAL_S = 1.0
MAX_CONNECT_RETRIES = 100

# Modbus exception codes (Modbus Application Protocol v1.1b3, sec. 7) and what to check.
_EXCEPTION_TEXT: dict[int, tuple[str, str]] = {
    1: ("illegal function", "the controller does not accept holding-register reads/writes"),
    2: ("illegal data address", "check the register map against the controller's manual"),
    3: ("illegal data value", "the controller refused the value; check limits and units"),
    4: ("server device failure", "check the controller's fault log and the device id"),
    5: ("acknowledge (still processing)", "the controller is busy; retry later"),
    6: ("server device busy", "the controller is busy; retry later"),
    10: ("gateway path unavailable", "check the Modbus gateway's routing"),
    11: ("gateway target failed to respond", "check the device id and the serial line"),
}


class _Client(Protocol):
    """The part of pymodbus's sync TCP client this driver uses (pymodbus is partly untyped)."""

    @property
    def connected(self) -> bool: ...

    def connect(self) -> bool: ...

    def close(self) -> None: ...

    def read_holding_registers(self, address: int, *, count: int, device_id: int) -> Any: ...

    def write_registers(self, address: int, values: list[int], *, device_id: int) -> Any: ...


@dataclass(frozen=True)
class AngleLimits:
    """The table's allowed absolute angles, deg (inclusive)."""

    lower_deg: float = -360.0
    upper_deg: float = 360.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.lower_deg) and math.isfinite(self.upper_deg)):
            raise ValueError("table limits must be finite")
        if self.lower_deg > self.upper_deg:
            raise ValueError(f"lower limit {self.lower_deg} deg is above {self.upper_deg} deg")

    def contains(self, angle_deg: float) -> bool:
        return self.lower_deg <= angle_deg <= self.upper_deg


def check_register_fit(registers: RegisterMap, limits: AngleLimits, speed_deg_s: float) -> None:
    """Raise ValueError unless every angle within `limits`, and `speed_deg_s`, fit the
    controller's 32-bit registers at its encoder resolution."""
    for name, angle_deg in (("lower", limits.lower_deg), ("upper", limits.upper_deg)):
        try:
            registers.encode_angle(angle_deg)
        except ValueError:
            turns = 2**31 / registers.counts_per_turn
            raise ValueError(
                f"the {name} table limit {angle_deg:g} deg does not fit the controller's "
                f"32-bit angle register ({registers.counts_per_turn} counts a turn reach "
                f"±{turns:g} turns)") from None
    try:
        registers.encode_speed(speed_deg_s)
    except ValueError:
        raise ValueError(f"speed_deg_s {speed_deg_s:g} does not fit the controller's 32-bit "
                         f"speed register at {registers.counts_per_turn} counts a turn") from None


def check_target(device: str, angle_deg: float, limits: AngleLimits) -> None:
    """Refuse a non-finite target or one outside `limits`, before anything moves."""
    if not math.isfinite(angle_deg):
        raise MachineError(device, f"target angle {angle_deg} deg is not a number")
    if not limits.contains(angle_deg):
        raise MachineError(
            device,
            f"target {angle_deg:g} deg is outside the limits "
            f"[{limits.lower_deg:g}, {limits.upper_deg:g}] deg; nothing moved",
            hint="the machine configuration's table limits refuse it",
        )


def is_host(host: str) -> bool:
    """Whether `host` can name a controller: not empty (a socket would take "" for every
    local address), no spaces, and within DNS's 253 characters."""
    return 0 < len(host) <= 253 and not any(c.isspace() for c in host)


@dataclass(frozen=True)
class ModbusTableSettings:
    """Where the controller is, its register map, limits, speed and timeouts."""

    host: str = "127.0.0.1"
    port: int = 502
    device_id: int = 1
    registers: RegisterMap = field(default_factory=RegisterMap)
    limits: AngleLimits = field(default_factory=AngleLimits)
    speed_deg_s: float = 30.0
    home_deg: float = 0.0
    request_timeout_s: float = 1.0
    move_timeout_s: float = 60.0
    connect_retries: int = 3
    retry_delay_s: float = 0.5
    poll_interval_s: float = 0.02
    # Only to reject a stale "in position" just after the command; accuracy is the encoder's.
    in_position_tolerance_deg: float = 0.01

    def __post_init__(self) -> None:
        checks = (
            (is_host(self.host), f"host {self.host!r} must name the controller (an IP "
                                 "address or a host name)"),
            (1 <= self.port <= 65535, f"port {self.port} is outside 1..65535"),
            (0 <= self.device_id <= 255, f"device_id {self.device_id} is outside 0..255"),
            (self.speed_deg_s > 0, "speed_deg_s must be positive"),
            (0 < self.request_timeout_s <= MAX_REQUEST_TIMEOUT_S,
             f"request_timeout_s must be above 0 and at most {MAX_REQUEST_TIMEOUT_S:g} s"),
            (0 < self.move_timeout_s <= MAX_MOVE_TIMEOUT_S,
             f"move_timeout_s must be above 0 and at most {MAX_MOVE_TIMEOUT_S:g} s"),
            (1 <= self.connect_retries <= MAX_CONNECT_RETRIES,
             f"connect_retries must be from 1 to {MAX_CONNECT_RETRIES}"),
            (0 <= self.retry_delay_s <= MAX_RETRY_DELAY_S,
             f"retry_delay_s must be from 0 to {MAX_RETRY_DELAY_S:g} s"),
            (0 < self.poll_interval_s <= MAX_POLL_INTERVAL_S,
             f"poll_interval_s must be above 0 and at most {MAX_POLL_INTERVAL_S:g} s"),
            (self.in_position_tolerance_deg >= 0, "in_position_tolerance_deg is negative"),
            (self.limits.contains(self.home_deg), "home_deg is outside the limits"),
        )
        for ok, message in checks:
            if not ok:
                raise ValueError(message)
        check_register_fit(self.registers, self.limits, self.speed_deg_s)

    @property
    def connect_bound_s(self) -> float:
        """The longest a connection attempt (with its retries) may take, s."""
        return self.connect_retries * self.request_timeout_s + (
            self.connect_retries - 1
        ) * self.retry_delay_s

    @property
    def move_bound_s(self) -> float:
        """The longest a commanded move may take to succeed or fail, s."""
        return self.move_timeout_s + 5 * self.request_timeout_s


class ModbusTable:
    """A rotary table behind a Modbus TCP controller (see docs/drivers.md for the map)."""

    def __init__(self, settings: ModbusTableSettings) -> None:
        self.settings = settings
        self._client = cast(
            _Client,
            ModbusTcpClient(
                settings.host,
                port=settings.port,
                timeout=settings.request_timeout_s,
                retries=0,  # retries are ours, bounded and reported
            ),
        )
        self._in_move = False

    @property
    def device(self) -> str:
        s = self.settings
        return f"rotary table {s.host}:{s.port} (Modbus device {s.device_id})"

    @property
    def limits(self) -> AngleLimits:
        return self.settings.limits

    # -- connection --------------------------------------------------------------------

    def connect(self) -> None:
        """Connect with bounded retries and write the configured speed."""
        s = self.settings
        for attempt in range(1, s.connect_retries + 1):
            if self._open():
                self._write(s.registers.speed_register, s.registers.encode_speed(s.speed_deg_s))
                return
            if attempt < s.connect_retries:
                time.sleep(s.retry_delay_s)
        raise MachineError(
            self.device,
            f"cannot connect after {s.connect_retries} attempts",
            hint=f"check that the controller is powered and listens on {s.host}:{s.port}, "
            "and that the network and firewall let TCP through",
        )

    def close(self) -> None:
        with contextlib.suppress(OSError):  # a socket that is gone already
            self._client.close()

    def __enter__(self) -> ModbusTable:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- the RotaryTable protocol ------------------------------------------------------

    def rotate_to(self, angle_deg: float) -> None:
        """Turn to `angle_deg` and wait until the controller reports it in position."""
        check_target(self.device, angle_deg, self.settings.limits)
        regs = self.settings.registers
        target_counts = regs.deg_to_counts(angle_deg)
        if self.status() is Status.FAULT:
            raise MachineError(
                self.device,
                f"refusing to move to {angle_deg:g} deg: the drive is in "
                f"{fault_text(self.read_fault())}",
                hint="find the cause at the drive, then clear the fault",
            )
        try:
            self._write(regs.target, regs.encode_angle(angle_deg))
            self._in_move = True  # from here a lost answer may leave the table moving
            self._write(regs.command_register, [Command.MOVE])
            self._wait_in_position(target_counts, angle_deg)
        except MachineError as exc:
            stop = self._stop_after_failure(reconnect=isinstance(exc, _LinkError))
            raise MachineError(
                self.device,
                f"{exc.message} during the move to {angle_deg:g} deg; {stop}",
                hint=exc.hint,
            ) from exc
        finally:
            self._in_move = False

    def read_angle(self) -> float:
        """The encoder reading, deg."""
        regs = self.settings.registers
        return regs.decode_angle(self._read(regs.actual))

    def home(self) -> None:
        self.rotate_to(self.settings.home_deg)

    # -- the rest of the controller ----------------------------------------------------

    def stop(self) -> None:
        """Command a stop; the table holds where it is."""
        self._write(self.settings.registers.command_register, [Command.STOP])

    def status(self) -> Status:
        reg = self.settings.registers.status_register
        (value,) = self._read(reg)
        try:
            return Status(value)
        except ValueError:
            raise MachineError(
                self.device,
                f"unknown value {value} in {reg.describe()}",
                hint="check the register map and status codes against the controller manual",
            ) from None

    def read_fault(self) -> int:
        """The drive's fault code (0: none)."""
        (code,) = self._read(self.settings.registers.fault_register)
        return code

    def clear_fault(self) -> None:
        """Ask the drive to leave the fault state; raise if it stays there."""
        self._write(self.settings.registers.command_register, [Command.CLEAR_FAULT])
        if self.status() is Status.FAULT:
            raise MachineError(
                self.device,
                f"still in {fault_text(self.read_fault())} after clearing",
                hint="the cause persists; check the drive",
            )

    def describe(self) -> dict[str, Any]:
        s = self.settings
        return {
            "driver": "modbus",
            "host": s.host,
            "port": s.port,
            "device_id": s.device_id,
            "registers": {name: getattr(s.registers, name) for name in RegisterMap.field_names()},
            "limits_deg": [s.limits.lower_deg, s.limits.upper_deg],
            "speed_deg_s": s.speed_deg_s,
            "request_timeout_s": s.request_timeout_s,
            "move_timeout_s": s.move_timeout_s,
        }

    # -- internals ---------------------------------------------------------------------

    def _wait_in_position(self, target_counts: int, angle_deg: float) -> None:
        s = self.settings
        regs = s.registers
        deadline = time.monotonic() + s.move_timeout_s
        while True:
            state = self.status()
            if state is Status.FAULT:
                code = self.read_fault()
                raise MachineError(
                    self.device,
                    f"drive {fault_text(code)} in {regs.fault_register.describe()}, "
                    f"table at {self.read_angle():.6f} deg",
                    hint="find the cause at the drive, then clear the fault",
                )
            counts = regs.deg_to_counts(self.read_angle())
            off_deg = abs(counts - target_counts) * regs.deg_per_count
            arrived = off_deg <= s.in_position_tolerance_deg
            if state is Status.IN_POSITION and arrived:
                return
            if state is Status.STOPPED:
                raise MachineError(
                    self.device,
                    f"{regs.status_register.describe()} reads stopped, table at "
                    f"{regs.counts_to_deg(counts):.6f} deg",
                    hint="a stop was commanded at the controller or by another client",
                )
            remaining_s = deadline - time.monotonic()
            if remaining_s <= 0:
                raise MachineError(
                    self.device,
                    f"not in position after {s.move_timeout_s:g} s: "
                    f"{regs.status_register.describe()} reads "
                    f"{state.name.lower().replace('_', ' ')}, table at "
                    f"{regs.counts_to_deg(counts):.6f} deg",
                    hint="check that the table turns freely; raise move_timeout_s for long moves",
                )
            time.sleep(min(s.poll_interval_s, remaining_s))

    def _stop_after_failure(self, *, reconnect: bool) -> str:
        """Best-effort stop after a failed move: one reconnect if the link broke, no retries.
        Returns what happened, for the error message: "stop sent" or "stop not sent: …"."""
        if reconnect:
            self.close()
            if not self._open():
                return "stop not sent: cannot reconnect; stop the table at the controller"
        try:
            self.stop()
        except MachineError as exc:
            return f"stop not sent: {exc.message}; stop the table at the controller"
        return "stop sent"

    def _open(self) -> bool:
        """One connection attempt. pymodbus reports most failures by returning False; a
        host name it cannot encode or resolve may raise instead."""
        try:
            return bool(self._client.connect())
        except (OSError, UnicodeError, ValueError):
            self.close()
            return False

    def _ensure_connected(self) -> None:
        if not self._client.connected:
            self.connect()

    def _read(self, reg: Register) -> list[int]:
        response = self._transact(
            "reading",
            reg,
            lambda: self._client.read_holding_registers(
                reg.address, count=reg.words, device_id=self.settings.device_id
            ),
        )
        registers: list[int] = list(getattr(response, "registers", None) or [])
        if len(registers) != reg.words:
            raise MachineError(
                self.device,
                f"answered {len(registers)} words reading {reg.describe()}",
                hint="check the register map against the controller manual",
            )
        return registers

    def _write(self, reg: Register, values: Sequence[int]) -> None:
        self._transact(
            "writing",
            reg,
            lambda: self._client.write_registers(
                reg.address, list(values), device_id=self.settings.device_id
            ),
        )

    def _transact(self, verb: str, reg: Register, request: Callable[[], Any]) -> Any:
        """One request, checked. A connection the controller closed while idle (many close
        idle sockets) is reopened and the request sent once more; never during a move."""
        try:
            response = self._send(verb, reg, request)
        except _LinkError as exc:
            if not exc.connection_lost or self._in_move:
                raise
            response = self._send(verb, reg, request)
        self._check_response(response, verb, reg)
        return response

    def _send(self, verb: str, reg: Register, request: Callable[[], Any]) -> Any:
        self._ensure_connected()
        try:
            return request()
        except (ModbusException, OSError) as exc:
            # pymodbus turns some socket errors into its own and lets others through (a
            # reset while it waits for the answer): both are the link failing
            self.close()  # a late answer must not be taken for the next one
            raise self._link_error(verb, reg, exc) from exc

    def _check_response(self, response: Any, verb: str, reg: Register) -> None:
        if not response.isError():
            return
        code = int(getattr(response, "exception_code", 0))
        text, hint = _EXCEPTION_TEXT.get(code, ("unknown exception", "see the controller manual"))
        raise MachineError(
            self.device, f"exception response '{text}' (code {code}) {verb} {reg.describe()}",
            hint=hint,
        )

    def _link_error(self, verb: str, reg: Register, exc: Exception) -> _LinkError:
        s = self.settings
        lost = isinstance(exc, ConnectionException) or (
            isinstance(exc, OSError) and not isinstance(exc, TimeoutError))
        if lost:
            what = f"connection lost {verb} {reg.describe()}{_os_reason(exc)}"
        else:
            what = f"no answer within {s.request_timeout_s:g} s {verb} {reg.describe()}"
        return _LinkError(
            self.device,
            what,
            hint=f"check the network to {s.host}:{s.port}, that the controller is on, "
            f"and that device id {s.device_id} is right",
            connection_lost=lost,
        )


def _os_reason(exc: Exception) -> str:
    """The operating system's words for a socket error (": connection reset by peer")."""
    if isinstance(exc, OSError) and exc.strerror:
        return f": {exc.strerror[0].lower()}{exc.strerror[1:]}"
    return ""


class _LinkError(MachineError):
    """The controller did not answer or the connection broke (as opposed to a refusal)."""

    def __init__(self, device: str, message: str, *, hint: str, connection_lost: bool) -> None:
        super().__init__(device, message, hint=hint)
        self.connection_lost = connection_lost
