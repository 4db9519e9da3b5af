"""calibrate_axis.mprog (edge centring, yaw corrected) beside calibrate_axis_paper.mprog.

Full resolution (decimation 1), default noise, over N_SCENES drawn scenes inside issue 5's
acceptance ranges (tests/programs/scene_draw.py: origin ±2 mm of guess in X, Y, Z, no tilt,
block L 15–25, H 20–40, W 30–50 mm, centre ±3 mm of the axis, yaw ±0.1°). Then the paper's
verification, verify_gauge_block.mprog (10 lengths of the 80 mm gauge block), after our
calibration on the first VERIFY_SCENES scenes (all of them). Two worker processes; 100 to
140 minutes on 2 cores (results.json keeps each run's time).

The verification runs on the calibration's machine: its scene takes the calibration scene's
seed as its machine seed (the same scales, pixel size and roll) and a seed of its own for the
run's noise. The section also gives, from the truth, the CMM's own X-scale error between
where the calibration focused (the block's faces) and where the verification focused (the
gauge's), which no axis calibration can remove, and each length with that error taken out;
and it counts the lengths that meet each of the program's criteria (within the CMM's MPE_E,
|E|/U ≤ 1) beside the raw ±2 µm. Each scene's lengths and U are kept in RAW_FILE.
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import tempfile
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from multiprocessing import Pool
from pathlib import Path

import numpy as np

from bench.common import Row, Section, max_abs, rms
from rotcal.drivers.virtual.machine import VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import load_scene
from tests.programs.scene_draw import (
    CALIBRATE,
    CALIBRATE_PAPER,
    GAUGE_NOMINAL_MM,
    UM_PER_MM,
    BlockScene,
    GaugeCriteria,
    Run,
    calibrate,
    draw_block_scene,
    verify,
)

N_SCENES = 50
VERIFY_SCENES = 50
DRAW_SEED = 20261213
WORKERS = 2
LENGTHS_PER_SCENE = 10  # verify_gauge_block.mprog's default `repeats`
WITHIN_UM = 2.0  # the raw figure: every length within ±2 µm
RAW_FILE = Path(__file__).resolve().parent / "bench_calibration_raw.json"  # per scene


@dataclass(frozen=True)
class Outcome:
    """One program on one scene: its origin error (µm) if it saved a calibration."""

    error_um: tuple[float, float, float] | None
    machine_time_s: float
    captures: int
    failure: str  # empty when it completed with every check passed
    yaw_error_deg: float | None  # psi estimate − true yaw (ours only)


@dataclass(frozen=True)
class SceneResult:
    index: int
    scene: BlockScene
    ours: Outcome
    paper: Outcome
    lengths_mm: tuple[float, ...]  # empty unless this scene was verified
    expanded_um: float  # the verification's U (k = 2) of one length, from its budget
    verify_failure: str
    x_scale_um: float  # e(X1) + e(X2) − e(XA) − e(XB): the CMM's X-scale error, block to gauge


def _outcome(run: Run, scene: BlockScene) -> Outcome:
    failure = ""
    if run.exit_code != 0:
        error = run.result.get("error") or {}
        failure = (f"exit {run.exit_code}: line {error.get('line')}: {error.get('message')}"
                   if error else f"exit {run.exit_code}: failed checks {run.failed_checks}")
    error_um = None
    if run.result.get("calibration"):
        (mx, my, mz), (tx, ty, tz) = run.origin_mm, scene.origin_mm
        error_um = (UM_PER_MM * (mx - tx), UM_PER_MM * (my - ty), UM_PER_MM * (mz - tz))
    values = run.result.get("values", {})
    yaw = values["psi_deg"]["value"] - scene.yaw_deg if "psi_deg" in values else None
    return Outcome(error_um, run.machine_time_s, run.captures, failure, yaw)


def _scene(index: int) -> BlockScene:
    rng = np.random.default_rng([DRAW_SEED, index])
    return draw_block_scene(lambda lo, hi: float(rng.uniform(lo, hi)), seed=1000 + index)


def _own_x_scale_um(work: Path, scene: BlockScene) -> float:
    """How the CMM's X scale moves a length 2·X0 − XA − XB, µm. The calibration's X0 is
    (X1 + X2 + L)/2 (eq. 3) with X1 and X2 focused on the block's faces, at X0 − L/2 ± its
    offset; XA and XB at X0 − 40 mm ± the gauge's. So the length carries
    e(X1) + e(X2) − e(XA) − e(XB): the scale's error between the two pairs of places."""
    gauge_scene = load_scene(work / "gauge.toml")
    error = reveal_truth(VirtualMachine(gauge_scene)).scales["X"].at
    x0 = scene.origin_mm[0]

    def faces(length_mm: float, offset_mm: float) -> float:
        """The scale's error summed at the two faces the camera focuses: one at 0°, the
        other brought round by the half turn."""
        near = x0 - length_mm / 2
        return error(near + offset_mm) + error(near - offset_mm)

    return UM_PER_MM * (faces(scene.thickness_mm, scene.position_mm[0])
                        - faces(GAUGE_NOMINAL_MM, gauge_scene.objects[0].position[0]))


