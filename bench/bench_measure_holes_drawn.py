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
causes. Each tilted scene is then calibrated again by calibrate_axis_multiangle.mprog, which
measures the direction too, on its backlit pin on the same CMM and axis (its stored
calibration beside the first, in the same store), and its holes measured again in that
calibration (`axis_from`): there the position target holds or not. Every hole's error is
split into the stored axis's part (where a perfect measurement would land through that
calibration: hole_draw.hole_errors) and the measurement's own; with calibrate_axis, the
axis's part is split again, its (0, 0, 1) direction's share (the stored origin with the
true direction, against the stored one) taken out.

Failures are counted, never dropped: a scene whose calibration fails counts all its holes as
not measured, an aborted run the holes it did not reach. Per-hole figures go to RAW_FILE.

Full run: `python -m bench.run bench_measure_holes_drawn`: SCENES on a 2× decimated sensor,
calibration and holes (378 s on 2 quiet cores before the multi-angle runs; the 25 tilted
scenes alone, with them, took 1446 s on 2 cores shared with other work; at full
resolution, 25–30 s of CPU a hole, it would take some 3 h, `--decimation 1`). A smoke run,
which prints its tables and writes nothing but the --raw file it is given: `python -m
bench.bench_measure_holes_drawn --scenes 2` (5 min 50 s wall, 3 min 31 s CPU on 2 shared
cores); `--tilted-only` keeps the odd (tilted) scenes of those.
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
from rotcal.drivers.virtual.scene import CameraSpec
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
    truth_of,
)
from tests.programs.scene_draw import (
    BACKLIT,
    CALIBRATE,
    PROGRAMS,
    UM_PER_MM,
    Run,
    pin_toml,
    run_program,
    scene_toml,
)

SCENES = 50
DECIMATION = 2  # a 2x decimated sensor (module docstring: full resolution takes hours)
HOLES = 8
MAX_TILT_DEG = 0.05  # the odd scenes' (bench/drawn_runs.py's tilt)
COMPOUND_SHARE = 0.25
RAW_FILE = Path(__file__).resolve().parent / "bench_measure_holes_drawn_raw.json"
POSITION_TARGET_UM, DIAMETER_TARGET_UM, ANGLE_TARGET_DEG = 2.0, 1.0, 0.1  # issue 19
STEEP_DEG, SEEN_DEG = 20.0, 10.0  # axis-angle groups: the lean the table leaves
AXES = "xyz"
MULTIANGLE = PROGRAMS / "calibrate_axis_multiangle.mprog"
ARCSEC_PER_RAD = math.degrees(1.0) * 3600.0


@dataclass(frozen=True)
class Missed:
    """A hole the program did not measure, and why (the abort's message)."""

    name: str
    why: str


@dataclass(frozen=True)
class Measured:
    """measure_holes.mprog's runs on a scene's holes, in one stored calibration."""

    errors: tuple[HoleError, ...]  # the holes measured
    missed: tuple[Missed, ...]
    failed_checks: int
    runs: int  # measure_holes runs it took (one more after each abort)
    machine_time_s: float  # the holes runs', together
    direction_part_um: tuple[tuple[float, float, float], ...] = ()  # per error: the stored
    # axis's part from its direction alone (the stored origin with the true direction, less
    # the stored axis); for calibrate_axis's on a tilted axis, the (0, 0, 1)'s share


@dataclass(frozen=True)
class MultiAngle:
    """A tilted scene again: calibrate_axis_multiangle.mprog, then its holes in that axis."""

    failure: str  # why the calibration failed ("" when it did not)
    origin_error_um: tuple[float, float, float] | None  # against the true origin
    direction_error_arcsec: float | None
    calibration_time_s: float
    holes: Measured | None  # None when the calibration failed


@dataclass(frozen=True)
class SceneResult:
    index: int
    scene: HoleScene
    holes: Measured  # in calibrate_axis.mprog's calibration
    origin_error_um: tuple[float, float, float] | None  # calibrate_axis's, against the truth
    multiangle: MultiAngle | None = None  # the tilted scenes'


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


def _not_calibrated(scene: HoleScene, cal: Run) -> Measured:
    why = f"calibration: {_message(cal)}"
    return Measured((), tuple(Missed(h.name, why) for h in scene.holes), 0, 0, 0.0)


def _with_direction(cal: Run, direction: Sequence[float]) -> Run:
    """The calibration run with its stored direction replaced by `direction`."""
    stored = cal.result["calibration"] | {"direction": [float(v) for v in direction]}
    return Run(cal.exit_code, cal.result | {"calibration": stored}, cal.captures)


