"""Scene files (TOML): the virtual machine's hidden truth, its hardware and its errors.

`load_scene(path)` reads and checks a file; every problem is a `SceneError` naming the file
and the key (`FILE: key 'axis.direction': ...`). A key left out takes the default shown in
`EXAMPLE_SCENE`, which is itself a valid scene (the one `rotcal sim scene --example` prints).
Every number has a range a machine can have (a table of them is in docs/virtual-machine.md):
past it, the simulation's arithmetic would overflow or lose every digit, so it is refused
here with the key's name rather than met as an internal error mid-run. The file itself is
bounded (`SCENE_LIMITS`, `MAX_OBJECTS`) and checked in order, so the first error is found
without building what follows it.
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, NoReturn

import numpy as np
from pydantic import Field, ValidationError, field_validator, model_validator

from rotcal.drivers.toml_input import InputLimits, first_error, load_toml, read_input
from rotcal.drivers.virtual import polygons as pg
from rotcal.drivers.virtual.artifacts import (
    ARTIFACT_KINDS,
    ArtifactSpec,
    Cuboid,
    Spec,
    unit_vector,
)
from rotcal.drivers.virtual.optics import na_from_depth_of_field
from rotcal.drivers.virtual.rng import Seeds
from rotcal.drivers.virtual.timing import IMX252_BLANK_ROWS, IMX252_ROW_TIME_S

PAPER_ORIGIN_MM = (204.8328, 278.4686, -10.2804)
MAX_TILT_DEG = 1.0  # beyond this the table is not "adjusted parallel to Z" (paper, sec. 3)
SCENE_LIMITS = InputLimits("scene")
MAX_OBJECTS = 64  # artifacts on one table
REACH_MM = 10_000.0  # every machine coordinate lies within 10 m of the machine's zero
Fraction = Annotated[float, Field(ge=0.0, le=1.0)]
Coordinate = Annotated[float, Field(ge=-REACH_MM, le=REACH_MM)]  # mm
Seconds = Annotated[float, Field(ge=0.0, le=60.0)]  # a settling or frame time
Micrometres = Annotated[float, Field(ge=0.0, le=1000.0)]  # an error's size, µm


class SceneError(Exception):
    """A scene file that cannot be used; the message names the file and the key."""


Fail = Callable[[str, str], NoReturn]  # raises SceneError for (key, message)


class AxisSpec(Spec):
    origin: tuple[Coordinate, Coordinate, Coordinate] = PAPER_ORIGIN_MM
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)

    @field_validator("direction")
    @classmethod
    def _normalise(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        d = unit_vector(v)
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, d[2]))))
        if tilt > MAX_TILT_DEG:
            raise ValueError(f"tilts {tilt:.3g}° from +Z; at most {MAX_TILT_DEG}° is allowed")
        return (d[0], d[1], d[2])


class TableSpec(Spec):
    radius: Annotated[float, Field(gt=0.0, le=1000.0)] = 100.0  # mm
    thickness: Annotated[float, Field(gt=0.0, le=1000.0)] = 25.0  # mm, below the table top
    albedo: Annotated[float, Field(gt=0.0, le=1.0)] = 0.25
    encoder_bits: Annotated[int, Field(ge=8, le=32)] = 20
    speed_deg_s: Annotated[float, Field(gt=0.0, le=3600.0)] = 90.0
    accel_deg_s2: Annotated[float, Field(gt=0.0, le=36_000.0)] = 360.0
    settle_s: Seconds = 0.2
    home_deg: Annotated[float, Field(ge=-360.0, le=360.0)] = 0.0


class CmmSpec(Spec):
    x_range: tuple[Coordinate, Coordinate] = (0.0, 500.0)  # mm, travel of each axis
    y_range: tuple[Coordinate, Coordinate] = (0.0, 500.0)
    z_range: tuple[Coordinate, Coordinate] = (-300.0, 200.0)
    home: tuple[Coordinate, Coordinate, Coordinate] = (0.0, 0.0, 200.0)
    resolution: Annotated[float, Field(gt=0.0, le=0.01)] = 0.0005  # mm, scale reading step
    speed_mm_s: Annotated[float, Field(gt=0.0, le=10_000.0)] = 50.0
    accel_mm_s2: Annotated[float, Field(gt=0.0, le=100_000.0)] = 200.0
    settle_s: Seconds = 0.1

    @field_validator("x_range", "y_range", "z_range")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not v[0] < v[1]:
            raise ValueError(f"lower limit {v[0]} must be below upper limit {v[1]}")
        return v

    @model_validator(mode="after")
    def _home_in_travel(self) -> CmmSpec:
        ranges = (self.x_range, self.y_range, self.z_range)
        for name, at, (lower, upper) in zip("XYZ", self.home, ranges, strict=True):
            if not lower <= at <= upper:
                raise ValueError(f"home {name} = {at} mm is outside its travel "
                                 f"[{lower}, {upper}] mm")
        return self


class CameraSpec(Spec):
    width_px: Annotated[int, Field(ge=16, le=8192)] = 2048
    height_px: Annotated[int, Field(ge=16, le=8192)] = 1536
    pixel_size: Annotated[float, Field(ge=1e-5, le=0.1)] = 1.15e-3  # mm/px, nominal k
    bit_depth: Annotated[int, Field(ge=8, le=16)] = 12
    numerical_aperture: Annotated[float, Field(ge=1e-3, lt=1.0)] = round(
        na_from_depth_of_field(), 4)
    wavelength: Annotated[float, Field(gt=0.0, le=0.002)] = 0.55e-3  # mm, up to 2 µm
    max_blur: Annotated[float, Field(gt=0.0, le=1.0)] = 0.06  # mm, σ where defocus is clamped
    exposure_s: Annotated[float, Field(gt=0.0, le=10.0)] = 0.005
    transfer_s: Annotated[float, Field(ge=0.0, le=10.0)] = 0.008  # a whole frame over the link
    row_time_s: Annotated[float, Field(gt=0.0, le=0.01)] = IMX252_ROW_TIME_S
    blank_rows: Annotated[int, Field(ge=0, le=10_000)] = IMX252_BLANK_ROWS
    full_well_e: Annotated[float, Field(gt=0.0, le=1e7)] = 10500.0
    read_noise_e: Annotated[float, Field(ge=0.0, le=1e4)] = 2.4

    @field_validator("bit_depth")
    @classmethod
    def _depth(cls, v: int) -> int:
        if v not in (8, 12, 16):
            raise ValueError("must be 8, 12 or 16")
        return v


class LightSpec(Spec):
    coaxial: Fraction = 0.7
    diffuse: Fraction = 0.1
    backlight: Fraction = 0.04
    coaxial_exponent: Annotated[float, Field(ge=0.0, le=1000.0)] = 4.0


class ErrorSpec(Spec):
    enabled: bool = True  # false: an ideal machine (reading resolution stays)
    # bound of each axis's linear scale error
    scale_ppm: Annotated[float, Field(ge=0.0, le=1000.0)] = 2.0
    scale_periodic_um: Micrometres = 0.4  # amplitude of its periodic part
    repeatability_um: Micrometres = 0.25  # σ of where an axis comes to rest
    # positioning accuracy of the table (bound)
    table_arcsec: Annotated[float, Field(ge=0.0, le=3600.0)] = 1.0
    pixel_size_tolerance: Annotated[float, Field(ge=0.0, le=0.05)] = 0.001  # relative bound
    camera_roll_deg: Annotated[float, Field(ge=0.0, le=5.0)] = 0.02  # bound
    pixel_noise: bool = True  # shot and read noise


Spread = Annotated[float, Field(ge=0.0, le=REACH_MM)]  # mm, a draw's half-width or σ


class ObjectDrawSpec(Spec):
    """How one artifact varies between `rotcal simulate`'s trials (docs/simulate.md)."""

    position_mm: tuple[Spread, Spread] = (0.0, 0.0)  # half-width, uniform about the stated
    yaw_deg: Annotated[float, Field(ge=0.0, le=180.0)] = 0.0  # half-width, uniform
    size_u_mm: tuple[Spread, ...] | None = None  # σ of each stated dimension, normal


