"""Multi-angle axis calibration and pixel-size calibration over drawn virtual scenes.

Each scene draws a seed (hence the machine's errors: scales, repeatability, true pixel size,
camera roll), a true axis origin within ±2 mm of the programs' `guess` (issue 5's range, as
the tests draw it) and a tilt up to 0.05°, and runs the programs unchanged at full resolution
with 8 table angles, comparing their saved calibrations with `reveal_truth`. The origin is
compared twice: with the true origin, and with what the CMM's scales read there (the machine
frame the calibration is made in; the difference is the scales' own error). Two worker
processes; about 30 minutes.
"""

from __future__ import annotations

import json
import math
import tempfile
from dataclasses import dataclass
from multiprocessing import Pool
from pathlib import Path
from typing import Any

import numpy as np

from bench.common import Row, Section
from rotcal.cli import main
from rotcal.drivers.virtual.machine import VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import load_scene
from tests.programs.scene_draw import (
    BACKLIT,
    GUESS_MM,
    ORIGIN_SPREAD_MM,
    draw_direction,
    pin_toml,
    scene_toml,
)

PROGRAMS = Path(__file__).resolve().parents[1] / "programs"
SCENES = 50
DECIMATION = 1
WORKERS = 2
DRAW_SEED = 20261213
_BLOCK = ('[[objects]]\nkind = "cuboid"\nsize = [20.0, 40.0, 30.0]\nposition = [1.0, 1.5]\n'
          "yaw_deg = 0.005\n")


def _scene(path: Path, rng: np.random.Generator, seed: int, objects: str, light: str) -> Path:
    origin = [c + float(rng.uniform(-ORIGIN_SPREAD_MM, ORIGIN_SPREAD_MM)) for c in GUESS_MM]
    direction = draw_direction(lambda lo, hi: float(rng.uniform(lo, hi)), 0.05)
    path.write_text(scene_toml(seed, origin, direction, light, objects), encoding="utf-8")
    return path


def _run(program: str, scene: Path, out: Path, extra: tuple[str, ...] = ()) -> dict[str, Any]:
    code = main(["run", str(PROGRAMS / f"{program}.mprog"), "--scene", str(scene),
                 "--decimation", str(DECIMATION), "--out", str(out), "--quiet",
                 "--store", str(out.parent / "cal.sqlite"), *extra])
    result: dict[str, Any] = json.loads((out / "result.json").read_text("utf-8"))
    result["exit_code"] = code
    return result


def _captures(result: dict[str, Any], out: Path) -> int:
    return sum(1 for line in (out / "journal.jsonl").read_text("utf-8").splitlines()
               if json.loads(line)["event"] == "capture")


def _rms(values: list[float]) -> float:
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else math.nan


@dataclass(frozen=True)
class SceneResult:
    failures: list[str]
    origin_err_um: list[float] | None = None        # against the true origin
    origin_scale_err_um: list[float] | None = None  # against the scales' reading of it
    tilt_err_arcsec: tuple[float, float, float] | None = None  # total, X part, Y part
    multi_time_s: float | None = None
    multi_captures: int | None = None
    k_err_pct: float | None = None
    roll_err_arcsec: float | None = None
    pixel_time_s: float | None = None
    pixel_captures: int | None = None


def _one(index: int) -> SceneResult:
    rng = np.random.default_rng([DRAW_SEED, index])
    seed = int(rng.integers(1, 2**31))
    failures: list[str] = []
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        scene = _scene(tmp / "pin.toml", rng, seed, pin_toml(), BACKLIT)
        out = tmp / "multi"
        multi = _run("calibrate_axis_multiangle", scene, out)
        truth = reveal_truth(VirtualMachine(load_scene(scene), decimation=DECIMATION))
        fields: dict[str, Any] = {}
        if multi["exit_code"] != 0:
            failures.append(f"scene {index} multi-angle: exit {multi['exit_code']}: "
                            f"{multi.get('error')}")
        else:
            cal = multi["calibration"]
            origin = np.array(cal["origin_mm"])
            true_origin = truth.world.axis.origin_mm
            fields["origin_err_um"] = list((origin - true_origin) * 1e3)
            fields["origin_scale_err_um"] = list(
                (origin - np.array(truth.scale_reading_mm(true_origin))) * 1e3)
            d, t = np.array(cal["direction"]), truth.world.axis.direction
            fields["tilt_err_arcsec"] = (
                math.degrees(math.acos(min(1.0, float(d @ t)))) * 3600,
                math.degrees(float(d[0] - t[0])) * 3600, math.degrees(float(d[1] - t[1])) * 3600)
            fields["multi_time_s"] = multi["provenance"]["machine_time_s"]
            fields["multi_captures"] = _captures(multi, out)
        scene = _scene(tmp / "block.toml", rng, seed, _BLOCK, "")
        out = tmp / "pixel"
        pixel = _run("calibrate_pixel_size", scene, out)
        truth = reveal_truth(VirtualMachine(load_scene(scene), decimation=DECIMATION))
        if pixel["exit_code"] != 0:
            failures.append(f"scene {index} pixel size: exit {pixel['exit_code']}: "
                            f"{pixel.get('error')}")
        else:
            cal = pixel["calibration"]
            fields["k_err_pct"] = (cal["pixel_size"]["value"] / truth.pixel_mm - 1) * 100
            fields["roll_err_arcsec"] = (cal["roll_deg"]["value"]
                                         - math.degrees(truth.roll_rad)) * 3600
            fields["pixel_time_s"] = pixel["provenance"]["machine_time_s"]
            fields["pixel_captures"] = _captures(pixel, out)
    return SceneResult(failures, **fields)


