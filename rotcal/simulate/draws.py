"""One trial's scene: the scene's `[simulate]` table applied with the trial's own draws.

Trial `seed` runs with `seed` as the scene's run seed (the run's noise and scatter); every
other draw comes from a random stream of its own seeded with it, so a trial is the same
trial whenever and wherever it runs. Each source is drawn whether or not it varies (a zero
width draws zero), so that turning one source on leaves the other sources' draws as they
were. What was drawn is kept as `sources`, each named with its unit's suffix, for the
regression of each value on them (`stats.sensitivities`).
"""

from __future__ import annotations

import json
import math
import re
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from rotcal.drivers.virtual.scene import ObjectDrawSpec, Scene

STREAM = 155304  # the draws' stream, apart from the virtual machine's own (ISO/TS 15530-4)
MACHINE_SEEDS = 2**63


@dataclass(frozen=True)
class DrawnScene:
    """A trial's scene file, and each source's drawn departure from the stated scene."""

    text: str
    sources: dict[str, float]


def draw_scene(scene: Scene, seed: int) -> DrawnScene:
    """The scene of trial `seed`: `[simulate]` applied, the table itself left out."""
    draws = scene.spec.simulate
    rng = np.random.default_rng([STREAM, seed])
    raw: dict[str, Any] = tomllib.loads(scene.text)
    raw.pop("simulate", None)
    sources: dict[str, float] = {}
    machine_seed = int(rng.integers(0, MACHINE_SEEDS))
    raw["seed"] = seed
    raw["machine_seed"] = machine_seed if draws.machine else scene.seeds.machine
    axis = dict(raw.get("axis", {}))
    origin = []
    for name, at, half in zip("xyz", scene.spec.axis.origin, draws.axis_origin_mm,
                              strict=True):
        delta = float(rng.uniform(-half, half))
        origin.append(at + delta)
        if half > 0:
            sources[f"axis.origin.{name}_mm"] = delta
    axis["origin"] = origin
    tilt_rad = math.radians(float(rng.uniform(0.0, draws.axis_tilt_deg)))
    azimuth_rad = float(rng.uniform(0.0, 2.0 * math.pi))
    if draws.axis_tilt_deg > 0:
        axis["direction"] = [math.sin(tilt_rad) * math.cos(azimuth_rad),
                             math.sin(tilt_rad) * math.sin(azimuth_rad), math.cos(tilt_rad)]
        sources["axis.tilt_x_deg"] = math.degrees(tilt_rad) * math.cos(azimuth_rad)
        sources["axis.tilt_y_deg"] = math.degrees(tilt_rad) * math.sin(azimuth_rad)
    raw["axis"] = axis
    objects = [dict(entry) for entry in raw.get("objects", [])]
    for entry, stated in zip(objects, scene.objects, strict=True):
        spec = draws.objects.get(stated.name, ObjectDrawSpec())
        entry.update(_drawn_object(stated, spec, rng, sources))
    if objects:
        raw["objects"] = objects
    return DrawnScene(toml_text(raw), sources)


def _drawn_object(stated: Any, spec: ObjectDrawSpec, rng: np.random.Generator,
                  sources: dict[str, float]) -> dict[str, Any]:
    """An artifact's drawn placement and dimensions, as scene keys; its sources noted."""
    key = f"objects.{stated.name}"
    position = []
    for name, at, half in zip("xy", stated.position, spec.position_mm, strict=True):
        delta = float(rng.uniform(-half, half))
        position.append(at + delta)
        if half > 0:
            sources[f"{key}.position.{name}_mm"] = delta
    yaw_delta = float(rng.uniform(-spec.yaw_deg, spec.yaw_deg))
    if spec.yaw_deg > 0:
        sources[f"{key}.yaw_deg"] = yaw_delta
    drawn: dict[str, Any] = {"position": position, "yaw_deg": stated.yaw_deg + yaw_delta}
    size = tuple(getattr(stated, "size", ()))
    sigmas = spec.size_u_mm or (0.0,) * len(size)
    if size:
        deltas = [float(rng.normal(0.0, sigma)) for sigma in sigmas]
        drawn["size"] = [s + d for s, d in zip(size, deltas, strict=True)]
        for i, (sigma, delta) in enumerate(zip(sigmas, deltas, strict=True)):
            if sigma > 0:
                sources[f"{key}.size.{i}_mm"] = delta
    return drawn


_BARE_KEY = re.compile(r"[A-Za-z0-9_-]+")


def toml_text(table: Mapping[str, Any]) -> str:
    """`table` as TOML: one `key = value` line per top-level key, tables inline."""
    return "".join(f"{_key(k)} = {_value(v)}\n" for k, v in table.items())


def _key(key: str) -> str:
    return key if _BARE_KEY.fullmatch(key) else _string(key)


def _string(text: str) -> str:
    """A TOML basic string: JSON's, which escapes the control characters but DEL."""
    return json.dumps(text, ensure_ascii=False).replace("\x7f", "\\u007f")


def _value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise ValueError(f"{value!r} has no place in a scene")
        return repr(value)
    if isinstance(value, str):
        return _string(value)
    if isinstance(value, list | tuple):
        return "[" + ", ".join(_value(v) for v in value) + "]"
    if isinstance(value, Mapping):
        return "{" + ", ".join(f"{_key(k)} = {_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(f"no TOML form for {type(value).__name__}")