def _one(index: int) -> SceneResult:
    scene = _scene(index)
    with tempfile.TemporaryDirectory(prefix="bench_cal_") as tmp, \
            contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        work = Path(tmp)
        ours_run = calibrate(CALIBRATE, scene, work)
        ours = _outcome(ours_run, scene)
        lengths: tuple[float, ...] = ()
        expanded_um = math.nan
        verify_failure = ""
        x_scale_um = math.nan
        if index < VERIFY_SCENES and ours.error_um is not None:
            check = verify(scene, work, seed=5000 + index)
            values = check.result["values"]
            lengths = tuple(float(v) for v in values.get("lengths", {}).get("value", []))
            expanded_um = float(values.get("U_um", {}).get("value", math.nan))
            if check.exit_code != 0:
                verify_failure = f"exit {check.exit_code}: {check.result.get('error')}"
            x_scale_um = _own_x_scale_um(work, scene)
        paper = _outcome(calibrate(CALIBRATE_PAPER, scene, work), scene)
    return SceneResult(index, scene, ours, paper, lengths, expanded_um, verify_failure,
                       x_scale_um)


def _mean(xs: Sequence[float]) -> float:
    return sum(xs) / len(xs) if xs else math.nan


def _describe(r: SceneResult) -> str:
    s = r.scene
    return (f"scene {r.index} (seed {s.seed}): origin {tuple(round(v, 4) for v in s.origin_mm)}"
            f" mm, L {s.thickness_mm:.3f} W {s.width_mm:.3f} H {s.height_mm:.3f} mm, "
            f"position ({s.position_mm[0]:.3f}, {s.position_mm[1]:.3f}) mm, "
            f"yaw {s.yaw_deg:.4f}°")


def _origin_section(results: list[SceneResult]) -> Section:
    section = Section(f"Axis calibration over {len(results)} drawn scenes (full resolution)")
    ours = [r.ours for r in results if r.ours.error_um is not None]
    paper = [r.paper for r in results if r.paper.error_um is not None]
    ours_ok = sum(1 for r in results if not r.ours.failure)
    paper_ok = sum(1 for r in results if not r.paper.failure)
    section.rows.append(Row("scenes calibrated, every check passed", ours_ok, "scenes",
                            paper_ok, f"all {len(results)}", ours_ok == len(results)))
    for axis, name in enumerate(("X0", "Y0", "Z0")):
        o = [x.error_um[axis] for x in ours if x.error_um is not None]
        p = [x.error_um[axis] for x in paper if x.error_um is not None]
        section.rows.append(Row(f"{name} error, RMS", rms(o), "µm", rms(p), "< 1 µm",
                                rms(o) < 1.0))
        section.rows.append(Row(f"{name} error, max |·|", max_abs(o), "µm", max_abs(p)))
        section.rows.append(Row(f"{name} error, mean (bias)", _mean(o), "µm",
                                _mean(p)))
    times_o = [x.machine_time_s for x in ours]
    times_p = [x.machine_time_s for x in paper]
    section.rows.append(Row("machine time per calibration, mean", _mean(times_o), "s",
                            _mean(times_p), "< 60 s", _mean(times_o) < 60))
    slowest_o, slowest_p = max(times_o, default=math.nan), max(times_p, default=math.nan)
    section.rows.append(Row("machine time per calibration, max", slowest_o, "s", slowest_p,
                            "< 60 s", slowest_o < 60))
    section.rows.append(Row("captures per calibration, mean",
                            _mean([x.captures for x in ours]), "captures",
                            _mean([x.captures for x in paper])))
    yaw = [x.yaw_error_deg * 3600 for x in ours if x.yaw_error_deg is not None]
    section.rows.append(Row("yaw estimate ψ − true yaw, RMS", rms(yaw), "arcsec",
                            note="ours only; L·sin(δψ)/2 is its effect on Y0"))
    section.notes.append("Baseline: calibrate_axis_paper.mprog (paper-literal: one focus per "
                         "face, edges measured where the seek leaves them, yaw not corrected). "
                         "Error statistics over the runs that saved a calibration.")
    for r in results:
        for label, outcome in (("ours", r.ours), ("paper", r.paper)):
            if outcome.failure:
                section.notes.append(f"{label} failed on {_describe(r)}: {outcome.failure}")
    return section


