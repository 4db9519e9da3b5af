"""Shared by the benchmarks that run a program, unchanged, on drawn virtual scenes.

A scene draws its true axis inside issue 5's ranges (origin within ±2 mm of the programs'
`guess`, as the tests draw it, and a tilt up to 0.05°); each index has its own random stream,
so a scene repeats whatever ran before it.
"""

from __future__ import annotations

import json
import tempfile
from collections.abc import Callable
from multiprocessing import Pool
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from rotcal.cli import main
from rotcal.drivers.virtual.machine import Truth, VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import load_scene
from tests.programs.scene_draw import GUESS_MM, ORIGIN_SPREAD_MM, draw_direction, scene_toml

PROGRAMS = Path(__file__).resolve().parents[1] / "programs"
SCENES = 50
DECIMATION = 1
WORKERS = 2
DRAW_SEED = 20261213
AXIS_NOTE = (f"origin within ±{ORIGIN_SPREAD_MM:g} mm of guess, tilt up to 0.05°, seeds "
             "drawn; the programs unchanged")


R = TypeVar("R")


def over_scenes(one: Callable[[int], R]) -> list[R]:
    """`one(index)` for every scene index, on the worker processes, in index order."""
    with Pool(WORKERS) as pool:
        return pool.map(one, range(SCENES), chunksize=1)


def on_drawn_scene(index: int, program: str, objects: str, light: str,
                   examine: Callable[[Path, Path, dict[str, Any]], R],
                   failed: Callable[[str], R]) -> R:
    """Scene `index` drawn (a seed, a true axis, `objects` under `light`), `program` run
    on it; then `examine(scene, out, record)` while its files exist, or `failed(why)`."""
    rng = np.random.default_rng([DRAW_SEED, index])
    seed = int(rng.integers(1, 2**31))
    with tempfile.TemporaryDirectory() as folder:
        scene = draw_scene(Path(folder) / "scene.toml", rng, seed, objects, light)
        out = Path(folder) / "run"
        record = run_program(program, scene, out)
        if record["exit_code"] != 0:
            return failed(f"scene {index}: exit {record['exit_code']}: {record.get('error')}")
        return examine(scene, out, record)


def draw_scene(path: Path, rng: np.random.Generator, seed: int, objects: str,
               light: str) -> Path:
    """Write a scene with a drawn true axis, `objects` and `light` on it, to `path`."""
    origin = [c + float(rng.uniform(-ORIGIN_SPREAD_MM, ORIGIN_SPREAD_MM)) for c in GUESS_MM]
    direction = draw_direction(lambda lo, hi: float(rng.uniform(lo, hi)), 0.05)
    path.write_text(scene_toml(seed, origin, direction, light, objects), encoding="utf-8")
    return path


def run_program(program: str, scene: Path, out: Path) -> dict[str, Any]:
    """programs/PROGRAM.mprog on `scene`, its store beside `out`: the run record, with
    `exit_code` added."""
    code = main(["run", str(PROGRAMS / f"{program}.mprog"), "--scene", str(scene),
                 "--decimation", str(DECIMATION), "--out", str(out), "--quiet",
                 "--store", str(out.parent / "cal.sqlite")])
    result: dict[str, Any] = json.loads((out / "result.json").read_text("utf-8"))
    result["exit_code"] = code
    return result


def truth_of(scene: Path) -> Truth:
    """The scene's truth, at the decimation the programs ran with."""
    return reveal_truth(VirtualMachine(load_scene(scene), decimation=DECIMATION))


def captures(out: Path) -> int:
    """How many images the run in `out` took (its journal's capture events)."""
    return sum(1 for line in (out / "journal.jsonl").read_text("utf-8").splitlines()
               if json.loads(line)["event"] == "capture")
