"""Pixel-size and camera-roll calibration (calibrate_pixel_size.mprog) over drawn scenes.

Each scene draws a seed (hence the machine: its scales' linear and periodic errors, its true
pixel size within ±0.1 % of the nominal, its roll within ±0.02°) and a true axis
(bench/drawn_runs.py); the block stands where the program's default scene has it. The
program runs unchanged at full resolution; its saved k and roll are compared with
`reveal_truth`. Two worker processes; about an hour on two cores (65 min on 2026-12-17).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.common import Row, Section, max_abs, rms
from bench.drawn_runs import AXIS_NOTE, SCENES, captures, on_drawn_scene, over_scenes, truth_of

_BLOCK = ('[[objects]]\nkind = "cuboid"\nsize = [20.0, 40.0, 30.0]\nposition = [1.0, 1.5]\n'
          "yaw_deg = 0.005\n")


@dataclass(frozen=True)
class SceneResult:
    failure: str = ""
    k_err_ppm: float | None = None
    stretch_err_ppm: list[float] | None = None  # each stretch's k against the truth
    roll_err_arcsec: float | None = None
    time_s: float | None = None
    captures: int | None = None


def _examine(scene: Path, out: Path, pixel: dict[str, Any]) -> SceneResult:
    truth = truth_of(scene)
    cal = pixel["calibration"]
    return SceneResult(
        k_err_ppm=(cal["pixel_size"]["value"] / truth.pixel_mm - 1) * 1e6,
        stretch_err_ppm=[(k / truth.pixel_mm - 1) * 1e6 for k in pixel["values"]["ks"]["value"]],
        roll_err_arcsec=(cal["roll_deg"]["value"] - math.degrees(truth.roll_rad)) * 3600,
        time_s=pixel["provenance"]["machine_time_s"], captures=captures(out))


def _one(index: int) -> SceneResult:
    return on_drawn_scene(index, "calibrate_pixel_size", _BLOCK, "", _examine, SceneResult)


def run() -> list[Section]:
    results = over_scenes(_one)
    done = [r for r in results if r.k_err_ppm is not None]
    k_err_pct = [r.k_err_ppm / 1e4 for r in done if r.k_err_ppm is not None]
    stretches = [e for r in done for e in (r.stretch_err_ppm or [])]
    worst = max_abs(k_err_pct)
    times = [r.time_s for r in done if r.time_s is not None]
    slowest = max(times, default=math.nan)
    rows = [
        Row("pixel size error RMS", rms(k_err_pct), "%"),
        Row("pixel size error max", worst, "%", target="within 0.01 %", met=worst < 0.01),
        Row("scenes with k within 0.01 %", float(sum(1 for e in k_err_pct if abs(e) < 0.01)),
            "scenes", target=f"all {SCENES}", met=all(abs(e) < 0.01 for e in k_err_pct)
            and len(k_err_pct) == SCENES),
        Row("one stretch's k error RMS (of 5 per scene)", rms(stretches) / 1e4, "%",
            note="the scale's periodic slope and the 0.5 µm reading steps"),
        Row("camera roll error RMS", rms([r.roll_err_arcsec for r in done
                                          if r.roll_err_arcsec is not None]), "arcsec"),
        Row("machine time per pixel-size calibration, mean", float(np.mean(times)), "s"),
        Row("machine time per pixel-size calibration, max", slowest, "s",
            target="under 60 s", met=slowest < 60),
        Row("captures per pixel-size calibration", float(np.mean(
            [r.captures for r in done])), "1"),
        Row("runs that failed", float(sum(1 for r in results if r.failure)), "1"),
    ]
    notes = [AXIS_NOTE, "the block 20 × 40 × 30 mm at (1.0, 1.5) mm from the axis, yaw 0.005°"]
    notes += [r.failure for r in results if r.failure]
    return [Section(f"Pixel size and camera roll ({SCENES} drawn scenes, full resolution)",
                    rows, notes=notes)]
