"""Multi-angle axis calibration (calibrate_axis_multiangle.mprog) over drawn virtual scenes.

Each scene draws a seed (hence the machine's errors: scales, repeatability, true pixel size,
camera roll) and a true axis (bench/drawn_runs.py), and runs the program unchanged at full
resolution with 8 table angles, comparing its saved calibration with `reveal_truth`. The
origin is compared twice: with the true origin, and with what the CMM's scales read there
(the machine frame the calibration is made in; the difference is the scales' own error).
Two worker processes; about 25 minutes.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from bench.common import Row, Section, max_abs, rms
from bench.drawn_runs import AXIS_NOTE, SCENES, captures, on_drawn_scene, over_scenes, truth_of
from tests.programs.scene_draw import BACKLIT, pin_toml


@dataclass(frozen=True)
class SceneResult:
    failure: str = ""
    origin_err_um: list[float] | None = None        # against the true origin
    origin_scale_err_um: list[float] | None = None  # against the scales' reading of it
    tilt_err_arcsec: tuple[float, float, float] | None = None  # total, X part, Y part
    time_s: float | None = None
    captures: int | None = None


def _examine(scene: Path, out: Path, multi: dict[str, Any]) -> SceneResult:
    truth = truth_of(scene)
    cal = multi["calibration"]
    origin = np.array(cal["origin_mm"])
    true_origin = truth.world.axis.origin_mm
    d, t = np.array(cal["direction"]), truth.world.axis.direction
    return SceneResult(
        origin_err_um=list((origin - true_origin) * 1e3),
        origin_scale_err_um=list((origin - np.array(truth.scale_reading_mm(true_origin))) * 1e3),
        tilt_err_arcsec=(math.degrees(math.acos(min(1.0, float(d @ t)))) * 3600,
                         math.degrees(float(d[0] - t[0])) * 3600,
                         math.degrees(float(d[1] - t[1])) * 3600),
        time_s=multi["provenance"]["machine_time_s"], captures=captures(out))


def _one(index: int) -> SceneResult:
    return on_drawn_scene(index, "calibrate_axis_multiangle", pin_toml(), BACKLIT, _examine,
                          SceneResult)


def run() -> list[Section]:
    results = over_scenes(_one)
    calibrated = [r for r in results if r.origin_err_um is not None]
    rows = []
    for label, attr in (("", "origin_err_um"), (" (against the scales' reading)",
                                                  "origin_scale_err_um")):
        per_axis = [[getattr(r, attr)[i] for r in calibrated] for i in range(3)]
        for name, errs in zip(("X0", "Y0", "Z0"), per_axis, strict=True):
            spread = rms(errs)
            rows.append(Row(f"multi-angle origin error {name} RMS{label}", spread, "µm",
                            target="under 1 µm RMS" if not label else "",
                            met=(spread < 1) if not label else None))
            rows.append(Row(f"multi-angle origin error {name} max{label}", max_abs(errs),
                            "µm"))
    tilt = [r.tilt_err_arcsec for r in calibrated if r.tilt_err_arcsec is not None]
    times = [r.time_s for r in calibrated if r.time_s is not None]
    rows += [
        Row("multi-angle tilt error RMS", rms([t[0] for t in tilt]), "arcsec",
            target="under 10″ RMS", met=rms([t[0] for t in tilt]) < 10),
        Row("multi-angle tilt error, max", max_abs([t[0] for t in tilt]), "arcsec"),
        Row("multi-angle tilt error, X component only, RMS", rms([t[1] for t in tilt]),
            "arcsec"),
        Row("multi-angle tilt error, Y component only, RMS", rms([t[2] for t in tilt]),
            "arcsec"),
        Row("machine time per multi-angle calibration, mean", float(np.mean(times)), "s",
            target="under 60 s", met=float(np.mean(times)) < 60),
        Row("machine time per multi-angle calibration, max", max(times), "s"),
        Row("captures per multi-angle calibration", float(np.mean(
            [r.captures for r in calibrated])), "1"),
        Row("runs that failed", float(sum(1 for r in results if r.failure)), "1"),
    ]
    notes = [
        AXIS_NOTE,
        "X0 and the tilt's X component come from focus on the pin's curved front "
        "(corrected for the focus band's mean depth h²/6r, lib/pins.mprog)",
        "against the scales' reading: the calibration's origin less what the CMM's scales "
        "read with the focal point at the true origin (the scales' own error taken out)",
    ] + [r.failure for r in results if r.failure]
    return [Section(f"Multi-angle axis calibration ({SCENES} drawn scenes, full resolution, "
                    "8 angles)", rows, notes=notes)]
