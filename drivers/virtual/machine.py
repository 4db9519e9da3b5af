"""`VirtualMachine`: the paper's four-axis vision CMM, simulated, behind the Machine protocol.

The world (true axis, artifacts) and the true states of axes, table and optics are private.
Programs see what the real machine would show: scale readings, encoder readings, images,
the nominal pixel size and the configuration (`describe`). Tests that check the geometry
reach the truth on purpose through `reveal_truth`, never by accident.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from rotcal.drivers.virtual.axes import ScaleError, VirtualAxes
from rotcal.drivers.virtual.bodies import Lighting, Material
from rotcal.drivers.virtual.camera import Optics, VirtualCamera
from rotcal.drivers.virtual.holes import Bore
from rotcal.drivers.virtual.scene import Scene
from rotcal.drivers.virtual.table import VirtualTable
from rotcal.drivers.virtual.texture import tile
from rotcal.drivers.virtual.timing import Clock
from rotcal.drivers.virtual.world import TableBody, TrueAxis, World, WorldArtifact
from rotcal.machine import AXIS_NAMES


def build_world(scene: Scene, pixel_mm: float) -> World:
    """The scene's truth as a World, textures prepared for pixels of `pixel_mm`."""
    s = scene.spec
    light = s.light
    lighting = Lighting(light.coaxial, light.diffuse, light.backlight, light.coaxial_exponent)
    artifacts = tuple(
        WorldArtifact(o, Material(o.albedo, o.texture_rms,
                                  tile(pixel_mm) if o.texture_rms > 0 else None))
        for o in scene.objects)
    return World(
        axis=TrueAxis(np.array(s.axis.origin), np.array(s.axis.direction)),
        table=TableBody(s.table.radius, s.table.thickness, s.table.albedo),
        artifacts=artifacts, lighting=lighting, machine_seed=scene.seeds.machine)


MIN_SENSOR_PX = 16  # the smallest decimated sensor side


def decimation_problem(scene: Scene, decimation: int) -> str | None:
    """Why `decimation` cannot serve the scene's camera, or None if it can."""
    camera = scene.spec.camera
    largest = min(camera.width_px, camera.height_px) // MIN_SENSOR_PX
    if 1 <= decimation <= largest:
        return None
    return (f"decimation {decimation} leaves no usable sensor of the scene's "
            f"{camera.width_px} x {camera.height_px} px: it must be from 1 to {largest}")


class VirtualMachine:
    """Implements rotcal.machine.Machine. `decimation` d > 1: a d× smaller sensor, same field."""

    def __init__(self, scene: Scene, decimation: int = 1) -> None:
        problem = decimation_problem(scene, decimation)
        if problem is not None:
            raise ValueError(problem)
        s = scene.spec
        self._scene = scene
        self._decimation = decimation
        self._clock = Clock()
        seeds = scene.seeds
        self._optics = Optics.build(s.camera, s.errors, decimation, seeds)
        self._world = build_world(scene, self._optics.nominal_pixel_mm)
        self._axes = VirtualAxes(s.cmm, s.errors, seeds, self._clock)
        self._table = VirtualTable(s.table, s.errors, seeds, self._clock)
        self._camera = VirtualCamera(s.camera, self._optics, s.errors, self._world,
                                     self._world.lighting, self._axes, self._table,
                                     self._clock, seeds)

    @property
    def axes(self) -> VirtualAxes:
        return self._axes

    @property
    def table(self) -> VirtualTable:
        return self._table

    @property
    def camera(self) -> VirtualCamera:
        return self._camera

    def stop(self) -> None:
        """Moves finish at once in simulation, so there is nothing in flight to stop."""

    def clock_s(self) -> float:
        return self._clock.now_s()

    def take_notices(self) -> list[str]:
        """A simulated machine gives no warnings."""
        return []

    def describe(self) -> dict[str, Any]:
        """Configuration only: sensor, nominal k, limits, speeds (no truth)."""
        s = self._scene.spec
        lim = {n: [self._axes.limits(n).lower_mm, self._axes.limits(n).upper_mm]
               for n in AXIS_NAMES}
        return {
            "kind": "virtual",
            "decimation": self._decimation,
            "camera": {"shape_px": list(self._camera.shape),
                       "pixel_size_mm": self._camera.pixel_size_mm,
                       "bit_depth": s.camera.bit_depth,
                       "exposure_s": s.camera.exposure_s, "transfer_s": s.camera.transfer_s,
                       "row_time_s": s.camera.row_time_s, "blank_rows": s.camera.blank_rows},
            "cmm": {"limits_mm": lim, "resolution_mm": s.cmm.resolution,
                    "speed_mm_s": s.cmm.speed_mm_s, "accel_mm_s2": s.cmm.accel_mm_s2,
                    "settle_s": s.cmm.settle_s},
            "table": {"encoder_bits": s.table.encoder_bits, "speed_deg_s": s.table.speed_deg_s,
                      "accel_deg_s2": s.table.accel_deg_s2, "settle_s": s.table.settle_s},
        }


@dataclass(frozen=True)
class Truth:
    """What only a test may know: the world and where everything truly stands."""

    world: World
    focal_point_mm: npt.NDArray[np.float64]
    table_deg: float
    pixel_mm: float
    roll_rad: float
    scales: Mapping[str, ScaleError]

    def scale_reading_mm(self, point_mm: Sequence[float] | npt.NDArray[np.float64]
                         ) -> tuple[float, float, float]:
        """What the CMM's scales read with the focal point truly at `point_mm`: the
        machine frame every calibration is made in (each axis's own scale error added)."""
        x, y, z = (float(v) + self.scales[n].at(float(v))
                   for n, v in zip(AXIS_NAMES, point_mm, strict=True))
        return x, y, z

    def holes(self) -> list[Bore]:
        """Every drilled hole as it truly stands now: entry (the rim's centre) and drill
        direction in the machine frame at the table's true angle (mm)."""
        return self.world.holes(self.table_deg)

    def holes_in_table_frame(self) -> list[Bore]:
        """Every drilled hole in the true table frame (docs/virtual-machine.md: origin O_R,
        z along the true axis), where a measurement's part-frame results belong."""
        return self.world.holes(None)


def reveal_truth(vm: VirtualMachine) -> Truth:
    """The hidden state, for tests and benchmarks that check geometry — never for programs."""
    return Truth(vm._world, vm._axes._true_position_mm(), vm._table._true_angle_deg(),
                 vm._optics.true_pixel_mm, vm._optics.roll_rad, vm._axes._scales())