class SimulateSpec(Spec):
    """`[simulate]`: which sources `rotcal simulate` draws afresh for each trial, and how
    (docs/simulate.md). The run's own noise is always drawn; the rest as stated here. The
    virtual machine itself never reads this table."""

    machine: bool = True  # a new machine_seed each trial: every [errors] source redrawn
    axis_origin_mm: tuple[Spread, Spread, Spread] = (0.0, 0.0, 0.0)  # half-widths, uniform
    axis_tilt_deg: Annotated[float, Field(ge=0.0, le=MAX_TILT_DEG)] = 0.0  # up to, any way
    objects: dict[str, ObjectDrawSpec] = Field(default_factory=dict)  # by the object's name
    # a reported value's name -> the truth it is compared with (rotcal/simulate/truths.py)
    truth: dict[str, str] = Field(default_factory=dict)


Seed = Annotated[int, Field(ge=0, lt=2 ** 63)]


class SceneSpec(Spec):
    seed: Seed = 7  # the run: scatter and noise
    machine_seed: Seed | None = None  # the machine and its artifacts; None: the same as seed
    axis: AxisSpec = AxisSpec()
    table: TableSpec = TableSpec()
    cmm: CmmSpec = CmmSpec()
    camera: CameraSpec = CameraSpec()
    light: LightSpec = LightSpec()
    errors: ErrorSpec = ErrorSpec()
    objects: tuple[dict[str, Any], ...] = ()
    simulate: SimulateSpec = SimulateSpec()