def _measure_holes(scene: HoleScene, work: Path, decimation: int, cal: Run, axis_from: str
                   ) -> Measured:
    """Every hole measured in the calibration `cal` stored (the program `axis_from`'s);
    after an abort at a hole, that hole is missed and the program runs again on the holes
    after it, so that one hole's failure costs no other."""
    true_axis = _with_direction(cal, [float(v) for v in
                                      truth_of(scene, decimation).world.axis.direction])
    left, errors, missed, checks, runs, time_s = scene.holes, [], [], 0, 0, 0.0
    direction_part: list[tuple[float, float, float]] = []
    while left:
        run = measure_scene(scene, work, decimation, left, f"{axis_from}_holes{runs}",
                            axis_from)
        runs += 1
        time_s += run.machine_time_s
        got = measured_holes(run)
        found = hole_errors(scene, cal, got, decimation)
        errors += found
        direction_part += [_minus(e.axis_part_um, t.axis_part_um) for e, t in
                           zip(found, hole_errors(scene, true_axis, got, decimation),
                               strict=True)]
        checks += len(run.failed_checks)
        if run.exit_code in (0, 4):  # completed (4: a check failed)
            break
        if run.exit_code != 3:  # refused before it ran: none measured
            missed += [Missed(h.name, _message(run)) for h in left]
            break
        missed.append(Missed(left[len(got)].name, _message(run)))  # aborted there
        left = left[len(got) + 1:]
    return Measured(tuple(errors), tuple(missed), checks, runs, time_s, tuple(direction_part))


def _minus(a: Sequence[float], b: Sequence[float]) -> tuple[float, float, float]:
    return a[0] - b[0], a[1] - b[1], a[2] - b[2]


def _origin_error_um(scene: HoleScene, cal: Run, decimation: int
                     ) -> tuple[float, float, float]:
    true = truth_of(scene, decimation).world.axis.origin_mm
    x, y, z = (UM_PER_MM * (float(c) - float(t))
               for c, t in zip(cal.result["calibration"]["origin_mm"], true, strict=True))
    return x, y, z


def _calibrate_multiangle(scene: HoleScene, work: Path, decimation: int) -> Run:
    """calibrate_axis_multiangle.mprog on its own scene (its pin where the program expects
    it, backlit: tests/programs/scene_draw.py) on the holes scene's CMM and axis (the block's
    seed, for the machine and the run, as the block's scene has it), on the decimated
    sensor, into the store calibrate_axis.mprog filled."""
    block = scene.block
    pin_scene = work / "pin.toml"
    pin_scene.write_text(scene_toml(block.seed, block.origin_mm, block.direction, BACKLIT,
                                    pin_toml()), encoding="utf-8")
    sensor = CameraSpec()
    return run_program(MULTIANGLE, pin_scene, work / MULTIANGLE.stem, work / "cal.sqlite",
                       [f"width={sensor.width_px // decimation}px",
                        f"height={sensor.height_px // decimation}px"], decimation)


def _multiangle(scene: HoleScene, work: Path, decimation: int) -> MultiAngle:
    cal = _calibrate_multiangle(scene, work, decimation)
    if cal.exit_code != 0:
        return MultiAngle(f"calibration: {_message(cal)}", None, None, cal.machine_time_s,
                          _not_calibrated(scene, cal))
    true = np.asarray(truth_of(scene, decimation).world.axis.direction, dtype=np.float64)
    cos = float(np.asarray(cal.result["calibration"]["direction"], dtype=np.float64) @ true)
    return MultiAngle("", _origin_error_um(scene, cal, decimation),
                      ARCSEC_PER_RAD * math.acos(min(1.0, cos)), cal.machine_time_s,
                      _measure_holes(scene, work, decimation, cal, MULTIANGLE.stem))


def _one(index: int, decimation: int) -> SceneResult:
    """Calibrate, then measure the holes; on a tilted axis, calibrate with the multi-angle
    program too, and measure the holes again in its calibration."""
    scene = _scene(index, decimation)
    with tempfile.TemporaryDirectory(prefix="bench_holes_") as tmp, \
            contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        work = Path(tmp)
        cal = calibrate_scene(scene, work, decimation)
        if cal.exit_code != 0:
            return SceneResult(index, scene, _not_calibrated(scene, cal), None,
                               _multiangle(scene, work, decimation) if index % 2 else None)
        return SceneResult(index, scene, _measure_holes(scene, work, decimation, cal,
                                                        CALIBRATE.stem),
                           _origin_error_um(scene, cal, decimation),
                           _multiangle(scene, work, decimation) if index % 2 else None)


def measure(indices: Sequence[int], decimation: int) -> list[SceneResult]:
    with Pool(min(WORKERS, len(indices))) as pool:
        return pool.map(partial(_one, decimation=decimation), indices, chunksize=1)


def _holes(results: Sequence[SceneResult], keep: Callable[[SceneResult], bool] = lambda r: True
           ) -> list[HoleError]:
    return [e for r in results if keep(r) for e in r.holes.errors]


