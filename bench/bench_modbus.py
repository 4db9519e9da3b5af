"""The Modbus table driver over loopback against the served virtual table.

Request latency (ours: the driver's read_angle; baseline: a bare pymodbus read of the same
registers), the overhead a move adds to the table's own motion time, and how long each
injected fault takes to surface as a MachineError against the driver's stated bound.
"""

from __future__ import annotations

import socket
import statistics
import time
from collections.abc import Callable
from typing import Any

from pymodbus.client import ModbusTcpClient

from bench.common import Row, Section
from rotcal.drivers.modbus_table import AngleLimits, ModbusTable, ModbusTableSettings
from rotcal.drivers.sim_table import Fault, SimTableServer
from rotcal.drivers.virtual import EXAMPLE_SCENE, VirtualMachine, parse_scene
from rotcal.machine import MachineError

READS = 500
MOVES = 20
TIME_SCALE = 0.05  # real s per simulated s of motion
MOVE_DEG = 90.0


def _settings(port: int, **overrides: Any) -> ModbusTableSettings:
    values: dict[str, Any] = {
        "port": port, "limits": AngleLimits(-370.0, 370.0), "request_timeout_s": 0.25,
        "move_timeout_s": 2.0, "connect_retries": 3, "retry_delay_s": 0.05,
        "poll_interval_s": 0.005,
    }
    values.update(overrides)
    return ModbusTableSettings(**values)


def _percentile_ms(samples_s: list[float], q: float) -> float:
    ordered = sorted(samples_s)
    return 1e3 * ordered[min(len(ordered) - 1, round(q * (len(ordered) - 1)))]


def _timed(fn: Callable[[], object], n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def _latency(server: SimTableServer, driver: ModbusTable) -> list[Row]:
    raw: Any = ModbusTcpClient("127.0.0.1", port=server.port, timeout=1.0, retries=0)
    raw.connect()
    address = server.registers.actual_angle
    bare = _timed(lambda: raw.read_holding_registers(address, count=2, device_id=1), READS)
    raw.close()
    ours = _timed(driver.read_angle, READS)
    return [
        Row("read actual angle, median", _percentile_ms(ours, 0.5), "ms",
            baseline=_percentile_ms(bare, 0.5), note=f"{READS} reads; baseline: bare pymodbus"),
        Row("read actual angle, 95th percentile", _percentile_ms(ours, 0.95), "ms",
            baseline=_percentile_ms(bare, 0.95)),
    ]


def _move_overhead(server: SimTableServer, driver: ModbusTable) -> list[Row]:
    overheads_s = []
    for i in range(MOVES):
        target = MOVE_DEG if i % 2 == 0 else 0.0
        motion_s = server.table.motion_time_s(target) * TIME_SCALE
        t0 = time.perf_counter()
        driver.rotate_to(target)
        overheads_s.append(time.perf_counter() - t0 - motion_s)
    poll_ms = 1e3 * driver.settings.poll_interval_s
    median_ms = 1e3 * statistics.median(overheads_s)
    return [Row("move overhead beyond the table's motion time, median", median_ms, "ms",
                target=f"< poll interval ({poll_ms:g} ms) + 5 ms", met=median_ms < poll_ms + 5,
                note=f"{MOVES} moves of {MOVE_DEG:g} deg at time scale {TIME_SCALE}")]


def _fault_latency(server: SimTableServer, driver: ModbusTable) -> list[Row]:
    rows = []
    bound_s = driver.settings.move_bound_s
    for fault in Fault:
        driver.rotate_to(0.0)
        server.inject(fault, on_next_move=True, after_s=0.05)
        t0 = time.perf_counter()
        try:
            driver.rotate_to(MOVE_DEG)
            elapsed_s: float | None = None
        except MachineError:
            elapsed_s = time.perf_counter() - t0
        server.clear()
        if fault is Fault.DRIVE_FAULT:
            driver.clear_fault()
        driver.stop()
        rows.append(Row(f"{fault.value} mid-move: surfaced after", elapsed_s, "s",
                        target=f"<= move bound {bound_s:g} s",
                        met=elapsed_s is not None and elapsed_s <= bound_s,
                        note="injected 0.05 s into the move"))
    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    refused = ModbusTable(_settings(port))
    t0 = time.perf_counter()
    try:
        refused.read_angle()
        refused_s: float | None = None
    except MachineError:
        refused_s = time.perf_counter() - t0
    connect_bound_s = refused.settings.connect_bound_s
    rows.append(Row("refused connection: surfaced after", refused_s, "s",
                    target=f"<= connect bound {connect_bound_s:g} s",
                    met=refused_s is not None and refused_s <= connect_bound_s,
                    note="3 attempts, 0.05 s apart"))
    return rows


def run() -> list[Section]:
    table = VirtualMachine(parse_scene(EXAMPLE_SCENE, "example")).table
    with SimTableServer(table, time_scale=TIME_SCALE) as server, \
            ModbusTable(_settings(server.port)) as driver:
        driver.connect()
        rows = _latency(server, driver) + _move_overhead(server, driver)
        rows += _fault_latency(server, driver)
    return [Section(
        "Rotary table over Modbus TCP (loopback, served virtual table)", rows,
        notes=["request timeout 0.25 s, move timeout 2 s, poll 5 ms; "
               "move bound = move timeout + 5 request timeouts",
               "no answer waits one request timeout, then tries a stop that also times out"],
    )]