@dataclass(frozen=True)
class Scene:
    """A checked scene: the sections, the artifacts, and where it came from."""

    spec: SceneSpec
    objects: tuple[ArtifactSpec, ...]
    source: str
    text: str

    @property
    def seeds(self) -> Seeds:
        machine = self.spec.seed if self.spec.machine_seed is None else self.spec.machine_seed
        return Seeds(machine=machine, run=self.spec.seed)

    def to_provenance(self) -> dict[str, Any]:
        """The scene as loaded (defaults filled in), for the run record only."""
        data = self.spec.model_dump(mode="json", exclude={"objects"})
        data["objects"] = [o.model_dump(mode="json") for o in self.objects]
        return {"source": self.source,
                "sha256": hashlib.sha256(self.text.encode()).hexdigest(), "scene": data}


def _parse_objects(raw: tuple[dict[str, Any], ...], fail: Fail) -> tuple[ArtifactSpec, ...]:
    objects: list[ArtifactSpec] = []
    for i, entry in enumerate(raw):
        if not isinstance(entry, dict):
            fail(f"objects[{i}]", "must be a table ([[objects]])")
        kind = entry.get("kind", Cuboid.KIND)
        if kind not in ARTIFACT_KINDS:
            fail(f"objects[{i}].kind",
                 f"unknown kind {kind!r}; known: {', '.join(sorted(ARTIFACT_KINDS))}")
        try:
            objects.append(ARTIFACT_KINDS[kind].model_validate(entry))
        except ValidationError as exc:
            fail(*first_error(exc, ("objects", i)))
        problem = objects[-1].hole_problem()
        if problem is not None:
            fail(f"objects[{i}].{problem[0]}", problem[1])
    return tuple(objects)


def _check_layout(spec: SceneSpec, objects: tuple[ArtifactSpec, ...], fail: Fail) -> None:
    names: dict[str, int] = {}
    feet = [o.footprint_mm() for o in objects]
    # each footprint's bounding circle: footprints whose circles are apart cannot overlap,
    # so most pairs skip the polygon intersection (64 pins: 6 s -> well under 1 s)
    centres = [foot.mean(axis=0) for foot in feet]
    radii = [float(np.hypot(*(foot - c).T).max()) for foot, c in zip(feet, centres, strict=True)]
    holes: dict[str, str] = {}
    for i, o in enumerate(objects):
        if o.name in names:
            fail(f"objects[{i}].name", f"{o.name!r} is already objects[{names[o.name]}]")
        names[o.name] = i
        for j, hole in enumerate(o.holes):
            if hole.name in holes:  # a program reports holes by name: one name, one hole
                fail(f"objects[{i}].holes[{j}].name",
                     f"{hole.name!r} is already a hole of {holes[hole.name]!r}")
            holes[hole.name] = o.name
        reach = float(np.hypot(feet[i][:, 0], feet[i][:, 1]).max())
        if reach > spec.table.radius:
            fail(f"objects[{i}].position", f"{o.name!r} reaches {reach:.3f} mm from the axis, "
                 f"past the table's edge (table.radius = {spec.table.radius} mm)")
        for j in range(i):
            if float(np.hypot(*(centres[i] - centres[j]))) > radii[i] + radii[j]:
                continue
            overlap = pg.intersect(feet[i], feet[j])
            if not pg.is_empty(overlap) and abs(pg.signed_area(overlap)) > 1e-9:
                fail(f"objects[{i}]", f"{o.name!r} overlaps {objects[j].name!r} "
                     f"(objects[{j}]) on the table")


def _check_simulate(draws: SimulateSpec, objects: tuple[ArtifactSpec, ...],
                    fail: Fail) -> None:
    """`[simulate.objects.NAME]` names an artifact of the scene, and gives each of its
    dimensions an uncertainty if any."""
    by_name = {o.name: o for o in objects}
    for name, spec in draws.objects.items():
        if name not in by_name:
            known = ", ".join(repr(n) for n in by_name) or "none"
            fail(f"simulate.objects.{name}", f"no object of that name (the scene's: {known})")
        size = getattr(by_name[name], "size", ())
        if spec.size_u_mm is not None and len(spec.size_u_mm) != len(size):
            fail(f"simulate.objects.{name}.size_u_mm",
                 f"has {len(spec.size_u_mm)} values; {name!r} has {len(size)} dimensions")


def parse_scene(text: str, source: str = "<scene>") -> Scene:
    """Check a scene given as TOML text; `source` names it in messages."""

    def fail(key: str, message: str) -> NoReturn:
        raise SceneError(f"{source}: key '{key}': {message}")

    raw = load_toml(text, source, SceneError, SCENE_LIMITS)
    objects = raw.get("objects", ())
    if isinstance(objects, tuple) and len(objects) > MAX_OBJECTS:
        fail("objects", f"{len(objects)} objects; at most {MAX_OBJECTS} may stand on the table")
    try:
        spec = SceneSpec.model_validate(raw)
    except ValidationError as exc:
        fail(*first_error(exc))
    objects = _parse_objects(spec.objects, fail)
    _check_layout(spec, objects, fail)
    _check_simulate(spec.simulate, objects, fail)
    return Scene(spec=spec, objects=objects, source=source, text=text)


def load_scene(path: str | Path) -> Scene:
    """Read and check a scene file."""
    p = Path(path)
    return parse_scene(read_input(p, SCENE_LIMITS, SceneError), str(p))
