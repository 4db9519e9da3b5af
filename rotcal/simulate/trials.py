"""One trial: seed → drawn scene → the program run, unchanged, on the virtual machine →
its reported values beside the trial's truth.

A worker is readied once (`prepare`): the job kept, its scene parsed. Each trial then
runs through the function `rotcal run` itself uses (`rotcal.cli.run.run_program`, in this
process, its console output kept aside), in a temporary folder of its own: the program's
files written there from the job, the drawn scene, the run record and a calibration store.
It returns a `TrialResult` built from the run's `result.json`. The truth is read from a
virtual machine built on the same drawn scene, after the run: the program never sees it.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import math
import os
import tempfile
import threading
import time
from collections.abc import Iterator, Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

from rotcal.cli import build_parser
from rotcal.drivers.virtual.machine import Truth, VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import Scene, SceneError, parse_scene
from rotcal.simulate.draws import draw_scene
from rotcal.simulate.truths import TruthError, resolved, target_for, truth_mm
from rotcal.units import DimensionError, lookup_unit

DONE_EXIT_CODES = (0, 4)  # done (a failed check is a result, not a failed trial)
AXES = "XYZ"


@dataclass(frozen=True)
class Job:
    """What every trial of one simulation shares; sent to each worker once."""

    program: str  # the program's name (its `program` line)
    root: str  # the program file's name, as given on the command line
    sources: dict[str, str]  # the program's files by name (`rotcal:lib/…` ones left out)
    scene_text: str
    scene_source: str  # the scene file's name, for messages
    sets: tuple[str, ...]  # `--set NAME=VALUE` as given
    decimation: int
    truths: dict[str, str]  # value name (or pattern) → truth target (truths.py)
    store: bytes | None = None  # a calibration store each trial starts from

    def identity(self) -> dict[str, Any]:
        """What makes two runs of `rotcal simulate` the same simulation (store.py)."""
        return {"program": self.program, "sources": self.sources,
                "scene": self.scene_text, "sets": list(self.sets),
                "decimation": self.decimation, "truths": self.truths,
                "store": None if self.store is None else hashlib.sha256(self.store).hexdigest()}


@dataclass
class TrialResult:
    """What one trial left, JSON-ready; `ok` false when it did not finish."""

    seed: int
    ok: bool
    exit_code: int
    error: str | None = None
    values: dict[str, float] = field(default_factory=dict)
    units: dict[str, str | None] = field(default_factory=dict)
    budget_uc: dict[str, float] = field(default_factory=dict)  # in the value's unit
    truths: dict[str, float] = field(default_factory=dict)  # in the value's unit
    sources: dict[str, float] = field(default_factory=dict)
    failed_checks: list[str] = field(default_factory=list)
    wall_s: float = 0.0
    machine_time_s: float = 0.0

    def to_json(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_json(cls, data: Mapping[str, Any]) -> TrialResult:
        return cls(**data)


@dataclass(frozen=True)
class _Worker:
    job: Job
    scene: Scene


_WORKER: dict[str, _Worker] = {}
_ONE_AT_A_TIME = threading.Lock()  # the run's console and shutdown state are per process


def prepare(job: Job) -> None:
    """Ready this process for `job`'s trials: the job kept, its scene parsed once."""
    _WORKER["job"] = _Worker(job, parse_scene(job.scene_text, job.scene_source))


def write_sources(job: Job, folder: Path) -> Path:
    """The program's files under `folder`, laid out as they were relative to one another
    (includes name files by relative path); the root program's path there."""
    names = [Path(n) for n in job.sources]
    common = Path(os.path.commonpath([n.resolve().parent for n in names]))
    for name, text in job.sources.items():
        path = folder / Path(name).resolve().relative_to(common)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return folder / Path(job.root).resolve().relative_to(common)


def run_trial(seed: int) -> TrialResult:
    """Trial `seed` of the job this process was readied for."""
    worker = _WORKER.get("job")
    if worker is None:
        raise RuntimeError("this worker was not readied for a simulation (prepare)")
    with _ONE_AT_A_TIME, tempfile.TemporaryDirectory(prefix="rotcal-trial-") as d:
        start = time.perf_counter()
        result = _trial(worker, seed, Path(d))
        result.wall_s = time.perf_counter() - start
        return result


def _trial(worker: _Worker, seed: int, folder: Path) -> TrialResult:
    """Trial `seed` in `folder`: the program's files (a few kB, written from memory), the
    drawn scene, the run record and the calibration store, all gone after."""
    job = worker.job
    program = write_sources(job, folder / "program")
    drawn = draw_scene(worker.scene, seed)
    try:
        scene = parse_scene(drawn.text, f"{job.scene_source} (trial {seed})")
    except SceneError as exc:
        return TrialResult(seed, False, 1, f"the drawn scene cannot be used: {exc}",
                           sources=drawn.sources)
    scene_path = folder / "scene.toml"
    scene_path.write_text(drawn.text, encoding="utf-8")
    store = folder / "calibrations.sqlite"
    if job.store is not None:
        store.write_bytes(job.store)
    out = folder / "run"
    code, console = _run(program, scene_path, out, store, job)
    record_file = out / "result.json"
    record: dict[str, Any] = (json.loads(record_file.read_text("utf-8"))
                              if record_file.is_file() else {})
    truth = reveal_truth(VirtualMachine(scene, decimation=job.decimation))
    result = TrialResult(seed, code in DONE_EXIT_CODES, code,
                         sources=dict(drawn.sources))
    if worker.scene.spec.simulate.machine:
        result.sources.update(machine_sources(scene, truth, job.decimation))
    if not result.ok:
        result.error = _error_text(record, console).replace(str(program), job.root)
        return result
    _fill_values(result, record, scene, truth, job.truths)
    result.failed_checks = [c["name"] for c in record.get("checks", []) if not c["passed"]]
    result.machine_time_s = float(record.get("provenance", {}).get("machine_time_s", 0.0))
    return result


