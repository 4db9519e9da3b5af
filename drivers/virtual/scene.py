"""Scene files (TOML): the virtual machine's hidden truth, its hardware and its errors.

`load_scene(path)` reads and checks a file; every problem is a `SceneError` naming the file
and the key (`FILE: key 'axis.direction': ...`). A key left out takes the default shown in
`EXAMPLE_SCENE`, which is itself a valid scene (the one `rotcal sim scene --example` prints).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, NoReturn

import numpy as np
from pydantic import Field, ValidationError, field_validator

from rotcal.drivers.toml_input import first_error, load_toml
from rotcal.drivers.virtual import polygons as pg
from rotcal.drivers.virtual.artifacts import ARTIFACT_KINDS, ArtifactSpec, Cuboid, Spec
from rotcal.drivers.virtual.optics import na_from_depth_of_field
from rotcal.drivers.virtual.rng import Seeds

PAPER_ORIGIN_MM = (204.8328, 278.4686, -10.2804)
MAX_TILT_DEG = 1.0  # beyond this the table is not "adjusted parallel to Z" (paper, sec. 3)
Fraction = Annotated[float, Field(ge=0.0, le=1.0)]
NonNegative = Annotated[float, Field(ge=0.0)]
Positive = Annotated[float, Field(gt=0.0)]


class SceneError(Exception):
    """A scene file that cannot be used; the message names the file and the key."""


Fail = Callable[[str, str], NoReturn]  # raises SceneError for (key, message)


class AxisSpec(Spec):
    origin: tuple[float, float, float] = PAPER_ORIGIN_MM
    direction: tuple[float, float, float] = (0.0, 0.0, 1.0)

    @field_validator("direction")
    @classmethod
    def _normalise(cls, v: tuple[float, float, float]) -> tuple[float, float, float]:
        n = math.sqrt(sum(c * c for c in v))
        if not math.isfinite(n) or n < 1e-9:
            raise ValueError(f"cannot be normalised (length {n:g})")
        d = tuple(c / n for c in v)
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, d[2]))))
        if tilt > MAX_TILT_DEG:
            raise ValueError(f"tilts {tilt:.3g}° from +Z; at most {MAX_TILT_DEG}° is allowed")
        return (d[0], d[1], d[2])


class TableSpec(Spec):
    radius: Positive = 100.0  # mm
    thickness: Positive = 25.0  # mm, below the table top
    albedo: Annotated[float, Field(gt=0.0, le=1.0)] = 0.25
    encoder_bits: Annotated[int, Field(ge=8, le=32)] = 20
    speed_deg_s: Positive = 90.0
    accel_deg_s2: Positive = 360.0
    settle_s: NonNegative = 0.2
    home_deg: float = 0.0


class CmmSpec(Spec):
    x_range: tuple[float, float] = (0.0, 500.0)  # mm, travel of each axis
    y_range: tuple[float, float] = (0.0, 500.0)
    z_range: tuple[float, float] = (-300.0, 200.0)
    home: tuple[float, float, float] = (0.0, 0.0, 200.0)
    resolution: Positive = 0.0005  # mm, scale reading step
    speed_mm_s: Positive = 50.0
    accel_mm_s2: Positive = 200.0
    settle_s: NonNegative = 0.1

    @field_validator("x_range", "y_range", "z_range")
    @classmethod
    def _ordered(cls, v: tuple[float, float]) -> tuple[float, float]:
        if not v[0] < v[1]:
            raise ValueError(f"lower limit {v[0]} must be below upper limit {v[1]}")
        return v


class CameraSpec(Spec):
    width_px: Annotated[int, Field(ge=16, le=8192)] = 2048
    height_px: Annotated[int, Field(ge=16, le=8192)] = 1536
    pixel_size: Annotated[float, Field(gt=0.0, le=0.1)] = 1.15e-3  # mm/px, nominal k
    bit_depth: Annotated[int, Field(ge=8, le=16)] = 12
    numerical_aperture: Annotated[float, Field(gt=0.0, lt=1.0)] = round(
        na_from_depth_of_field(), 4)
    wavelength: Positive = 0.55e-3  # mm
    max_blur: Positive = 0.06  # mm, σ at which defocus blur is clamped
    exposure_s: Positive = 0.005
    transfer_s: NonNegative = 0.008
    full_well_e: Positive = 10500.0
    read_noise_e: NonNegative = 2.4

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
    scale_ppm: NonNegative = 2.0  # bound of each axis's linear scale error
    scale_periodic_um: NonNegative = 0.4  # amplitude of its periodic part
    repeatability_um: NonNegative = 0.25  # σ of where an axis comes to rest
    table_arcsec: NonNegative = 1.0  # positioning accuracy of the table (bound)
    pixel_size_tolerance: Annotated[float, Field(ge=0.0, le=0.05)] = 0.001  # relative bound
    camera_roll_deg: Annotated[float, Field(ge=0.0, le=5.0)] = 0.02  # bound
    pixel_noise: bool = True  # shot and read noise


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
    return tuple(objects)


def _check_layout(spec: SceneSpec, objects: tuple[ArtifactSpec, ...], fail: Fail) -> None:
    names: dict[str, int] = {}
    feet = [o.footprint_mm() for o in objects]
    for i, o in enumerate(objects):
        if o.name in names:
            fail(f"objects[{i}].name", f"{o.name!r} is already objects[{names[o.name]}]")
        names[o.name] = i
        reach = float(np.hypot(feet[i][:, 0], feet[i][:, 1]).max())
        if reach > spec.table.radius:
            fail(f"objects[{i}].position", f"{o.name!r} reaches {reach:.3f} mm from the axis, "
                 f"past the table's edge (table.radius = {spec.table.radius} mm)")
        for j in range(i):
            overlap = pg.intersect(feet[i], feet[j])
            if not pg.is_empty(overlap) and abs(pg.signed_area(overlap)) > 1e-9:
                fail(f"objects[{i}]", f"{o.name!r} overlaps {objects[j].name!r} "
                     f"(objects[{j}]) on the table")


def parse_scene(text: str, source: str = "<scene>") -> Scene:
    """Check a scene given as TOML text; `source` names it in messages."""

    def fail(key: str, message: str) -> NoReturn:
        raise SceneError(f"{source}: key '{key}': {message}")

    raw = load_toml(text, source, SceneError)
    try:
        spec = SceneSpec.model_validate(raw)
    except ValidationError as exc:
        fail(*first_error(exc))
    objects = _parse_objects(spec.objects, fail)
    _check_layout(spec, objects, fail)
    return Scene(spec=spec, objects=objects, source=source, text=text)


def load_scene(path: str | Path) -> Scene:
    """Read and check a scene file."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneError(f"{p}: cannot read: {exc}") from None
    return parse_scene(text, str(p))
