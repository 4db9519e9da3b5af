"""The guards and adapters a composed machine puts between the program and its drivers.

Limits are enforced here before any driver sees a target, whatever the driver (safety,
issue 6 part 7); followers keep the virtual world where a real part stands, so the virtual
camera sees what the real machine would show; a stamped camera's frames carry the readings.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace

from rotcal.drivers.config import CameraSection
from rotcal.drivers.modbus_table import AngleLimits, check_target
from rotcal.machine import (
    AxisLimits,
    Camera,
    Frame,
    LinearAxes,
    MachineError,
    RotaryTable,
    Window,
)


class LimitedTable:
    """A table that refuses targets outside the configured limits before its driver sees them."""

    def __init__(self, table: RotaryTable, limits: AngleLimits, device: str) -> None:
        self._table, self.limits, self.device = table, limits, device

    def rotate_to(self, angle_deg: float) -> None:
        check_target(self.device, angle_deg, self.limits)
        self._table.rotate_to(angle_deg)

    def read_angle(self) -> float:
        return self._table.read_angle()

    def home(self) -> None:
        self._table.home()


class FollowingTable:
    """A real table driving the virtual world's table: after every move (or failed move),
    the world's table is put where the real encoder says, so virtual images match it."""

    def __init__(self, real: RotaryTable, world: RotaryTable) -> None:
        self.real, self._world = real, world

    def rotate_to(self, angle_deg: float) -> None:
        try:
            self.real.rotate_to(angle_deg)
        finally:
            self._follow()

    def read_angle(self) -> float:
        return self.real.read_angle()

    def home(self) -> None:
        try:
            self.real.home()
        finally:
            self._follow()

    def _follow(self) -> None:
        try:
            angle_deg = self.real.read_angle()
        except MachineError:
            return  # the real table's own error says what went wrong
        self._world.rotate_to(angle_deg)


class FollowingAxes:
    """Real axes driving the virtual world's axes, so virtual images show where they stand.

    The world is given the command the real axes carried out (the same targets, or home),
    so a served virtual CMM of the same scene and seed and the world draw the same settling
    scatter and stand identically; then, and after a failed move, any world axis whose
    reading differs from the real one by more than `tolerance_mm` is put where the real
    axis reads. Locks and limits are the real axes'.
    """

    def __init__(self, real: LinearAxes, world: LinearAxes, tolerance_mm: float) -> None:
        self.real, self._world, self.tolerance_mm = real, world, tolerance_mm

    @property
    def names(self) -> tuple[str, ...]:
        return self.real.names

    def limits(self, axis: str) -> AxisLimits:
        return self.real.limits(axis)

    def move_to(self, targets: Mapping[str, float]) -> None:
        try:
            self.real.move_to(targets)
        except MachineError:
            self._follow(tuple(targets))
            raise
        self._world.move_to(targets)
        self._follow(tuple(targets))

    def read(self, axis: str) -> float:
        return self.real.read(axis)

    def lock(self, axis: str) -> None:
        self.real.lock(axis)

    def unlock(self, axis: str) -> None:
        self.real.unlock(axis)

    def is_locked(self, axis: str) -> bool:
        return self.real.is_locked(axis)

    def home(self) -> None:
        try:
            self.real.home()
        except MachineError:
            self._follow(self.names)
            raise
        self._world.home()
        self._follow(self.names)

    def _follow(self, axes: tuple[str, ...]) -> None:
        try:
            readings = {name: self.real.read(name) for name in axes}
        except MachineError:
            return  # the real axes' own error says what went wrong
        apart = {name: reading for name, reading in readings.items()
                 if abs(self._world.read(name) - reading) > self.tolerance_mm}
        if apart:
            self._world.move_to(apart)


class LimitedAxes:
    """Linear axes whose configured limits (tighter than travel) are enforced before moving."""

    def __init__(self, axes: LinearAxes, limits_mm: Mapping[str, tuple[float, float]]) -> None:
        self._axes = axes
        self._limits = {
            name: self.narrowed(axes.limits(name), limits_mm.get(name)) for name in axes.names
        }

    @staticmethod
    def narrowed(travel: AxisLimits, configured: tuple[float, float] | None) -> AxisLimits:
        if configured is None:
            return travel
        return AxisLimits(max(travel.lower_mm, configured[0]), min(travel.upper_mm, configured[1]))

    @property
    def names(self) -> tuple[str, ...]:
        return self._axes.names

    def limits(self, axis: str) -> AxisLimits:
        if axis not in self._limits:
            raise MachineError(f"CMM axis {axis}", "no such axis", hint="the axes are X, Y, Z")
        return self._limits[axis]

    def move_to(self, targets: Mapping[str, float]) -> None:
        for axis, target_mm in targets.items():
            limits = self.limits(axis)
            if not (math.isfinite(target_mm) and limits.contains(target_mm)):
                raise MachineError(
                    f"CMM axis {axis}",
                    f"target {target_mm:g} mm is outside the configured limits "
                    f"[{limits.lower_mm:g}, {limits.upper_mm:g}] mm; nothing moved",
                    hint="the machine configuration's axes.limits_mm refuse it",
                )
        self._axes.move_to(targets)

    def read(self, axis: str) -> float:
        return self._axes.read(axis)

    def lock(self, axis: str) -> None:
        self._axes.lock(axis)

    def unlock(self, axis: str) -> None:
        self._axes.unlock(axis)

    def is_locked(self, axis: str) -> bool:
        return self._axes.is_locked(axis)

    def home(self) -> None:
        self._axes.home()


class StampedCamera:
    """A camera whose frames carry the axis readings and table angle at capture, with its
    lens's configured data (None where the configuration gives none)."""

    def __init__(self, camera: Camera, axes: LinearAxes,
                 table: RotaryTable, lens: CameraSection) -> None:
        self.camera, self._axes, self._table = camera, axes, table
        self.depth_of_field_mm = lens.depth_of_field_mm
        self.in_focus_blur_px = lens.in_focus_blur_px

    @property
    def shape(self) -> tuple[int, int]:
        return self.camera.shape

    @property
    def pixel_size_mm(self) -> float:
        return self.camera.pixel_size_mm

    def capture(self, window: Window | None = None) -> Frame:
        readings_mm = {name: self._axes.read(name) for name in self._axes.names}
        table_deg = self._table.read_angle()
        return replace(self.camera.capture(window), readings_mm=readings_mm,
                       table_deg=table_deg)
