"""`rotcal simulate PROGRAM`: the program run many times on freshly drawn virtual machines,
and the spread of its reported values against each trial's truth (docs/simulate.md).

Exit status: 0 every trial run (failed ones counted and shown), 1 invalid input (nothing
run), 3 interrupted or the workers lost (the finished trials kept; rerunning resumes).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any, TextIO

import rotcal
from rotcal.cli.common import UsageError, load_and_check, parse_sets
from rotcal.cli.machines import default_scene, travel
from rotcal.drivers.virtual.machine import decimation_problem
from rotcal.drivers.virtual.scene import Scene, SceneError, load_scene
from rotcal.shutdown import Interrupted
from rotcal.simulate import pool
from rotcal.simulate.page import simulation_page
from rotcal.simulate.stats import summarise
from rotcal.simulate.store import TrialStore, TrialStoreError
from rotcal.simulate.trials import Job, TrialResult
from rotcal.simulate.truths import TruthError, truth_map
from rotcal.walk import uses_machine

TRIALS_FILE = "trials.sqlite"


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "simulate", help="run a program on many drawn virtual machines: its uncertainty",
        description="Run a program N times, unchanged, each time on a virtual machine drawn "
                    "afresh as the scene's [simulate] table says, and give each reported "
                    "value's bias, standard uncertainty and 95 % interval against the truth, "
                    "beside the program's own budget. Exit status: 0 done, 1 invalid input "
                    "(nothing run), 3 interrupted (finished trials kept: rerun to resume).")
    p.add_argument("program", type=Path, metavar="PROGRAM")
    p.add_argument("--trials", type=int, default=100, metavar="N",
                   help="how many trials: seeds 1 to N (default 100)")
    p.add_argument("--scene", type=Path, metavar="FILE",
                   help="the scene (TOML) with its [simulate] table; default: "
                        "scenes/<program name>.toml beside the program")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter value with its unit, the same in every trial")
    p.add_argument("--workers", type=int, metavar="K",
                   help="local worker processes (default: the machine's cores)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on this Dask distributed cluster (e.g. tcp://host:8786) "
                        "instead of local processes; needs rotcal[simulate]")
    p.add_argument("--decimation", type=int, default=1, metavar="N",
                   help="an N-times smaller sensor with the same field of view (faster); "
                        "default 1")
    p.add_argument("--store", type=Path, metavar="PATH",
                   help="a calibration store every trial starts from (a copy of it: "
                        "nothing is written back); default: an empty one")
    p.add_argument("--out", type=Path, metavar="DIR",
                   help="where the results go (default runs/simulate-<program name>); a "
                        "folder holding this simulation's trials.sqlite resumes it")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=simulate)


def simulate(args: argparse.Namespace) -> int:
    try:
        job, scene = _job(args)
        out = args.out or Path("runs") / f"simulate-{job.program}"
        store = _open_store(out, job)
    except (UsageError, SceneError, TruthError, TrialStoreError) as exc:
        print(f"rotcal simulate: error: {exc}; nothing was run", file=sys.stderr)
        return 1
    seeds = list(range(1, args.trials + 1))
    todo = sorted(set(seeds) - store.done_seeds())
    progress = _Progress(len(seeds), len(seeds) - len(todo), None if args.quiet else sys.stderr)
    for r in store.results(seeds):
        progress.count(r)

    def on_result(result: TrialResult) -> None:
        store.add(result)
        progress(result)

    status = 0
    try:
        if args.scheduler:
            pool.run_dask(job, todo, args.scheduler, on_result)
        else:
            pool.run_local(job, todo, args.workers or os.cpu_count() or 1, on_result)
    except (Interrupted, KeyboardInterrupt):
        status = 3
        print("\nrotcal simulate: interrupted", file=sys.stderr)
    except pool.PoolError as exc:
        status = 3
        print(f"\nrotcal simulate: error: {exc}", file=sys.stderr)
    progress.done()
    results = store.results(seeds)
    store.close()
    _write_outputs(out, job, scene, args.trials, results)
    if status:
        print(f"rotcal simulate: {len(results)} of {len(seeds)} trials kept in "
              f"{out / TRIALS_FILE}; the same command resumes", file=sys.stderr)
    else:
        print(f"simulation done: {sum(r.ok for r in results)} of {len(seeds)} trials "
              f"finished; results in {out / 'simulation.json'}")
    return status


def _job(args: argparse.Namespace) -> tuple[Job, Scene]:
    """The job, from the command line; every mistake a UsageError (or the scene's own)."""
    if args.trials < 1:
        raise UsageError("--trials must be at least 1")
    if args.workers is not None and args.workers < 1:
        raise UsageError("--workers must be at least 1")
    if args.workers is not None and args.scheduler:
        raise UsageError("--workers is for the local pool; a Dask cluster has its own")
    if args.decimation < 1:
        raise UsageError("--decimation must be a whole number of at least 1")
    overrides = parse_sets(args.sets)
    scene_path = args.scene or default_scene(args.program)
    if args.scene is None and not scene_path.is_file():
        raise UsageError(f"no scene for {args.program}: looked for {scene_path}; give one "
                         "with --scene FILE")
    scene = load_scene(scene_path)
    problem = decimation_problem(scene, args.decimation)
    if problem is not None:
        raise UsageError(f"--decimation: {problem}")
    checked = load_and_check(args.program, overrides, travel(scene.spec.cmm))
    checked.show()
    if checked.program is None:
        raise UsageError("the program has errors")
    program = checked.program
    if not uses_machine(program.unit, program.procedures):
        raise UsageError(f"{args.program} never uses the machine: every trial would be the "
                         "same")
    store = None
    if args.store is not None:
        try:
            store = args.store.read_bytes()
        except OSError as exc:
            raise UsageError(f"--store {args.store}: cannot read it ({exc.strerror})") from None
    sources = {name: text for name, text in checked.sources.items()
               if not name.startswith("rotcal:")}
    job = Job(program.name, str(args.program), sources, scene.text, str(scene_path),
              tuple(args.sets), args.decimation, truth_map(program.name, scene), store)
    return job, scene


def _open_store(out: Path, job: Job) -> TrialStore:
    """The trials file in `out`: made (with `out`) if new, resumed if this simulation's."""
    path = out / TRIALS_FILE
    if out.exists() and not out.is_dir():
        raise UsageError(f"--out {out} is a file, not a folder")
    if out.is_dir() and not path.exists() and any(out.iterdir()):
        raise UsageError(f"--out {out} holds other files and no {TRIALS_FILE}; give a new "
                         "or empty folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UsageError(f"--out {out}: cannot make it ({exc.strerror})") from None
    return TrialStore(path, job.identity())


def _write_outputs(out: Path, job: Job, scene: Scene, trials: int,
                   results: Sequence[TrialResult]) -> None:
    stats = summarise(results)
    summary: dict[str, Any] = {
        "program": job.program, "program_file": job.root, "scene": job.scene_source,
        "decimation": job.decimation, "sets": list(job.sets), "trials": trials,
        "finished": sum(r.ok for r in results),
        "failed": [{"seed": r.seed, "exit_code": r.exit_code, "error": r.error}
                   for r in results if not r.ok],
        "draws": scene.spec.simulate.model_dump(mode="json", exclude={"truth"}),
        "truths": job.truths, "rotcal_version": rotcal.__version__,
        "values": {name: s.to_json() for name, s in stats.items()},
    }
    (out / "simulation.json").write_text(json.dumps(summary, indent=1) + "\n", "utf-8")
    (out / "simulation.html").write_text(simulation_page(summary, stats, results), "utf-8")


class _Progress:
    """Trials done, failed and the time left: one updating line on a terminal, else a
    line per trial."""

    def __init__(self, total: int, already: int, stream: TextIO | None) -> None:
        self.total, self.stream = total, stream
        self.done_count, self.failed = 0, 0
        self.already = already
        self.start = time.monotonic()
        self.tty = stream is not None and stream.isatty()

    def count(self, result: TrialResult) -> None:
        self.done_count += 1
        self.failed += not result.ok

    def __call__(self, result: TrialResult) -> None:
        self.count(result)
        if self.stream is None:
            return
        new = self.done_count - self.already
        rate = new / max(time.monotonic() - self.start, 1e-9)
        left = (self.total - self.done_count) / rate if rate > 0 else 0.0
        text = (f"trials {self.done_count}/{self.total} done, {self.failed} failed, "
                f"about {_duration(left)} left")
        self.stream.write(("\r\x1b[K" + text) if self.tty else text + "\n")
        self.stream.flush()

    def done(self) -> None:
        if self.tty and self.stream is not None:
            self.stream.write("\n")
            self.stream.flush()


def _duration(seconds: float) -> str:
    minutes, s = divmod(round(seconds), 60)
    hours, m = divmod(minutes, 60)
    return f"{hours} h {m} min" if hours else f"{m} min {s} s" if m else f"{s} s"
