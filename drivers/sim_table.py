"""A table served over Modbus TCP with the shared register map, for tests and hybrid runs.

`SimTableServer` plays the controller: it serves any object with `rotate_to(angle_deg)`,
`read_angle()` and `motion_time_s(target_deg)` (the virtual machine's table has exactly
those) on pymodbus's server, reacting to writes through `SimDevice(action=...)`. A move
takes the served table's motion time, multiplied by `time_scale` (real s per simulated s),
during which the status reads "moving" and the actual angle goes linearly from start to
target; the served object is moved once, when the motion ends (or where a stop or a drive
fault halts it, rounded to an encoder count).

Faults can be injected for tests: no answer, exception response, drive fault, a dropped
connection. It binds to 127.0.0.1 unless told otherwise; port 0 picks a free port.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import enum
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, cast

from pymodbus.constants import ExcCodes
from pymodbus.server import ModbusTcpServer
from pymodbus.simulator import DataType, SimData, SimDevice

from rotcal.drivers.modbus_registers import (
    Command,
    FaultCode,
    RegisterMap,
    Status,
    decode_int32,
)
from rotcal.machine import MachineError

_THREAD_TIMEOUT_S = 5.0
MAX_TIME_SCALE = 1000.0  # real seconds per simulated second; beyond, a move never ends
_T = TypeVar("_T")


class ServedTable(Protocol):
    """What the server needs of a table: where it is, how to move it, how long that takes."""

    def rotate_to(self, angle_deg: float) -> None: ...

    def read_angle(self) -> float: ...

    def motion_time_s(self, target_deg: float) -> float: ...


class Fault(enum.Enum):
    NO_ANSWER = "no answer"  # requests are swallowed: nothing applied, nothing sent
    EXCEPTION_RESPONSE = "exception response"  # every request answered 'device failure'
    DRIVE_FAULT = "drive fault"  # motion halts, status fault, until cleared by command
    DROP_CONNECTION = "dropped connection"  # every open connection closed, once


@dataclass
class _Motion:
    start_deg: float
    target_deg: float
    start_s: float  # time.monotonic()
    duration_s: float  # real seconds
    settle: asyncio.TimerHandle

    def angle_at(self, now_s: float) -> float:
        fraction = min(1.0, (now_s - self.start_s) / self.duration_s)
        return self.start_deg + (self.target_deg - self.start_deg) * fraction


class SimTableServer:
    """The controller of a served table. Use as a context manager, or start()/stop()."""

    def __init__(
        self,
        table: ServedTable,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        registers: RegisterMap | None = None,
        device_id: int = 1,
        time_scale: float = 1.0,
    ) -> None:
        if not 0 <= time_scale <= MAX_TIME_SCALE:  # NaN fails this too
            raise ValueError(f"time_scale {time_scale} must be from 0 to {MAX_TIME_SCALE:g}")
        self.table = table
        self.host = host
        self.registers = registers or RegisterMap()
        self.device_id = device_id
        self.time_scale = time_scale
        self._requested_port = port
        self._port: int | None = None
        self._words: dict[int, int] = {}  # the writable registers' words
        regs = self.registers
        for reg in (regs.target, regs.speed_register, regs.command_register):
            for address in reg.addresses:
                self._words[address] = 0
        self._status = Status.IN_POSITION
        self._fault_code = FaultCode.NONE
        self._motion: _Motion | None = None
        self._active: set[Fault] = set()
        self._on_next_move: list[tuple[Fault, float]] = []
        self._pending: list[asyncio.TimerHandle] = []  # faults scheduled for later
        self._loop: asyncio.AbstractEventLoop | None = None
        self._server: ModbusTcpServer | None = None
        self._stopping: asyncio.Event | None = None
        self._thread: threading.Thread | None = None

    # -- lifecycle ---------------------------------------------------------------------

    @property
    def port(self) -> int:
        if self._port is None:
            raise RuntimeError("the server is not started")
        return self._port

    def start(self) -> None:
        """Bind and serve in a background thread; returns once it listens."""
        if self._thread is not None:
            raise RuntimeError("already started")
        ready: concurrent.futures.Future[int] = concurrent.futures.Future()
        self._thread = threading.Thread(
            target=lambda: asyncio.run(self._serve(ready)), name="sim-table", daemon=True
        )
        self._thread.start()
        try:
            self._port = ready.result(timeout=_THREAD_TIMEOUT_S)
        except Exception as exc:
            self._thread.join(timeout=_THREAD_TIMEOUT_S)
            self._thread = None
            raise MachineError(
                f"served table {self.host}:{self._requested_port}",
                f"cannot listen: {exc}",
                hint="is the port in use, or the address not one of this host's?",
            ) from exc

    def stop(self) -> None:
        """Stop serving and join the thread (idempotent)."""
        if self._thread is None:
            return
        if self._loop is not None and self._stopping is not None:
            self._loop.call_soon_threadsafe(self._stopping.set)
        self._thread.join(timeout=_THREAD_TIMEOUT_S)
        self._thread = None

    def __enter__(self) -> SimTableServer:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def serve_until_interrupted(self) -> None:
        """Block the calling thread while serving (the command line's loop)."""
        if self._thread is None:
            raise RuntimeError("the server is not started")
        self._thread.join()

    async def _serve(self, ready: concurrent.futures.Future[int]) -> None:
        try:
            self._loop = asyncio.get_running_loop()
            self._stopping = asyncio.Event()
            self._server = ModbusTcpServer(
                self._device(),
                address=(self.host, self._requested_port),
                trace_packet=self._trace_packet,
            )
            await self._server.serve_forever(background=True)
            listener: Any = self._server.transport
            port = int(listener.sockets[0].getsockname()[1])
        except BaseException as exc:
            ready.set_exception(exc)
            return
        ready.set_result(port)
        await self._stopping.wait()
        if self._motion is not None:
            self._motion.settle.cancel()
        await self._server.shutdown()  # type: ignore[no-untyped-call]

    def _device(self) -> SimDevice:
        return SimDevice(
            id=self.device_id,
            simdata=[
                SimData(address=reg.address, count=reg.words, datatype=DataType.REGISTERS)
                for reg in self.registers.registers()
            ],
            action=self._action,
        )

    # -- fault injection (any thread) --------------------------------------------------

    def inject(self, fault: Fault, *, on_next_move: bool = False, after_s: float = 0.0) -> None:
        """Raise `fault` now, `after_s` from now, or `after_s` after the next move starts.

        No answer and exception responses last until `clear()`; a drive fault until a
        clear-fault command (or `clear()`); a dropped connection happens once.
        """
        if on_next_move:
            self._call(lambda: self._on_next_move.append((fault, after_s)))
        else:
            self._call(lambda: self._later(after_s, fault))

    def clear(self) -> None:
        """End every injected fault and forget armed ones."""

        def clear_all() -> None:
            self._active.clear()
            self._on_next_move.clear()
            for handle in self._pending:
                handle.cancel()
            self._pending.clear()
            self._clear_drive_fault()

        self._call(clear_all)

    def snapshot(self) -> tuple[Status, float]:
        """(status, angle deg) as the controller sees them now."""
        return self._call(lambda: (self._current_status(), self._current_deg()))

    def _call(self, fn: Callable[[], _T]) -> _T:
        if self._loop is None or self._thread is None:
            raise RuntimeError("the server is not started")

        async def run() -> _T:
            return fn()

        return asyncio.run_coroutine_threadsafe(run(), self._loop).result(_THREAD_TIMEOUT_S)

    def _later(self, after_s: float, fault: Fault) -> None:
        assert self._loop is not None
        if after_s > 0:
            self._pending.append(self._loop.call_later(after_s, self._raise_fault, fault))
        else:
            self._raise_fault(fault)

    def _raise_fault(self, fault: Fault) -> None:
        if fault is Fault.DROP_CONNECTION:
            assert self._server is not None
            for connection in list(self._server.active_connections.values()):
                connection.close()
        elif fault is Fault.DRIVE_FAULT:
            self._halt()
            self._status = Status.FAULT
            self._fault_code = FaultCode.FOLLOWING_ERROR
        else:
            self._active.add(fault)

    def _trace_packet(self, sending: bool, data: bytes) -> bytes:
        return b"" if sending and Fault.NO_ANSWER in self._active else data

    # -- the controller (server loop only) ---------------------------------------------

    async def _action(
        self,
        function_code: int,
        start_address: int,
        address: int,
        count: int,
        registers: list[int],
        set_values: list[int] | list[bool] | None,
    ) -> ExcCodes | None:
        """pymodbus calls this before every access; `registers` is the whole block."""
        if Fault.NO_ANSWER in self._active:
            return ExcCodes.DEVICE_BUSY  # swallowed by _trace_packet
        if Fault.EXCEPTION_RESPONSE in self._active:
            return ExcCodes.DEVICE_FAILURE
        values = cast(list[int] | None, set_values)  # register functions only
        if values is not None:
            refusal = self._apply_write({address + i: int(v) for i, v in enumerate(values)})
            if refusal is not None:
                return refusal
        image = self._image()
        for reg_address, value in image.items():
            registers[reg_address - start_address] = value
        if values is not None:  # the write lands as the controller's image (command -> 0)
            for i in range(len(values)):
                values[i] = image[address + i]
        return None

    def _apply_write(self, written: dict[int, int]) -> ExcCodes | None:
        if any(a not in self._words for a in written):
            return ExcCodes.ILLEGAL_ADDRESS  # read-only registers
        regs = self.registers
        words = {**self._words, **written}
        try:
            command = Command(words[regs.command])
        except ValueError:
            return ExcCodes.ILLEGAL_VALUE
        self._words = words
        self._words[regs.command] = Command.NONE
        if command is Command.MOVE:
            target = [words[a] for a in regs.target.addresses]
            self._start_move(regs.counts_to_deg(decode_int32(target, regs.word_order)))
        elif command is Command.STOP:
            self._halt()
        elif command is Command.CLEAR_FAULT:
            self._clear_drive_fault()
        return None

    def _image(self) -> dict[int, int]:
        regs = self.registers
        image = dict(self._words)
        actual_words = regs.encode_angle(self._current_deg())
        image.update(zip(regs.actual.addresses, actual_words, strict=True))
        image[regs.status] = self._current_status()
        image[regs.fault_code] = self._fault_code
        return image

    def _current_deg(self) -> float:
        if self._motion is not None:
            return self._motion.angle_at(time.monotonic())
        return self.table.read_angle()

    def _current_status(self) -> Status:
        return Status.MOVING if self._motion is not None else self._status

    def _start_move(self, target_deg: float) -> None:
        if self._status is Status.FAULT:
            return  # a faulted drive ignores motion commands
        self._halt()
        try:
            duration_s = self.table.motion_time_s(target_deg) * self.time_scale
        except (MachineError, ValueError):
            self._status, self._fault_code = Status.FAULT, FaultCode.TARGET_REFUSED
            return
        assert self._loop is not None
        settle = self._loop.call_later(max(duration_s, 0.0), self._settle)
        self._motion = _Motion(
            self.table.read_angle(), target_deg, time.monotonic(), max(duration_s, 1e-9), settle
        )
        for fault, after_s in self._on_next_move:
            self._later(after_s, fault)
        self._on_next_move.clear()

    def _settle(self) -> None:
        if self._motion is None:
            return
        target_deg = self._motion.target_deg
        self._motion = None
        self._place(target_deg, Status.IN_POSITION)

    def _halt(self) -> None:
        """Stop a move where the table is now."""
        if self._motion is None:
            return
        motion, self._motion = self._motion, None
        motion.settle.cancel()
        now_s = time.monotonic()
        arrived = now_s >= motion.start_s + motion.duration_s
        self._place(motion.angle_at(now_s), Status.IN_POSITION if arrived else Status.STOPPED)

    def _place(self, angle_deg: float, status: Status) -> None:
        regs = self.registers
        try:
            self.table.rotate_to(regs.counts_to_deg(regs.deg_to_counts(angle_deg)))
        except (MachineError, ValueError):
            self._status, self._fault_code = Status.FAULT, FaultCode.TARGET_REFUSED
            return
        self._status = status

    def _clear_drive_fault(self) -> None:
        if self._status is Status.FAULT:
            self._status, self._fault_code = Status.STOPPED, FaultCode.NONE