@dataclass(frozen=True)
class VerdictCount:
    """How many lengths meet each criterion of the verification's verdict."""

    lengths: int
    within_raw: int  # within ±WITHIN_UM
    within_mpe: int  # within the CMM's MPE_E at the gauge's length
    within_u: int  # |E|/U ≤ 1
    both: int  # the program's verdict: both of the last two


def count_verdicts(criteria: GaugeCriteria,
                   scenes: Sequence[tuple[Sequence[float], float]]) -> VerdictCount:
    """Each scene given as its lengths' errors E (µm) and its U (µm, k = 2)."""
    verdicts = [(abs(e) <= WITHIN_UM, *criteria.verdict(e, expanded_um))
                for errors_um, expanded_um in scenes for e in errors_um]
    return VerdictCount(len(verdicts), sum(raw for raw, _, _ in verdicts),
                        sum(mpe for _, mpe, _ in verdicts), sum(u for _, _, u in verdicts),
                        sum(mpe and u for _, mpe, u in verdicts))


VERDICT_AFTER = f"scenes with all {LENGTHS_PER_SCENE} lengths within ±{WITHIN_UM:g} µm"
"""The row the verdict's rows follow."""


def verdict_rows(criteria: GaugeCriteria, count: VerdictCount) -> list[Row]:
    every = f"all {count.lengths}"

    def row(metric: str, n: int, note: str = "") -> Row:
        return Row(metric, float(n), "lengths", target=every, met=n == count.lengths,
                   note=note)

    return [
        row(f"lengths within ±{WITHIN_UM:g} µm", count.within_raw, "the raw figure"),
        row(f"lengths within the CMM's MPE_E, ({criteria.mpe_a_um:g} + "
            f"{criteria.mpe_b_um:g}·L/1000) µm: {criteria.mpe_e_um:.3g} µm at "
            f"{criteria.nominal_mm:g} mm", count.within_mpe,
            "the program's first criterion (ISO 10360-2 style)"),
        row("lengths with En = E/U within ±1, U (k = 2) from the program's budget",
            count.within_u, "the program's second criterion (normalized error)"),
        row("lengths passing both criteria (the program's verdict)", count.both),
    ]


def _errors_um(r: SceneResult) -> list[float]:
    return [UM_PER_MM * (x - GAUGE_NOMINAL_MM) for x in r.lengths_mm]


def listed(errors_um: Sequence[float], stdev_um: float) -> bool:
    """Whether a scene's lengths are listed in the notes: one beyond ±WITHIN_UM, or a stdev
    of 1 µm or more. (So an unlisted scene's lengths are all within ±WITHIN_UM.)"""
    return any(abs(e) > WITHIN_UM for e in errors_um) or stdev_um >= 1.0


