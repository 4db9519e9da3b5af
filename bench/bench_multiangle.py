"""Multi-angle axis calibration and pixel-size calibration over drawn virtual scenes.

Each scene draws a seed (hence the machine's errors: scales, repeatability, true pixel size,
camera roll), a true axis origin within ±1 mm of the paper's (the programs' `guess` is the
paper's value) and a tilt up to 0.05°, and runs the programs unchanged on a 4× decimated
sensor, comparing their saved calibrations with `reveal_truth`.
"""

from __future__ import annotations

import json
import math
import tempfile
from pathlib import Path
from typing import Any

import numpy as np

from bench.common import Row, Section
from rotcal.cli import main
from rotcal.drivers.virtual.machine import VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import load_scene

PROGRAMS = Path(__file__).resolve().parents[1] / "programs"
SCENES = 10
DECIMATION = 4
_NOMINAL = (204.8328, 278.4686, -10.2804)
_SETS = ["--set", "k=4.6um/px"]
_SENSOR = ["--set", "width=512px", "--set", "height=384px", "--set", "angles=8"]


def _scene(path: Path, rng: np.random.Generator, seed: int, objects: str, light: str) -> Path:
    origin = [c + float(rng.uniform(-1.0, 1.0)) for c in _NOMINAL]
    tilt = math.radians(float(rng.uniform(0.0, 0.05)))
    azimuth = float(rng.uniform(0.0, 2 * math.pi))
    direction = [math.sin(tilt) * math.cos(azimuth), math.sin(tilt) * math.sin(azimuth),
                 math.cos(tilt)]
    path.write_text(f"seed = {seed}\n[axis]\norigin = {origin}\ndirection = {direction}\n"
                    f"{light}\n{objects}\n", encoding="utf-8")
    return path


def _run(program: str, scene: Path, out: Path, extra: list[str]) -> dict[str, Any]:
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


def run() -> list[Section]:
    rng = np.random.default_rng(20261213)
    origin_err: list[list[float]] = []
    tilt_err: list[float] = []
    tilt_x_err: list[float] = []
    tilt_y_err: list[float] = []
    k_err: list[float] = []
    roll_err: list[float] = []
    times: dict[str, list[float]] = {"multi": [], "pixel": []}
    captures: dict[str, list[int]] = {"multi": [], "pixel": []}
    failures = 0
    pin = ('[[objects]]\nkind = "cylinder"\nname = "pin"\nsize = [1.5, 25.0]\n'
           "position = [11.0, 6.0]\n")
    backlit = "[light]\ncoaxial = 0.3\ndiffuse = 0.05\nbacklight = 0.8"
    block = ('[[objects]]\nkind = "cuboid"\nsize = [20.0, 40.0, 30.0]\nposition = [1.0, 1.5]\n'
             "yaw_deg = 0.005\n")
    with tempfile.TemporaryDirectory() as folder:
        tmp = Path(folder)
        for i in range(SCENES):
            seed = int(rng.integers(1, 2**31))
            scene = _scene(tmp / f"pin{i}.toml", rng, seed, pin, backlit)
            out = tmp / f"multi{i}"
            result = _run("calibrate_axis_multiangle", scene, out, _SETS + _SENSOR)
            truth = reveal_truth(VirtualMachine(load_scene(scene), decimation=DECIMATION))
            if result["exit_code"] != 0:
                failures += 1
            else:
                cal = result["calibration"]
                origin_err.append(list((np.array(cal["origin_mm"])
                                        - truth.world.axis.origin_mm) * 1e3))
                d, t = np.array(cal["direction"]), truth.world.axis.direction
                tilt_err.append(math.degrees(math.acos(min(1.0, float(d @ t)))) * 3600)
                tilt_x_err.append(math.degrees(float(d[0] - t[0])) * 3600)
                tilt_y_err.append(math.degrees(float(d[1] - t[1])) * 3600)
                times["multi"].append(result["provenance"]["machine_time_s"])
                captures["multi"].append(_captures(result, out))
            scene = _scene(tmp / f"block{i}.toml", rng, seed, block, "")
            out = tmp / f"pixel{i}"
            result = _run("calibrate_pixel_size", scene, out, _SETS)
            truth = reveal_truth(VirtualMachine(load_scene(scene), decimation=DECIMATION))
            if result["exit_code"] != 0:
                failures += 1
                continue
            cal = result["calibration"]
            k_err.append((cal["pixel_size"]["value"] / truth.pixel_mm - 1) * 100)
            roll_err.append((cal["roll_deg"]["value"] - math.degrees(truth.roll_rad)) * 3600)
            times["pixel"].append(result["provenance"]["machine_time_s"])
            captures["pixel"].append(_captures(result, out))
    axes: list[list[float]] = ([list(c) for c in zip(*origin_err, strict=True)]
                               if origin_err else [[], [], []])
    rows = [Row(f"multi-angle origin error {name} RMS", _rms(e), "µm",
                target="under 1 µm RMS", met=_rms(e) < 1) for name, e in
            zip(("X0", "Y0", "Z0"), axes, strict=True)]
    rows += [Row(f"multi-angle origin error {name} max", max(abs(v) for v in e), "µm")
             for name, e in zip(("X0", "Y0", "Z0"), axes, strict=True) if e]
    rows += [
        Row("multi-angle tilt error RMS", _rms(tilt_err), "arcsec", target="under 10″ RMS",
            met=_rms(tilt_err) < 10),
        Row("multi-angle tilt error, X component only, RMS", _rms(tilt_x_err), "arcsec"),
        Row("multi-angle tilt error, Y component only, RMS", _rms(tilt_y_err), "arcsec"),
        Row("pixel size error RMS", _rms(k_err), "%", target="within 0.01 %",
            met=max((abs(v) for v in k_err), default=1) < 0.01),
        Row("pixel size error max", max((abs(v) for v in k_err), default=math.nan), "%"),
        Row("camera roll error RMS", _rms(roll_err), "arcsec"),
        Row("machine time per multi-angle calibration", float(np.mean(times["multi"])), "s",
            target="under 60 s", met=float(np.mean(times["multi"])) < 60),
        Row("captures per multi-angle calibration", float(np.mean(captures["multi"])), "1"),
        Row("machine time per pixel-size calibration", float(np.mean(times["pixel"])), "s"),
        Row("captures per pixel-size calibration", float(np.mean(captures["pixel"])), "1"),
        Row("runs that failed", float(failures), "1"),
    ]
    return [Section(f"Multi-angle axis and pixel-size calibration ({SCENES} drawn scenes, "
                    f"{DECIMATION}× decimated, 8 angles)", rows, notes=[
        "origin within ±1 mm of guess, tilt up to 0.05°, seeds drawn; the programs unchanged",
        "X0 and the tilt's X component come from focus on the pin's curved front "
        "(corrected for the focus band's mean depth h²/6r, lib/pins.mprog)",
    ])]