Vector = Sequence[float]


def _position_rows(what: str, errors: Sequence[Vector], target: bool,
                   baseline: Sequence[Vector] | None = None) -> list[Row]:
    """RMS and max of each axis's error (µm), beside the baseline's when there is one."""
    rows = []
    for i, axis in enumerate(AXES):
        column = [e[i] for e in errors]
        base = None if baseline is None else [e[i] for e in baseline]
        over = f"{len(column)} holes" + ("" if base is None else f" (baseline {len(base)})")
        rows += [Row(f"{what} {axis}, RMS over {over}", rms(column), "µm",
                     baseline=None if base is None else rms(base),
                     target=f"<= {POSITION_TARGET_UM:g} µm (issue 19)" if target else "",
                     met=rms(column) <= POSITION_TARGET_UM if target and column else None),
                 Row(f"{what} {axis}, max |·|", max_abs(column), "µm",
                     baseline=None if base is None else max_abs(base))]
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
    missed = {(r.index, m.name) for r in results for m in r.holes.missed}
    runs = sum(r.holes.runs for r in results)
    times = [r.holes.machine_time_s / (len(r.holes.errors) + len(r.holes.missed))
             for r in results if r.holes.runs]
    rows = [Row("holes drawn", len(holes), "holes"),
            Row("measure_holes runs (one more after each abort)", runs, "runs"),
            Row("the program's checks failed (position, diameter, axis angle)",
                sum(r.holes.failed_checks for r in results), "checks"),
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
    return notes + _missed_notes(results, lambda r: r.holes, "not measured")


def _missed_notes(results: Sequence[SceneResult], pick: Callable[[SceneResult], Measured | None],
                  label: str) -> list[str]:
    """A note for each hole the runs `pick` chooses did not measure: the hole, and why."""
    notes = []
    for r in results:
        drawn = {h.name: h for h in r.scene.holes}
        measured = pick(r)
        for m in measured.missed if measured else ():
            h = drawn[m.name]
            depth = "through" if h.depth_mm is None else f"blind {h.depth_mm:.2f} mm"
            notes.append(f"{label}: scene {r.index} ({r.scene.kind}) {m.name} ({h.kind}, "
                         f"Ø{h.diameter_mm:.2f} mm, {depth}, lean {h.lean_deg:.1f}°, "
                         f"ε {h.elevation_deg:+.1f}°): {m.why}")
    return notes


def _multiangle_holes(r: SceneResult) -> Measured | None:
    return None if r.multiangle is None else r.multiangle.holes


def _origin_rows(results: Sequence[SceneResult]) -> list[Row]:
    """The two calibrations' origin errors, the multi-angle's direction error, its time."""
    multi = [r.multiangle for r in results if r.multiangle is not None]
    ours = [m.origin_error_um for m in multi if m.origin_error_um is not None]
    base = [r.origin_error_um for r in results if r.origin_error_um is not None]
    direction = [m.direction_error_arcsec for m in multi if m.direction_error_arcsec is not None]
    rows = [Row("multi-angle calibrations failed", len(multi) - len(ours), "scenes",
                baseline=len(results) - len(base), target="0", met=len(ours) == len(multi))]
    for i, name in enumerate(("X0", "Y0", "Z0")):
        rows.append(Row(f"axis origin error {name}, RMS over {len(ours)} scenes (baseline "
                        f"{len(base)})", rms([o[i] for o in ours]), "µm",
                        baseline=rms([o[i] for o in base])))
    rows += [
        Row("multi-angle direction error, RMS", rms(direction), "arcsec"),
        Row("multi-angle direction error, max", max_abs(direction), "arcsec"),
        Row("machine time of a multi-angle calibration, mean",
            float(np.mean([m.calibration_time_s for m in multi])) if multi else math.nan, "s")]
    return rows


def _tilt_section(results: Sequence[SceneResult]) -> Section:
    """The tilted scenes in both calibrations, side by side: ours the multi-angle's, the
    baseline calibrate_axis's (0, 0, 1); and how much of the latter the direction makes."""
    tilted = [r for r in results if r.multiangle is not None]
    base = _holes(tilted)
    measured = [m for r in tilted if (m := _multiangle_holes(r)) is not None]
    ours = [e for m in measured for e in m.errors]
    tilts = [r.scene.tilt_deg for r in tilted]
    rows = _origin_rows(tilted)
    rows.append(Row(f"holes not measured (of {sum(len(r.scene.holes) for r in tilted)})",
                    sum(len(m.missed) for m in measured), "holes",
                    baseline=sum(len(r.holes.missed) for r in tilted)))
    rows += (_position_rows("position error (tilted axes)", [e.position_um for e in ours], True,
                            [e.position_um for e in base])
             + _position_rows("of which the stored axis's part", [e.axis_part_um for e in ours],
                              False, [e.axis_part_um for e in base])
             + _position_rows("calibrate_axis's error from its (0, 0, 1) direction",
                              [p for r in tilted for p in r.holes.direction_part_um], False))
    notes = [f"tilts {min(tilts, default=math.nan):.4f}–{max(tilts, default=math.nan):.4f}°; "
         "calibrate_axis.mprog measures the origin and takes the direction as (0, 0, 1); "
         "calibrate_axis_multiangle.mprog measures both, on its backlit pin (its own scene) "
         "on the same CMM and axis, at the same decimation; measure_holes.mprog then runs "
         "in it with `axis_from = \"calibrate_axis_multiangle\"`, on the same holes scene "
         "and seed",
         "the (0, 0, 1) direction's part: where a perfect measurement lands through "
         "calibrate_axis's stored axis, less where it lands through its stored origin with "
         "the true direction; the rest of the stored axis's part is its origin's error"]
    notes += _missed_notes(tilted, _multiangle_holes,
                           "not measured with the multi-angle calibration")
    return Section(
        f"Film-cooling holes, tilted axes ({len(tilted)} scenes): measure_holes.mprog after "
        "calibrate_axis_multiangle.mprog (ours) and after calibrate_axis.mprog (baseline)",
        rows, notes)


def sections(results: Sequence[SceneResult], decimation: int) -> list[Section]:
    untilted = _holes(results, lambda r: r.index % 2 == 0)
    everything = _holes(results)
    main = Section(
        f"Film-cooling holes over {len(results)} drawn scenes (measure_holes.mprog after "
        f"calibrate_axis.mprog, decimation {decimation})",
        _count_rows(results)
        + _position_rows("position error (untilted axes)", [e.position_um for e in untilted],
                         True)
        + _position_rows("position error, compound leans (untilted axes)",
                         [e.position_um for e in untilted if not _single(e)], False)
        + _diameter_rows(everything) + _angle_rows(everything),
        _notes(results, decimation))
    own = Section(
        f"Film-cooling holes over {len(results)} drawn scenes: the measurement's own error "
        "(the stored axis's part taken out)",
        _position_rows("own position error", [e.own_um for e in everything], True)
        + _view_rows(everything),
        ["the error a perfect measurement would still have through the stored calibration "
         "is taken out: what is left is the focus, the rim and the CMM's scales",
         "in the machine frame at each hole's table angle: along the view is the focus's "
         "depth, across it and up it the rim's centre"])
    return [main, own, _tilt_section(results)]


def _raw_holes(measured: Measured) -> dict[str, object]:
    direction = measured.direction_part_um or [None] * len(measured.errors)
    return {"runs": measured.runs, "machine_time_s": measured.machine_time_s,
            "failed_checks": measured.failed_checks,
            "missed": [asdict(m) for m in measured.missed],
            "holes": [{k: v for k, v in asdict(e).items() if k != "drawn"}
                      | {"own_um": e.own_um, "direction_part_um": p}
                      for e, p in zip(measured.errors, direction, strict=True)]}


def _raw(results: Sequence[SceneResult]) -> list[dict[str, object]]:
    """Per scene: its drawing, calibrate_axis's origin error and its holes; on a tilted
    axis, the multi-angle calibration's errors and its holes too."""
    out = []
    for r in results:
        entry = {"index": r.index, "scene": asdict(r.scene),
                 "origin_error_um": r.origin_error_um} | _raw_holes(r.holes)
        if (m := r.multiangle) is not None:
            entry["multiangle"] = {
                "failure": m.failure, "origin_error_um": m.origin_error_um,
                "direction_error_arcsec": m.direction_error_arcsec,
                "calibration_time_s": m.calibration_time_s} | (
                    _raw_holes(m.holes) if m.holes else {})
        out.append(entry)
    return out


def run(scenes: int = SCENES, decimation: int = DECIMATION, raw: Path | None = RAW_FILE,
        tilted_only: bool = False) -> list[Section]:
    indices = [i for i in range(scenes) if i % 2 or not tilted_only]
    results = measure(indices, decimation)
    if raw is not None:
        raw.write_text(json.dumps(_raw(results), indent=1, ensure_ascii=False) + "\n")
    return sections(results, decimation)


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenes", type=int, default=SCENES)
    parser.add_argument("--decimation", type=int, default=DECIMATION)
    parser.add_argument("--raw", type=Path, default=None, help="per-hole figures (JSON)")
    parser.add_argument("--tilted-only", action="store_true",
                        help="only the tilted scenes (the odd ones) of the first --scenes")
    args = parser.parse_args(argv)
    got = run(args.scenes, args.decimation, args.raw, args.tilted_only)
    print(to_markdown(got, {"scenes": str(args.scenes), "decimation": str(args.decimation),
                            "tilted only": str(args.tilted_only)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