def _verify_section(results: list[SceneResult]) -> Section:
    verified = [r for r in results if r.lengths_mm]
    section = Section(f"Verification: verify_gauge_block.mprog after calibrate_axis.mprog "
                      f"({len(verified)} scenes × {LENGTHS_PER_SCENE} lengths, full "
                      "resolution)")
    errors_um = [e for r in verified for e in _errors_um(r)]
    stdevs_um = [UM_PER_MM * float(np.std(r.lengths_mm, ddof=1)) for r in verified]
    worst = max_abs(errors_um)
    section.rows.append(Row("length error, max |·|", worst, "µm", 10.0,
                            f"within ±{WITHIN_UM:g} µm", worst <= WITHIN_UM,
                            note="baseline: the paper's Table 1 (±10 µm)"))
    section.rows.append(Row("length error, mean", _mean(errors_um), "µm", 1.6,
                            note="baseline: the paper's 80.0016 mm"))
    worst_stdev = max(stdevs_um, default=math.nan)
    section.rows.append(Row("stdev of 10 lengths (n − 1), worst scene", worst_stdev, "µm",
                            6.72, "< 1 µm", worst_stdev < 1.0,
                            note="baseline: the paper's Table 1, n − 1"))
    within = sum(1 for r in verified if all(abs(e) <= WITHIN_UM for e in _errors_um(r)))
    section.rows.append(Row("length error, RMS", rms(errors_um), "µm"))
    section.rows.append(Row(VERDICT_AFTER, float(within), "scenes",
                            target=f"all {len(verified)}", met=within == len(verified)))
    criteria = GaugeCriteria.of_program()
    section.rows += verdict_rows(criteria, count_verdicts(
        criteria, [(_errors_um(r), r.expanded_um) for r in verified]))
    # a scene's mean error against twice its calibration's X0 error (length = 2·X0 − XA − XB)
    section.rows.append(Row("scene mean error less 2·(X0 error), RMS", rms([
        UM_PER_MM * (_mean(r.lengths_mm) - GAUGE_NOMINAL_MM) - 2.0 * r.ours.error_um[0]
        for r in verified if r.ours.error_um is not None]), "µm",
        note="what remains when the calibration's X0 error is taken out"))
    scale_um = [r.x_scale_um for r in verified]
    section.rows.append(Row("the CMM's own X scale, e(X1) + e(X2) − e(XA) − e(XB), RMS",
                            rms(scale_um), "µm", note="the scale's error between the block's "
                            "faces and the gauge's: no axis calibration sees it"))
    section.rows.append(Row("the CMM's own X scale, e(X1) + e(X2) − e(XA) − e(XB), max |·|",
                            max_abs(scale_um), "µm"))
    rest = [UM_PER_MM * (x - GAUGE_NOMINAL_MM) - r.x_scale_um for r in verified
            for x in r.lengths_mm]
    section.rows.append(Row("length error less the CMM's own X scale, max |·|",
                            max_abs(rest), "µm", note="what the calibration and the faces' "
                            "measurement leave"))
    section.rows.append(Row("length error less the CMM's own X scale, RMS", rms(rest), "µm"))
    section.notes.append(f"lengths listed for the scenes with a length outside "
                         f"±{WITHIN_UM:g} µm or a stdev over 1 µm:")
    for r in verified:
        if not listed(_errors_um(r), UM_PER_MM * float(np.std(r.lengths_mm, ddof=1))):
            continue
        section.notes.append(f"{_describe(r)}: lengths − 80 mm (µm) "
                             + ", ".join(f"{e:+.2f}" for e in _errors_um(r))
                             + f"; the CMM's X scale {r.x_scale_um:+.2f} µm; U "
                             f"{r.expanded_um:.2f} µm"
                             + (f"; {r.verify_failure}" if r.verify_failure else ""))
    for r in results[:VERIFY_SCENES]:
        if not r.lengths_mm:
            why = r.verify_failure or "the calibration failed"
            section.notes.append(f"not verified: {_describe(r)}: {why}")
    return section


def run() -> list[Section]:
    with Pool(WORKERS) as pool:
        results = sorted(pool.map(_one, range(N_SCENES), chunksize=1), key=lambda r: r.index)
    RAW_FILE.write_text(json.dumps([asdict(r) for r in results], indent=1) + "\n",
                        encoding="utf-8")
    return [_origin_section(results), _verify_section(results)]
