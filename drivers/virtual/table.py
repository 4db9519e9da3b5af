"""The rotary table: a direct-drive servo with a 20-bit encoder and ~1″ positioning.

The drive servoes on its encoder: a command goes to the nearest encoder count, and the
reading is that count (a multiple of 2^−20 turn). The table truly stands at the count's
angle plus its positioning error: a systematic part, repeated at every visit of an angle
(once- and twice-per-turn terms, as eccentricity and encoder errors are), and a small
random part per move. The sizes split the paper's "positioning accuracy 1″": 0.5″ + 0.2″
systematic and σ = 0.1″ random (docs/virtual-machine.md).
"""

from __future__ import annotations

import math

from rotcal.drivers.virtual.rng import Seeds
from rotcal.drivers.virtual.scene import ErrorSpec, TableSpec
from rotcal.drivers.virtual.timing import Clock, Profile
from rotcal.machine import MachineError

ARCSEC_DEG = 1.0 / 3600.0
_ONCE, _TWICE, _RANDOM = 0.5, 0.2, 0.1  # parts of the positioning bound (sum + 3σ ≈ 1)


class VirtualTable:
    """Implements rotcal.machine.RotaryTable."""

    def __init__(self, spec: TableSpec, errors: ErrorSpec, seeds: Seeds, clock: Clock) -> None:
        self._counts_per_turn: int = 2 ** spec.encoder_bits
        self._home_deg = spec.home_deg
        self._profile = Profile(spec.speed_deg_s, spec.accel_deg_s2, spec.settle_s)
        self._clock = clock
        self._rng = seeds.run_stream("table")
        made = seeds.machine_stream("table")
        bound_deg = errors.table_arcsec * ARCSEC_DEG if errors.enabled else 0.0
        self._once_deg, self._twice_deg = _ONCE * bound_deg, _TWICE * bound_deg
        self._random_deg = _RANDOM * bound_deg
        self._phases = (float(made.uniform(0, 2 * math.pi)),
                        float(made.uniform(0, 2 * math.pi)))
        self._counts = 0
        self._true_deg = 0.0
        self._go(self._home_deg)

    @property
    def step_deg(self) -> float:
        """One encoder count, deg (360 / 2^20 by default)."""
        return 360.0 / self._counts_per_turn

    def _go(self, angle_deg: float) -> None:
        self._counts = round(angle_deg / self.step_deg)
        nominal = self._counts * self.step_deg
        a = math.radians(nominal)
        error = (self._once_deg * math.sin(a + self._phases[0])
                 + self._twice_deg * math.sin(2 * a + self._phases[1]))
        if self._random_deg:
            error += float(self._rng.normal(0.0, self._random_deg))
        self._true_deg = nominal + error

    def motion_time_s(self, target_deg: float) -> float:
        """How long turning from the current angle to `target_deg` takes, settled."""
        target_counts = round(target_deg / self.step_deg)
        return self._profile.move_s((target_counts - self._counts) * self.step_deg)

    def rotate_to(self, angle_deg: float) -> None:
        if not math.isfinite(angle_deg) or abs(angle_deg) > 1e6:
            raise MachineError("rotary table", f"cannot turn to {angle_deg} deg",
                               hint="give a finite angle in degrees")
        if round(angle_deg / self.step_deg) == self._counts:
            return
        self._clock.advance(self.motion_time_s(angle_deg))
        self._go(angle_deg)

    def read_angle(self) -> float:
        return self._counts * self.step_deg

    def home(self) -> None:
        self.rotate_to(self._home_deg)

    def _true_angle_deg(self) -> float:
        """Where the table truly stands (the renderer uses it; never shown to programs)."""
        return self._true_deg
