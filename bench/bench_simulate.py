"""`rotcal simulate` (issue 21): its speed, and calibrate_axis's simulated uncertainty
beside the program's own budget.

Speed: calibrate_axis on its shipped scene with the drawn sources below, SPEED_TRIALS trials
on 1 and then 2 local workers (trials per minute, wall clock); one plain `rotcal run` of the
same program in this process (the same function each trial calls) on a scene drawn as a
trial's, the median of three; the overhead per trial is the 1-worker wall time per trial
less that plain run. The paper estimate for 10,000 trials on a 64-core Dask cluster is
10,000 × (the 1-worker time per trial) / 64, plus the start-up measured here; it assumes
cores as fast as these, one trial per worker process at a time, and a scheduler's cost per
task (about a millisecond) that is small beside a trial's seconds.

Uncertainty: TRIALS trials (seeds 1 to TRIALS) of calibrate_axis with every [errors] source
redrawn per trial (a new machine), the true axis origin within ±2 mm of the scene's (issue
5's range), the block within ±3 mm and ±0.1° of its place, its L and H drawn about their
stated values with the program's own u_L = u_H = 0.5 µm. For X0, Y0 and Z0: the standard
uncertainty of the error against the truth (the origin as the scales read it), the
budget's uc, and their ratio (above 2: the budget understates; a finding, not hidden).

The machine is shared: BENCH_SIMULATE_TRIALS, BENCH_SIMULATE_DECIMATION (default 1, full
resolution), BENCH_SIMULATE_SPEED_TRIALS and BENCH_SIMULATE_WORKERS scale it down or up.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from bench.common import Row, Section
from rotcal.cli import main
from rotcal.drivers.virtual import load_scene
from rotcal.simulate.draws import draw_scene

ROOT = Path(__file__).resolve().parents[1]
PROGRAM = ROOT / "programs" / "calibrate_axis.mprog"
SCENE = ROOT / "programs" / "scenes" / "calibrate_axis.toml"
DRAWS = """
[simulate]
machine = true
axis_origin_mm = [2.0, 2.0, 2.0]
[simulate.objects.block]
position_mm = [3.0, 3.0]
yaw_deg = 0.1
size_u_mm = [0.0005, 0.0, 0.0005]
"""
TRIALS = int(os.environ.get("BENCH_SIMULATE_TRIALS", "200"))
DECIMATION = int(os.environ.get("BENCH_SIMULATE_DECIMATION", "1"))
SPEED_TRIALS = int(os.environ.get("BENCH_SIMULATE_SPEED_TRIALS", "8"))
WORKERS = int(os.environ.get("BENCH_SIMULATE_WORKERS", "2"))
CLUSTER_TRIALS, CLUSTER_CORES = 10_000, 64
PLAIN_SEEDS = (1001, 1002, 1003)
UM_PER_MM = 1000.0


def _scene(folder: Path) -> Path:
    path = folder / "calibrate_axis.toml"
    path.write_text(SCENE.read_text("utf-8") + DRAWS, "utf-8")
    return path


def _simulate(scene: Path, out: Path, trials: int, workers: int) -> tuple[int, float]:
    start = time.perf_counter()
    with contextlib.redirect_stdout(io.StringIO()):  # its closing line: not the bench's output
        code = main(["simulate", str(PROGRAM), "--scene", str(scene), "--trials",
                     str(trials), "--decimation", str(DECIMATION), "--workers", str(workers),
                     "--out", str(out), "--quiet"])
    return code, time.perf_counter() - start


def _plain_run_s(folder: Path, scene: Path) -> float:
    """One `rotcal run` of the program in this process, on a scene drawn as a trial's is
    (a new machine each time: seeds apart from the trials', so that neither finds the
    other's machine ready), the median of three."""
    times = []
    for seed in PLAIN_SEEDS:
        drawn = folder / f"plain{seed}.toml"
        drawn.write_text(draw_scene(load_scene(scene), seed).text, "utf-8")
        start = time.perf_counter()
        with contextlib.redirect_stdout(io.StringIO()):  # its results: not the bench's output
            main(["run", str(PROGRAM), "--scene", str(drawn), "--decimation", str(DECIMATION),
                  "--out", str(folder / f"plain{seed}"), "--store",
                  str(folder / f"plain{seed}.sqlite"), "--quiet"])
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def _trial_wall_s(out: Path) -> list[float]:
    import sqlite3

    with sqlite3.connect(out / "trials.sqlite") as db:
        return [json.loads(r[0])["wall_s"] for r in db.execute("SELECT result FROM trials")]


def speed(folder: Path) -> Section:
    scene = _scene(folder)
    plain_s = _plain_run_s(folder, scene)
    _, one_s = _simulate(scene, folder / "one", SPEED_TRIALS, 1)
    _, two_s = _simulate(scene, folder / "two", SPEED_TRIALS, 2)
    per_trial_s = one_s / SPEED_TRIALS
    start_up_s = one_s - sum(_trial_wall_s(folder / "one"))
    estimate_s = CLUSTER_TRIALS * per_trial_s / CLUSTER_CORES + max(start_up_s, 0.0)
    where = f"calibrate_axis, decimation {DECIMATION}, {SPEED_TRIALS} trials"
    return Section(f"rotcal simulate: speed ({where})", [
        Row("trials per minute, 1 worker", 60.0 * SPEED_TRIALS / one_s, "1/min"),
        Row("trials per minute, 2 workers", 60.0 * SPEED_TRIALS / two_s, "1/min",
            note=f"{os.cpu_count()} cores, shared"),
        Row("one plain rotcal run (in process)", plain_s, "s"),
        Row("overhead per trial beyond a plain run", per_trial_s - plain_s, "s",
            note="1 worker: wall time per trial less the plain run (drawing the scene, "
                 "the truth's virtual machine, the trials file, the pool)"),
        Row("start-up and collection (1 worker)", start_up_s, "s",
            note="the wall time less the trials' own"),
        Row(f"paper estimate: {CLUSTER_TRIALS} trials on {CLUSTER_CORES} cores", estimate_s / 60,
            "min", note="10,000 × time per trial (1 worker) / 64 + start-up"),
    ])


def uncertainty(folder: Path) -> Section:
    out = Path(os.environ.get("BENCH_SIMULATE_OUT", str(folder / "uncertainty")))
    code, wall_s = _simulate(_scene(folder), out, TRIALS, WORKERS)
    summary: dict[str, Any] = json.loads((out / "simulation.json").read_text("utf-8"))
    rows = []
    for name in ("X0", "Y0", "Z0"):
        v = summary["values"][name]
        ratio = v["ratio"]
        rows += [
            Row(f"{name}: simulated u", UM_PER_MM * v["u"], "µm",
                baseline=UM_PER_MM * v["budget_uc"], target="budget uc as baseline",
                note=f"n {v['n']}, failed {v['failed']}"),
            Row(f"{name}: u / budget uc", ratio, "1", target="≤ 2", met=ratio <= 2.0),
            Row(f"{name}: bias", UM_PER_MM * v["bias"], "µm",
                note="95 % interval of the error "
                     f"[{UM_PER_MM * v['interval_95'][0]:.2f}, "
                     f"{UM_PER_MM * v['interval_95'][1]:.2f}] µm"),
        ]
    failed = len(summary["failed"])
    return Section(f"rotcal simulate: calibrate_axis over {TRIALS} drawn machines "
                   f"(decimation {DECIMATION})", rows, notes=[
                       f"exit {code}; {summary['finished']} finished, {failed} failed; "
                       f"{wall_s / 60:.1f} min on {WORKERS} workers",
                       "draws: " + " ".join(DRAWS.split())])


def run() -> list[Section]:
    with tempfile.TemporaryDirectory() as d:
        folder = Path(d)
        sections = [speed(folder)]
        print(f"bench_simulate: speed done; {TRIALS} trials next", file=sys.stderr)
        sections.append(uncertainty(folder))
    return sections
