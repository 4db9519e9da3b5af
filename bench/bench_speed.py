"""CPU time against simulated machine time, per shipped program (issue 20).

Each program of programs/ runs once, `rotcal run` in a process of its own on its default
scene at full resolution, one calibration store for them all. Its CPU time (user + system)
is the child's resource usage (RUSAGE_CHILDREN, before and after); its machine time is the
simulated time the record states (`provenance.machine_time_s` of result.json), both of the
same run. The ratio is the issue's figure: a tenth, or less, for calibrate_axis,
verify_gauge_block and measure_holes.

The programs run in an order in which each finds what it reads in the store: the pixel
size first, then the axis calibrations (the multi-angle one last: verify_axis_iso10360_3's
`calibration()`, the latest, is meant to be its), then the programs that use them.
Before them, one `rotcal check` of every program warms what a user's second run finds
ready: the compiled bytecode (kept under the bench's temporary folder, PYTHONPYCACHEPREFIX,
whatever PYTHONDONTWRITEBYTECODE says) and lark's cached grammar.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

from bench.common import Row, Section

ROOT = Path(__file__).resolve().parents[1]
PROGRAMS = ROOT / "programs"
ORDER = ("calibrate_pixel_size", "calibrate_axis_paper", "calibrate_axis",
         "calibrate_axis_multiangle", "verify_axis_iso10360_3", "verify_gauge_block",
         "measure_holes", "paper_table1")
"""Every program of programs/, in an order in which each finds the calibrations it reads."""
TARGETED = {"calibrate_axis", "verify_gauge_block", "measure_holes"}
TARGET_RATIO = 0.1  # CPU seconds per simulated machine second (issue 20)


@dataclass(frozen=True)
class Timed:
    """One run: its exit status, CPU time (s) and simulated machine time (s)."""

    status: int
    cpu_s: float
    machine_s: float
    outcome: str  # result.json's status, or why there is none

    @property
    def ratio(self) -> float | None:
        return self.cpu_s / self.machine_s if self.machine_s > 0 else None


def _children_cpu_s() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _environment(work: Path) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    env["PYTHONPYCACHEPREFIX"] = str(work / "bytecode")
    return env


def _rotcal(argv: list[str], env: dict[str, str]) -> int:
    done = subprocess.run([sys.executable, "-m", "rotcal", *argv], env=env, cwd=ROOT,
                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)
    return done.returncode


def _timed_run(program: str, work: Path, env: dict[str, str]) -> Timed:
    out = work / program
    before = _children_cpu_s()
    status = _rotcal(["run", str(PROGRAMS / f"{program}.mprog"), "--out", str(out), "--store",
                      str(work / "calibrations.sqlite"), "--quiet"], env)
    cpu_s = _children_cpu_s() - before
    try:
        result = json.loads((out / "result.json").read_text("utf-8"))
    except (OSError, ValueError):
        return Timed(status, cpu_s, 0.0, f"no result.json (exit status {status})")
    machine_s = float(result.get("provenance", {}).get("machine_time_s") or 0.0)
    return Timed(status, cpu_s, machine_s, str(result.get("status")))


def _rows(program: str, timed: Timed) -> list[Row]:
    note = f"{timed.outcome}, exit status {timed.status}"
    rows = [Row(f"{program}: CPU time", timed.cpu_s, "s", note=note),
            Row(f"{program}: machine time", timed.machine_s, "s")]
    ratio = timed.ratio
    if program in TARGETED:
        rows.append(Row(f"{program}: CPU / machine time", ratio, "s/s",
                        target=f"<= {TARGET_RATIO} (issue 20)",
                        met=ratio is not None and ratio <= TARGET_RATIO))
    else:
        rows.append(Row(f"{program}: CPU / machine time", ratio, "s/s",
                        note="" if ratio is not None else "no machine: no ratio"))
    return rows


def run() -> list[Section]:
    rows: list[Row] = []
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        env = _environment(work)
        _rotcal(["check", *(str(PROGRAMS / f"{p}.mprog") for p in ORDER)], env)  # warm
        for program in ORDER:
            rows += _rows(program, _timed_run(program, work, env))
    return [Section("CPU time per machine time, each shipped program run once (issue 20)",
                    rows, [
                        "one `rotcal run` per program in its own process, full resolution, "
                        "default scene; CPU = user + system time of that process "
                        "(RUSAGE_CHILDREN), machine time = provenance.machine_time_s of its "
                        "result.json",
                        f"order (each finds the calibrations it reads): {', '.join(ORDER)}",
                        "bytecode and lark's grammar cache warmed by one `rotcal check` "
                        "first; the machine is shared, so CPU time (not wall time) is the "
                        "figure",
                    ])]
