"""measure_holes.mprog over drawn scenes, each after calibrate_axis.mprog on its own
machine and axis (issue 19's benchmark: at least 50 scenes, 8 holes each, facing at least 4
table angles).

Each scene (tests/programs/hole_draw.py: a tube or a plate, its holes Ø 0.3–1.5 mm, depth
1–3 diameters, through and blind, leaning up to 30° round the part, along it, or both, each
drilled off its drawing) is calibrated by calibrate_axis.mprog on a block on the same CMM
and axis, then measured by the shipped measure_holes.mprog, copied beside the scene's
drawing. Odd-numbered scenes have a tilted axis (up to 0.05°, as bench/drawn_runs.py draws
it), which calibrate_axis.mprog does not measure (it takes the direction as (0, 0, 1)); the
position target is judged on the untilted ones, and the tilted ones show the error the tilt
causes. Every hole's error is split into the stored axis's part (where a perfect
measurement would land through that calibration: hole_draw.hole_errors) and the
measurement's own.

Failures are counted, never dropped: a scene whose calibration fails counts all its holes as
not measured, an aborted run the holes it did not reach. Per-hole figures go to RAW_FILE.

Full run: `python -m bench.run bench_measure_holes_drawn`: SCENES on a 2× decimated sensor,
calibration and holes (about 1 h on 2 cores; at full resolution, 25–30 s of CPU a hole,
it would take some 3 h, `--decimation 1`). A smoke run, which prints its tables and writes
nothing but the --raw file it is given: `python -m bench.bench_measure_holes_drawn --scenes
2` (5 min 50 s wall, 3 min 31 s CPU on 2 shared cores).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import sys
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from functools import partial
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from bench.common import Row, Section, max_abs, rms
from bench.drawn_runs import DRAW_SEED, WORKERS
from bench.run import to_markdown
from tests.programs.hole_draw import (
    HoleError,
    HoleOptions,
    HoleScene,
    calibrate_scene,
    draw_hole_scene,
    fine_band_max_diameter_mm,
    hole_errors,
    measure_scene,
    measured_holes,
)
from tests.programs.scene_draw import Run

SCENES = 50
DECIMATION = 2  # a 2x decimated sensor (module docstring: full resolution takes hours)
HOLES = 8
MAX_TILT_DEG = 0.05  # the odd scenes' (bench/drawn_runs.py's tilt)
COMPOUND_SHARE = 0.25
RAW_FILE = Path(__file__).resolve().parent / "bench_measure_holes_drawn_raw.json"
POSITION_TARGET_UM, DIAMETER_TARGET_UM, ANGLE_TARGET_DEG = 2.0, 1.0, 0.1  # issue 19
STEEP_DEG, SEEN_DEG = 20.0, 10.0  # axis-angle groups: the lean the table leaves
AXES = "xyz"


@dataclass(frozen=True)
class Missed:
    """A hole the program did not measure, and why (the abort's message)."""

    name: str
    why: str


@dataclass(frozen=True)
class SceneResult:
    index: int
    scene: HoleScene
    errors: tuple[HoleError, ...]  # the holes measured
    missed: tuple[Missed, ...]
    failed_checks: int
    runs: int  # measure_holes runs it took (one more after each abort)
    machine_time_s: float  # the holes runs', together


def _scene(index: int, decimation: int) -> HoleScene:
    rng = np.random.default_rng([DRAW_SEED, index])
    seed, machine_seed = int(rng.integers(1, 2**31)), int(rng.integers(1, 2**31))
    options = HoleOptions(
        holes=HOLES, max_tilt_deg=MAX_TILT_DEG if index % 2 else 0.0,
        max_diameter_mm=min(1.5, math.floor(fine_band_max_diameter_mm(decimation) * 20) / 20),
        compound_share=COMPOUND_SHARE)
    return draw_hole_scene(lambda lo, hi: float(rng.uniform(lo, hi)), seed, machine_seed,
                           options)


def _message(run: Run) -> str:
    error = run.result.get("error") or {}
    return f"exit {run.exit_code}: line {error.get('line')}: {error.get('message')}"


def _one(index: int, decimation: int) -> SceneResult:
    """Calibrate, then measure the holes; after an abort at a hole, that hole is missed and
    the program runs again on the holes after it, so that one hole's failure costs no other."""
    scene = _scene(index, decimation)
    with tempfile.TemporaryDirectory(prefix="bench_holes_") as tmp, \
            contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        work = Path(tmp)
        cal = calibrate_scene(scene, work, decimation)
        if cal.exit_code != 0:
            why = f"calibration: {_message(cal)}"
            return SceneResult(index, scene, (), tuple(Missed(h.name, why) for h in scene.holes),
                               0, 0, 0.0)
        left, errors, missed, checks, runs, time_s = scene.holes, [], [], 0, 0, 0.0
        while left:
            run = measure_scene(scene, work, decimation, left, f"holes{runs}")
            runs += 1
            time_s += run.machine_time_s
            got = measured_holes(run)
            errors += hole_errors(scene, cal, got, decimation)
            checks += len(run.failed_checks)
            if run.exit_code in (0, 4):  # completed (4: a check failed)
                break
            if run.exit_code != 3:  # refused before it ran: none measured
                missed += [Missed(h.name, _message(run)) for h in left]
                break
            missed.append(Missed(left[len(got)].name, _message(run)))  # aborted there
            left = left[len(got) + 1:]
    return SceneResult(index, scene, tuple(errors), tuple(missed), checks, runs, time_s)


def measure(scenes: int, decimation: int) -> list[SceneResult]:
    with Pool(min(WORKERS, scenes)) as pool:
        return pool.map(partial(_one, decimation=decimation), range(scenes), chunksize=1)


def _holes(results: Sequence[SceneResult], keep: Callable[[SceneResult], bool] = lambda r: True
           ) -> list[HoleError]:
    return [e for r in results if keep(r) for e in r.errors]


def _position_rows(errors: Sequence[HoleError], what: str, pick: Callable[[HoleError], Sequence[
        float]], target: bool) -> list[Row]:
    rows = []
    for i, axis in enumerate(AXES):
        column = [pick(e)[i] for e in errors]
        rows += [Row(f"{what} {axis}, RMS over {len(column)} holes", rms(column), "µm",
                     target=f"<= {POSITION_TARGET_UM:g} µm (issue 19)" if target else "",
                     met=rms(column) <= POSITION_TARGET_UM if target and column else None),
                 Row(f"{what} {axis}, max |·|", max_abs(column), "µm")]
    return rows


def _view_rows(errors: Sequence[HoleError]) -> list[Row]:
    rows = []
    for i, label in enumerate(("along the view (depth)", "across the view", "up")):
        column = [e.in_view_um[i] for e in errors]
        rows += [Row(f"own error {label}, RMS", rms(column), "µm"),
                 Row(f"own error {label}, mean", float(np.mean(column)) if column else math.nan,
                     "µm")]
    return rows


def _single(e: HoleError) -> bool:
    return e.drawn.kind != "compound"


def _angle_rows(errors: Sequence[HoleError]) -> list[Row]:
    """The axis angle (the rim's tilt: the lean the table leaves) against the true drill's
    angle to the line of sight, grouped by that angle."""
    single = [e for e in errors if _single(e)]
    groups = [(f"at {STEEP_DEG:g}° or more", [e for e in single
                                               if e.angle_to_view_deg >= STEEP_DEG], True),
              (f"at {SEEN_DEG:g}–{STEEP_DEG:g}°", [e for e in single
                                                  if SEEN_DEG <= e.angle_to_view_deg < STEEP_DEG],
               False),
              (f"under {SEEN_DEG:g}° (the program checks none)",
               [e for e in single if e.angle_to_view_deg < SEEN_DEG], False),
              (f"compound leans, at {SEEN_DEG:g}° or more",
               [e for e in errors if not _single(e) and e.angle_to_view_deg >= SEEN_DEG], False)]
    rows = []
    for label, group, target in groups:
        column = [e.axis_angle_error_deg for e in group]
        rows += [Row(f"axis-angle error, {label}: RMS over {len(column)} holes", rms(column),
                     "deg"),
                 Row(f"axis-angle error, {label}: max |·|", max_abs(column), "deg",
                     target=f"within ±{ANGLE_TARGET_DEG:g}° (issue 19)" if target else "",
                     met=max_abs(column) <= ANGLE_TARGET_DEG if target and column else None)]
    return rows


def _diameter_rows(errors: Sequence[HoleError]) -> list[Row]:
    rows = []
    for label, group, target in (
            ("leaning round the part or along it", [e for e in errors if _single(e)], True),
            ("compound leans", [e for e in errors if not _single(e)], False)):
        column = [e.diameter_um for e in group]
        rows += [Row(f"diameter error, {label}: RMS over {len(column)} holes", rms(column),
                     "µm", target=f"<= {DIAMETER_TARGET_UM:g} µm (issue 19)" if target else "",
                     met=rms(column) <= DIAMETER_TARGET_UM if target and column else None),
                 Row(f"diameter error, {label}: max |·|", max_abs(column), "µm")]
    return rows


def _count_rows(results: Sequence[SceneResult]) -> list[Row]:
    holes = [h for r in results for h in r.scene.holes]
    missed = {(r.index, m.name) for r in results for m in r.missed}
    runs = sum(r.runs for r in results)
    times = [r.machine_time_s / (len(r.errors) + len(r.missed)) for r in results if r.runs]
    rows = [Row("holes drawn", len(holes), "holes"),
            Row("measure_holes runs (one more after each abort)", runs, "runs"),
            Row("the program's checks failed (position, diameter, axis angle)",
                sum(r.failed_checks for r in results), "checks"),
            Row("machine time per hole, mean over the scenes",
                float(np.mean(times)) if times else math.nan, "s",
                note="an abort's rerun starts from the CMM's home"),
            Row("machine time per hole, the slowest scene's", max(times, default=math.nan),
                "s")]
    for label, through in (("through", True), ("blind", False)):
        drawn = [(r.index, h.name) for r in results for h in r.scene.holes
                 if (h.depth_mm is None) == through]
        rows.append(Row(f"{label} holes not measured (of {len(drawn)})",
                        sum(1 for d in drawn if d in missed), "holes", target="0",
                        met=not any(d in missed for d in drawn)))
    return rows


def _notes(results: Sequence[SceneResult], decimation: int) -> list[str]:
    kinds = {k: sum(1 for r in results if r.scene.kind == k) for k in ("tube", "plate")}
    holes = [h for r in results for h in r.scene.holes]
    angles = [len({round(h.table_angle_deg, 1) for h in r.scene.holes}) for r in results]
    notes = [
        f"{len(results)} scenes ({kinds['tube']} tubes, {kinds['plate']} plates), decimation "
        f"{decimation}; {len(holes)} holes: "
        + ", ".join(f"{sum(1 for h in holes if h.kind == k)} {k}" for k in
                    ("round", "along", "compound"))
        + f" leans; {sum(1 for h in holes if h.depth_mm is None)} through; distinct table "
        f"angles per scene {min(angles, default=0)}–{max(angles, default=0)}",
        "errors against reveal_truth's holes in the true table frame; the stored axis's part: "
        "the true entry at the run's table angle, read by the CMM's scales, taken through the "
        "stored calibration (tests/programs/hole_draw.py, hole_errors)",
        "axis angle: the rim's tilt (measure_holes.mprog's `axis_angle`) against the true "
        "drill's angle to the line of sight at the hole's table angle",
    ]
    for r in results:
        drawn = {h.name: h for h in r.scene.holes}
        for m in r.missed:
            h = drawn[m.name]
            depth = "through" if h.depth_mm is None else f"blind {h.depth_mm:.2f} mm"
            notes.append(f"not measured: scene {r.index} ({r.scene.kind}) {m.name} ({h.kind}, "
                         f"Ø{h.diameter_mm:.2f} mm, {depth}, lean {h.lean_deg:.1f}°, "
                         f"ε {h.elevation_deg:+.1f}°): {m.why}")
    return notes


def sections(results: Sequence[SceneResult], decimation: int) -> list[Section]:
    untilted = _holes(results, lambda r: r.index % 2 == 0)
    tilted = _holes(results, lambda r: r.index % 2 == 1)
    everything = _holes(results)
    tilts = [r.scene.tilt_deg for r in results if r.index % 2]
    main = Section(
        f"Film-cooling holes over {len(results)} drawn scenes (measure_holes.mprog after "
        f"calibrate_axis.mprog, decimation {decimation})",
        _count_rows(results)
        + _position_rows(untilted, "position error (untilted axes)", lambda e: e.position_um,
                         True)
        + _position_rows([e for e in untilted if not _single(e)],
                         "position error, compound leans (untilted axes)",
                         lambda e: e.position_um, False)
        + _diameter_rows(everything) + _angle_rows(everything),
        _notes(results, decimation))
    own = Section(
        f"Film-cooling holes over {len(results)} drawn scenes: the measurement's own error "
        "(the stored axis's part taken out)",
        _position_rows(everything, "own position error", lambda e: e.own_um, True)
        + _view_rows(everything),
        ["the error a perfect measurement would still have through the stored calibration "
         "is taken out: what is left is the focus, the rim and the CMM's scales",
         "in the machine frame at each hole's table angle: along the view is the focus's "
         "depth, across it and up it the rim's centre"])
    tilt = Section(
        f"Film-cooling holes, tilted axes measured with calibrate_axis.mprog's (0, 0, 1) "
        f"({len(tilts)} scenes)",
        _position_rows(tilted, "position error (tilted axes)", lambda e: e.position_um, False)
        + _position_rows(tilted, "of which the stored axis's part", lambda e: e.axis_part_um,
                         False),
        [f"tilts {min(tilts, default=math.nan):.4f}–{max(tilts, default=math.nan):.4f}°; "
         "calibrate_axis.mprog measures the origin, not the direction "
         "(calibrate_axis_multiangle.mprog measures both)"])
    return [main, own, tilt]


def _raw(results: Sequence[SceneResult]) -> list[dict[str, object]]:
    return [{"index": r.index, "runs": r.runs, "machine_time_s": r.machine_time_s,
             "failed_checks": r.failed_checks, "scene": asdict(r.scene),
             "missed": [asdict(m) for m in r.missed],
             "holes": [{k: v for k, v in asdict(e).items() if k != "drawn"}
                       | {"own_um": e.own_um} for e in r.errors]} for r in results]


def run(scenes: int = SCENES, decimation: int = DECIMATION, raw: Path | None = RAW_FILE
        ) -> list[Section]:
    results = measure(scenes, decimation)
    if raw is not None:
        raw.write_text(json.dumps(_raw(results), indent=1, ensure_ascii=False) + "\n")
    return sections(results, decimation)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=SCENES)
    parser.add_argument("--decimation", type=int, default=DECIMATION)
    parser.add_argument("--raw", type=Path, default=None, help="per-hole figures (JSON)")
    args = parser.parse_args(argv)
    got = run(args.scenes, args.decimation, args.raw)
    print(to_markdown(got, {"scenes": str(args.scenes), "decimation": str(args.decimation)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
