"""The CMM's X, Y, Z: travel limits, locks, scale errors, repeatability, 0.5 µm readings.

Each axis is servoed on its scale: after a move the scale reads the target plus a small
settling scatter (repeatability), and the carriage truly stands where the scale, with its
own error e(x), reads that value. The reading shown is quantised to the scale resolution.
Scale error e(x) = s·(x − x_lower) + A·sin(2π·x/P + φ): a linear part s (ppm) and a periodic
part (amplitude A, period P), both drawn once per axis from the machine seed; sizes keep the length
error of any move inside the PEARL 555 MPE (2.5 + 3·L/1000) µm (docs/virtual-machine.md).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np

from rotcal.drivers.virtual.rng import Seeds
from rotcal.drivers.virtual.scene import CmmSpec, ErrorSpec
from rotcal.drivers.virtual.timing import Clock, Profile
from rotcal.machine import AXIS_NAMES, AxisLimits, MachineError


@dataclass(frozen=True)
class ScaleError:
    """e(x) in mm of one axis's scale."""

    linear_ppm: float
    periodic_mm: float
    period_mm: float
    phase_rad: float
    reference_mm: float

    def at(self, x_mm: float) -> float:
        return (self.linear_ppm * 1e-6 * (x_mm - self.reference_mm)
                + self.periodic_mm * math.sin(2.0 * math.pi * x_mm / self.period_mm
                                              + self.phase_rad))

    def position_reading(self, scale_mm: float) -> float:
        """The true position where the scale reads `scale_mm` (solves x + e(x) = r)."""
        x = scale_mm
        for _ in range(4):  # |e'| ≤ 1e-4, so this converges to machine precision
            x = scale_mm - self.at(x)
        return x


class _Axis:
    def __init__(self, name: str, limits: AxisLimits, home_mm: float, resolution_mm: float,
                 errors: ErrorSpec, seeds: Seeds) -> None:
        self.name = name
        self.limits = limits
        self.resolution_mm = resolution_mm
        self.locked = False
        self._rng = seeds.run_stream(f"axis {name}")
        made = seeds.machine_stream(f"axis {name}")
        on = errors.enabled
        self._scale = ScaleError(
            linear_ppm=float(made.uniform(-1, 1)) * errors.scale_ppm if on else 0.0,
            periodic_mm=errors.scale_periodic_um * 1e-3 if on else 0.0,
            period_mm=float(made.uniform(20.0, 60.0)),
            phase_rad=float(made.uniform(0.0, 2.0 * math.pi)),
            reference_mm=limits.lower_mm,
        )
        self._scatter_mm = errors.repeatability_um * 1e-3 if on else 0.0
        self.target_mm = math.nan
        self.move(home_mm)

    def move(self, target_mm: float) -> None:
        """Come to rest at `target_mm` on the scale (no move, no new scatter, if there)."""
        if target_mm == self.target_mm:
            return
        self.target_mm = target_mm
        scatter = float(self._rng.normal(0.0, self._scatter_mm)) if self._scatter_mm else 0.0
        self.scale_mm = target_mm + scatter
        self.true_mm = self._scale.position_reading(self.scale_mm)

    def reading_mm(self) -> float:
        q = self.resolution_mm
        return round(self.scale_mm / q) * q


class VirtualAxes:
    """Implements rotcal.machine.LinearAxes."""

    def __init__(self, cmm: CmmSpec, errors: ErrorSpec, seeds: Seeds, clock: Clock) -> None:
        ranges = (cmm.x_range, cmm.y_range, cmm.z_range)
        self._axes = {
            n: _Axis(n, AxisLimits(*r), h, cmm.resolution, errors, seeds)
            for n, r, h in zip(AXIS_NAMES, ranges, cmm.home, strict=True)
        }
        self._home = dict(zip(AXIS_NAMES, cmm.home, strict=True))
        self._profile = Profile(cmm.speed_mm_s, cmm.accel_mm_s2, cmm.settle_s)
        self._clock = clock

    @property
    def names(self) -> tuple[str, ...]:
        return AXIS_NAMES

    def _axis(self, name: str) -> _Axis:
        try:
            return self._axes[name]
        except KeyError:
            raise MachineError(f"CMM axis {name}", "no such axis",
                               hint=f"the axes are {', '.join(AXIS_NAMES)}") from None

    def limits(self, axis: str) -> AxisLimits:
        return self._axis(axis).limits

    def motion_time_s(self, targets: Mapping[str, float]) -> float:
        """How long a move to `targets` would take from here, settle included."""
        return max((self._profile.move_s(t - self._axis(n).scale_mm)
                    for n, t in targets.items()), default=0.0)

    def move_to(self, targets: Mapping[str, float]) -> None:
        for name, target in targets.items():
            axis = self._axis(name)
            if axis.locked:
                raise MachineError(f"CMM axis {name}", "is locked and cannot move",
                                   hint=f"unlock {name} first")
            if not (math.isfinite(target) and axis.limits.contains(target)):
                raise MachineError(
                    f"CMM axis {name}", f"target {target} mm is outside the travel "
                    f"{axis.limits.lower_mm} .. {axis.limits.upper_mm} mm",
                    hint="check the program's positions")
        self._clock.advance(self.motion_time_s(targets))
        for name, target in targets.items():
            self._axes[name].move(target)

    def read(self, axis: str) -> float:
        return self._axis(axis).reading_mm()

    def lock(self, axis: str) -> None:
        self._axis(axis).locked = True

    def unlock(self, axis: str) -> None:
        self._axis(axis).locked = False

    def is_locked(self, axis: str) -> bool:
        return self._axis(axis).locked

    def home(self) -> None:
        self.move_to(self._home)

    def _scales(self) -> dict[str, ScaleError]:
        """Each axis's scale error (for reveal_truth; never shown to programs)."""
        return {n: a._scale for n, a in self._axes.items()}

    def _true_position_mm(self) -> np.typing.NDArray[np.float64]:
        """Where the focal point truly is (the camera reads it; never shown to programs)."""
        return np.array([self._axes[n].true_mm for n in AXIS_NAMES])