def _max_abs(values: list[float]) -> float:
    return max((abs(v) for v in values), default=math.nan)


def run() -> list[Section]:
    with Pool(WORKERS) as pool:
        results = pool.map(_one, range(SCENES), chunksize=1)
    calibrated = [r for r in results if r.origin_err_um is not None]
    pixels = [r for r in results if r.k_err_pct is not None]
    rows = []
    for label, attr in (("", "origin_err_um"), (" (against the scales' reading)",
                                                  "origin_scale_err_um")):
        per_axis = [[getattr(r, attr)[i] for r in calibrated] for i in range(3)]
        for name, errs in zip(("X0", "Y0", "Z0"), per_axis, strict=True):
            rms = _rms(errs)
            rows.append(Row(f"multi-angle origin error {name} RMS{label}", rms, "µm",
                            target="under 1 µm RMS" if not label else "",
                            met=(rms < 1) if not label else None))
            rows.append(Row(f"multi-angle origin error {name} max{label}", _max_abs(errs),
                            "µm"))
    tilt = [r.tilt_err_arcsec for r in calibrated if r.tilt_err_arcsec is not None]
    k_err = [r.k_err_pct for r in pixels if r.k_err_pct is not None]
    multi_times = [r.multi_time_s for r in calibrated if r.multi_time_s is not None]
    rows += [
        Row("multi-angle tilt error RMS", _rms([t[0] for t in tilt]), "arcsec",
            target="under 10″ RMS", met=_rms([t[0] for t in tilt]) < 10),
        Row("multi-angle tilt error, max", _max_abs([t[0] for t in tilt]), "arcsec"),
        Row("multi-angle tilt error, X component only, RMS", _rms([t[1] for t in tilt]),
            "arcsec"),
        Row("multi-angle tilt error, Y component only, RMS", _rms([t[2] for t in tilt]),
            "arcsec"),
        Row("pixel size error RMS", _rms(k_err), "%"),
        Row("pixel size error max", _max_abs(k_err), "%", target="within 0.01 %",
            met=_max_abs(k_err) < 0.01),
        Row("camera roll error RMS", _rms([r.roll_err_arcsec for r in pixels
                                           if r.roll_err_arcsec is not None]), "arcsec"),
        Row("machine time per multi-angle calibration, mean", float(np.mean(multi_times)), "s",
            target="under 60 s", met=float(np.mean(multi_times)) < 60),
        Row("machine time per multi-angle calibration, max", max(multi_times), "s"),
        Row("captures per multi-angle calibration", float(np.mean(
            [r.multi_captures for r in calibrated])), "1"),
        Row("machine time per pixel-size calibration", float(np.mean(
            [r.pixel_time_s for r in pixels])), "s"),
        Row("captures per pixel-size calibration", float(np.mean(
            [r.pixel_captures for r in pixels])), "1"),
        Row("runs that failed", float(sum(len(r.failures) for r in results)), "1"),
    ]
    notes = [
        f"origin within ±{ORIGIN_SPREAD_MM:g} mm of guess, tilt up to 0.05°, seeds drawn; "
        "the programs unchanged",
        "X0 and the tilt's X component come from focus on the pin's curved front "
        "(corrected for the focus band's mean depth h²/6r, lib/pins.mprog)",
        "against the scales' reading: the calibration's origin less what the CMM's scales "
        "read with the focal point at the true origin (the scales' own error taken out)",
    ] + [f for r in results for f in r.failures]
    return [Section(f"Multi-angle axis and pixel-size calibration ({SCENES} drawn scenes, "
                    "full resolution, 8 angles)", rows, notes=notes)]
