"""A hypothesis state machine drives the driver against the served table.

Moves, refusals, stops by another client, injected faults and reconnects, in any order.
Invariants: the driver's angle is the served table's, and every injected fault surfaces as
a MachineError within the driver's stated bound.
"""

from __future__ import annotations

import threading
import time

from hypothesis import settings
from hypothesis import strategies as st
from hypothesis.stateful import RuleBasedStateMachine, invariant, rule

from rotcal.drivers.modbus_registers import Status
from rotcal.drivers.modbus_table import ModbusTable
from rotcal.drivers.sim_table import Fault, SimTableServer
from rotcal.machine import MachineError

from .test_modbus_table import SCHEDULING_SLACK_S, fast_settings, on_a_count
from .test_sim_table import KinematicTable

LIMIT_DEG = 370.0  # fast_settings' limits
angles = st.floats(-360.0, 360.0, allow_nan=False)
beyond = st.floats(LIMIT_DEG, 1e6, exclude_min=True) | st.floats(-1e6, -LIMIT_DEG, exclude_max=True)


class DriverAgainstServedTable(RuleBasedStateMachine):
    def __init__(self) -> None:
        super().__init__()
        self.table = KinematicTable(speed_deg_s=360.0)
        self.server = SimTableServer(self.table, time_scale=0.2)  # half a turn: 0.1 s
        self.server.start()
        config = fast_settings(self.server.port, request_timeout_s=0.1, move_timeout_s=1.0)
        self.driver = ModbusTable(config)
        self.other = ModbusTable(config)  # another client, e.g. an operator's panel

    def teardown(self) -> None:
        self.driver.close()
        self.other.close()
        self.server.stop()

    def far_target(self) -> float:
        """A target half a turn away, so that a fault at the move's start lands mid-move."""
        here = self.table.read_angle()
        return here - 180.0 if here > 0 else here + 180.0

    @rule(angle=angles)
    def move(self, angle: float) -> None:
        self.driver.rotate_to(angle)
        assert self.driver.read_angle() == on_a_count(angle)

    @rule(angle=beyond)
    def refuse_beyond_the_limits(self, angle: float) -> None:
        moves = self.table.moves
        try:
            self.driver.rotate_to(angle)
        except MachineError as exc:
            assert "outside the limits" in exc.message
        else:
            raise AssertionError(f"{angle} deg was not refused")
        assert self.table.moves == moves

    @rule()
    def stop_at_rest(self) -> None:
        self.driver.stop()
        assert self.driver.status() is not Status.MOVING

    @rule(angle=angles, delay_s=st.floats(0.0, 0.05))
    def stopped_by_another_client(self, angle: float, delay_s: float) -> None:
        stopper = threading.Timer(delay_s, self.other.stop)
        stopper.start()
        try:
            self.driver.rotate_to(angle)
        except MachineError as exc:
            assert "reads stopped" in exc.message
        finally:
            stopper.join()

    @rule(fault=st.sampled_from(list(Fault)))
    def fault_mid_move(self, fault: Fault) -> None:
        self.server.inject(fault, on_next_move=True)
        start = time.monotonic()
        try:
            self.driver.rotate_to(self.far_target())
        except MachineError as exc:
            assert self.driver.device in str(exc)
            assert "register" in exc.message
        else:
            raise AssertionError(f"{fault.value} did not surface")
        assert time.monotonic() - start <= self.driver.settings.move_bound_s + SCHEDULING_SLACK_S
        if fault is Fault.DRIVE_FAULT:
            self.driver.clear_fault()
        elif fault in (Fault.NO_ANSWER, Fault.EXCEPTION_RESPONSE):
            self.server.clear()
            self.driver.stop()  # the motion went on while the table could not be told

    @rule()
    def connection_dropped_at_rest(self) -> None:
        self.server.inject(Fault.DROP_CONNECTION)

    @invariant()
    def the_driver_reads_the_served_table(self) -> None:
        assert self.driver.read_angle() == self.table.read_angle()


# each step is real Modbus traffic; fewer, shorter runs than the profile's default
DriverAgainstServedTable.TestCase.settings = settings(max_examples=8, stateful_step_count=8)
test_driver_against_served_table = DriverAgainstServedTable.TestCase