def _run(program: Path, scene: Path, out: Path, store: Path, job: Job) -> tuple[int, str]:
    """`rotcal run` in this process: its exit code and what it printed."""
    argv = ["run", str(program), "--scene", str(scene), "--out", str(out), "--store",
            str(store), "--decimation", str(job.decimation), "--quiet"]
    for item in job.sets:
        argv += ["--set", item]
    console = io.StringIO()
    with contextlib.redirect_stdout(console), contextlib.redirect_stderr(console):
        try:
            args = build_parser(argv).parse_args(argv)
            code: int = args.func(args)
        except Exception as exc:  # a bug in a run: the trial fails with it, the others go on
            print(f"rotcal run: internal error ({type(exc).__name__}: {exc})")
            code = 70
    return code, console.getvalue()


def _error_text(record: Mapping[str, Any], console: str) -> str:
    """The run's error in its `FILE:LINE:COL: message` form, else its console's last lines."""
    error = record.get("error")
    if isinstance(error, Mapping):
        text = f"{error['file']}:{error['line']}:{error['column']}: {error['message']}"
    else:
        text = "\n".join(console.strip().splitlines()[-3:]) or "no message"
    return text


def machine_sources(scene: Scene, truth: Truth, decimation: int) -> dict[str, float]:
    """The drawn machine's own errors (where each trial draws a new machine): each scale's
    linear error, the pixel size's departure from nominal, the camera's roll."""
    nominal_mm = scene.spec.camera.pixel_size * decimation
    sources = {f"scale.{a}_ppm": truth.scales[a].linear_ppm for a in AXES}
    sources["pixel_size_ppm"] = (truth.pixel_mm / nominal_mm - 1.0) * 1e6
    sources["camera_roll_deg"] = math.degrees(truth.roll_rad)
    return sources


def _fill_values(result: TrialResult, record: Mapping[str, Any], scene: Scene, truth: Truth,
                 truths: Mapping[str, str]) -> None:
    """Each reported number (vectors, lists and records taken apart), its budget's uc and
    its truth, both in the value's unit."""
    for name, entry in record.get("values", {}).items():
        for leaf in _leaves(name, entry):
            result.values[leaf.name] = leaf.number
            result.units[leaf.name] = leaf.unit
            target = target_for(leaf.name, truths)
            target = None if target is None else resolved(target, leaf.fields)
            factor = None if target is None or leaf.unit is None else _factor("mm", leaf.unit)
            if target is not None and factor is not None:
                with contextlib.suppress(TruthError):  # a record naming no hole of the scene
                    result.truths[leaf.name] = truth_mm(target, scene, truth) * factor
        unit = entry.get("unit") if isinstance(entry.get("unit"), str) else None
        uc = _budget_uc(entry.get("uncertainty"), unit)
        if uc is not None and name in result.values:
            result.budget_uc[name] = uc


class _Leaf(NamedTuple):
    name: str  # `holes[0].position[2]`
    number: float
    unit: str | None
    fields: Mapping[str, str]  # the text fields of the record it lies in (truths' `{FIELD}`)


def _leaves(name: str, value: Any, unit: str | None = None,
            fields: Mapping[str, str] | None = None) -> Iterator[_Leaf]:
    """Each number of a reported value: a vector's or a list's items by index, a record's
    fields by name; an entry `{"value", "unit"}` (a value, a record's field, a list's
    record) with its own unit."""
    fields = {} if fields is None else fields
    if _is_entry(value):
        own = value["unit"] if isinstance(value["unit"], str) else None
        yield from _leaves(name, value["value"], own, fields)
    elif isinstance(value, bool) or value is None or isinstance(value, str):
        return
    elif isinstance(value, int | float):
        yield _Leaf(name, float(value), unit, fields)
    elif isinstance(value, list):
        for i, item in enumerate(value):
            yield from _leaves(f"{name}[{i}]", item, unit, fields)
    elif isinstance(value, Mapping):
        texts = {k: v for k, v in ((k, v["value"] if _is_entry(v) else v)
                                   for k, v in value.items()) if isinstance(v, str)}
        for key, item in value.items():
            yield from _leaves(f"{name}.{key}", item, unit, texts or fields)


def _is_entry(value: Any) -> bool:
    return isinstance(value, Mapping) and "value" in value and "unit" in value


def _factor(from_unit: str, to_unit: str) -> float | None:
    """How many `to_unit` one `from_unit` is; None across dimensions or for no unit."""
    try:
        a, b = lookup_unit(from_unit), lookup_unit(to_unit)
    except DimensionError:
        return None
    return a.factor / b.factor if a.dimension == b.dimension else None


def _budget_uc(uncertainty: Any, unit: str | None) -> float | None:
    """The combined standard uncertainty the program's budget gives (U / k), in `unit`."""
    if not isinstance(uncertainty, Mapping) or unit is None:
        return None
    factor = _factor(str(uncertainty.get("unit")), unit)
    U, k = uncertainty.get("U"), uncertainty.get("k")
    if factor is None or not isinstance(U, int | float) or not isinstance(k, int | float) or k <= 0:
        return None
    return float(U) / float(k) * factor
