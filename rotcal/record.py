"""The run record: `journal.jsonl` as it happens, `result.json` at the end, captured images.

The journal is one JSON object per line, flushed as each is written, so an abort loses
nothing. `result.json` is written atomically (a temporary file, then a rename), with the
contract of the conventions: status, values, checks, calibration, provenance.
"""

from __future__ import annotations

import contextlib
import json
import math
import os
import tempfile
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.ast import Span
from rotcal.diagnostics import call_chain
from rotcal.pngbits import with_significant_bits
from rotcal.uncertainty import Combined, Component, MonteCarlo
from rotcal.units import (
    Dimension,
    DimensionError,
    Quantity,
    display_unit,
    lookup_unit,
    suffix_unit,
)
from rotcal.values import Record, Value, Vector
from rotcal.vision.types import Region


def shown_unit(name: str | None, dim: Dimension, written: str | None = None) -> tuple[str, float]:
    """The unit a value named `name` is shown in and that unit's size in base units.

    The name's unit suffix decides (`gap_um`); else `written`, the unit the program wrote
    the figures in (a check's tolerance: `± 10 um`); else the dimension's display unit. A
    unit of another dimension than the value's is passed over.
    """
    for unit in (suffix_unit(name) if name else None, written):
        if unit is not None and _unit_dimension(unit) == dim:
            return unit.replace("μ", "µ").replace("um", "µm"), lookup_unit(unit).factor
    return display_unit(dim), dim.display_factor()


def _unit_dimension(unit: str) -> Dimension | None:
    try:
        return lookup_unit(unit).dimension
    except DimensionError:
        return None


def value_json(value: Value, name: str | None = None) -> dict[str, Any]:
    """A value as the run record holds it: `{"value": ..., "unit": ...}`."""
    if isinstance(value, Quantity):
        unit, factor = shown_unit(name, value.dim)
        return {"value": value.value / factor, "unit": unit}
    if isinstance(value, Vector):
        unit, factor = shown_unit(name, value.dim)
        return {"value": [v / factor for v in value.values], "unit": unit}
    if isinstance(value, tuple):
        items = [value_json(v, name) for v in value]
        units = {i.get("unit") for i in items}
        if len(units) == 1 and all(not isinstance(i["value"], dict) for i in items):
            return {"value": [i["value"] for i in items], "unit": units.pop()}
        return {"value": items, "unit": None}
    if isinstance(value, Record):
        return {"value": {k: value_json(v, k) for k, v in value.fields.items()},
                "unit": None, "kind": value.kind}
    if isinstance(value, Region):
        return {"value": [value.u0, value.v0, value.u1, value.v1], "unit": "px"}
    return {"value": value, "unit": None}


def call_chain_text(called_from: Sequence[Mapping[str, Any]]) -> str:
    """A record's `called_from` (innermost call first) in words: `in P, called from
    FILE:LINE:COL in Q, called from FILE:LINE:COL`; "" in the main program."""
    calls = [(str(c.get("procedure")), Span(file=str(c.get("file")), line=int(c.get("line", 0)),
                                            column=int(c.get("column", 0))))
             for c in reversed(called_from)]
    return call_chain(calls)


def write_json_atomic(path: Path, data: Any) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as f:
            json.dump(data, f, indent=2, ensure_ascii=False, allow_nan=False)
            f.write("\n")
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def budget_table(name: str, description: str | None, components: Sequence[Component],
                 inputs: Mapping[str, Dimension], output: Dimension, combined: Combined,
                 mc: MonteCarlo | None) -> dict[str, Any]:
    """A budget as the run record (and the report) shows it: one row a component."""
    unit, factor = shown_unit(name, output)
    rows = []
    for c in components:
        in_unit, in_factor = shown_unit(name, inputs[c.name])
        sens_dim = output / inputs[c.name]
        sens_unit, sens_factor = shown_unit(None, sens_dim)
        rows.append({
            "component": c.name, "type": c.kind, "distribution": c.distribution,
            "value": c.value / in_factor, "n": c.n, "u": c.u / in_factor, "input_unit": in_unit,
            "sensitivity": c.sensitivity / sens_factor, "sensitivity_unit": sens_unit,
            "contribution": c.contribution / factor,
        })
    table: dict[str, Any] = {"name": name, "description": description, "unit": unit,
                             "components": rows, "uc": combined.uc / factor, "k": combined.k,
                             "U": combined.U / factor}
    if mc is not None:
        table["monte_carlo"] = {"trials": mc.trials, "seed": mc.seed, "u": mc.u / factor,
                                "low": mc.low / factor, "high": mc.high / factor,
                                "coverage": 0.95}
    return table


SIMPLE_ACCEPTANCE = "simple acceptance"
GUARDED_ACCEPTANCE = "guarded acceptance"


def decide(value: float, lower: float, upper: float, guard: float | None) -> tuple[bool, str]:
    """A check's decision (passed, verdict), after ISO 14253-1 and JCGM 106.

    Simple acceptance (no guard): the value passes when it lies within its limits, the
    uncertainty of measurement left aside. Guarded acceptance by U: the value conforms when
    value ± U lies within the limits; when value ± U lies wholly outside them it does not
    conform; between, within U of a limit on either side, neither is proven, and the check
    is not passed (a supplier must prove conformance).
    """
    if guard is None:
        inside = lower <= value <= upper
        return inside, "pass" if inside else "fail"
    if lower + guard <= value <= upper - guard:
        return True, "conforms"
    if lower - guard <= value <= upper + guard:
        return False, "not proven"
    return False, "does not conform"


@dataclass
class CheckEntry:
    name: str
    value: float
    nominal: float | None
    lower: float
    upper: float
    unit: str
    passed: bool
    line: int
    rule: str  # SIMPLE_ACCEPTANCE or GUARDED_ACCEPTANCE
    guard: float | None  # the guard band U, in `unit`, for guarded acceptance
    verdict: str  # what `decide` says

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "value": self.value, "nominal": self.nominal,
                "lower": self.lower, "upper": self.upper, "unit": self.unit,
                "passed": self.passed, "rule": self.rule, "guard": self.guard,
                "verdict": self.verdict, "line": self.line}


def uncertainty_json(expanded: Quantity, k: float | None, budget: str | None, name: str,
                     written: str | None) -> dict[str, Any]:
    """A reported value's expanded uncertainty U as the record holds it, with its coverage
    factor k (None when the program gave U as a plain quantity, so k is not known) and the
    budget it came from. Shown in the unit it was written in (`± length_um`: µm), else the
    value's own."""
    unit, factor = (shown_unit(None, expanded.dim, written) if written is not None
                    else shown_unit(name, expanded.dim))
    return {"U": expanded.value / factor, "k": k, "unit": unit, "budget": budget}


class RecordError(OSError):
    """A file of the run record could not be written (a full disk, a removed folder)."""


SAVED_PNG = (cv2.IMWRITE_PNG_COMPRESSION, 0, cv2.IMWRITE_PNG_FILTER, cv2.IMWRITE_PNG_FILTER_NONE)
"""How a saved frame is encoded: lossless PNG, its pixels stored, not deflated. A camera
frame's noise leaves zlib about a third to take (a 12-bit 2048 × 1536 frame: 3.9 MB at
OpenCV's fastest level, 6.3 MB stored), and deflating it cost 90 ms a frame, 0.5 s of the
5.8 s `calibrate_axis` spent in all; stored, 13 ms, and it decodes in 9 ms, not 44 ms."""

KEPT_FRAMES_BYTES = 128 * 2**20
"""At most this many bytes of saved images' pixels a record keeps in memory (`frames`), for
the run's report: it need not decode what the run has just encoded (0.05–0.1 s a full
frame). The images saved beyond it the report reads from their files."""


class RunRecord:
    """Everything a run leaves behind, in `out_dir`; and, for the report written at the
    run's end, the pixels of the images it saved (`frames`, by their name in the record,
    up to KEPT_FRAMES_BYTES: the same pixels as their lossless files)."""

    def __init__(self, out_dir: Path, provenance: Mapping[str, Any]) -> None:
        self.out_dir = out_dir
        self.out_dir.mkdir(parents=True, exist_ok=True)
        (self.out_dir / "images").mkdir(exist_ok=True)
        self.provenance = dict(provenance)
        self.values: dict[str, dict[str, Any]] = {}
        self.checks: list[CheckEntry] = []
        self.calibration: dict[str, Any] | None = None
        self.budgets: list[dict[str, Any]] = []
        self.images = 0
        self.frames: dict[str, npt.NDArray[np.integer[Any]]] = {}
        self._kept_bytes = 0
        self.started = time.time()
        self._journal = open(self.out_dir / "journal.jsonl", "w", encoding="utf-8")  # noqa: SIM115

    def journal(self, event: str, **fields: Any) -> None:
        """One line, flushed at once; a failed write raises RecordError."""
        entry = {"t_s": round(time.time() - self.started, 6), "event": event, **fields}
        try:
            line = json.dumps(entry, ensure_ascii=False, default=str, allow_nan=False)
        except ValueError:  # a number JSON cannot hold: written as null, the line stays JSON
            line = json.dumps(_finite(entry), ensure_ascii=False, default=str)
        try:
            self._journal.write(line + "\n")
            self._journal.flush()
        except (OSError, ValueError) as exc:  # ValueError: written after a failure closed it
            raise RecordError(f"cannot write {self.out_dir / 'journal.jsonl'}: {exc}") from None

    def save_image(self, pixels: npt.NDArray[np.integer[Any]], bit_depth: int) -> str:
        """The frame as a PNG of its own pixels, unscaled, whose sBIT chunk states the
        `bit_depth` the camera gave (docs/report.md, "Saved images")."""
        self.images += 1
        relative = f"images/capture_{self.images:04d}.png"
        try:
            encoded, data = cv2.imencode(".png", pixels, SAVED_PNG)
        except cv2.error as exc:
            raise RecordError(f"cannot write {self.out_dir / relative}: {exc}") from None
        if not encoded:
            raise RecordError(f"cannot write {self.out_dir / relative}")
        try:
            (self.out_dir / relative).write_bytes(with_significant_bits(data.tobytes(),
                                                                        bit_depth))
        except OSError as exc:
            raise RecordError(f"cannot write {self.out_dir / relative}: {exc}") from None
        if pixels.ndim == 2 and self._kept_bytes + pixels.nbytes <= KEPT_FRAMES_BYTES:
            self.frames[relative] = pixels.copy()  # a copy: what the file holds, whatever
            self._kept_bytes += pixels.nbytes  # the caller does with its array later
        return relative

    def report(self, name: str, value: Value, description: str | None = None,
               uncertainty: Mapping[str, Any] | None = None) -> None:
        """A reported value, its description and its uncertainty (None: none was stated)."""
        self.values[name] = {**value_json(value, name), "description": description,
                             "uncertainty": None if uncertainty is None else dict(uncertainty)}

    def check(self, entry: CheckEntry) -> None:
        self.checks.append(entry)

    @property
    def result_path(self) -> Path:
        return self.out_dir / "result.json"

    def result(self, status: str, *, error: Mapping[str, Any] | None = None,
               extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """What result.json says of the run as it stands."""
        self.provenance["end_time"] = _iso(time.time())
        self.provenance.setdefault("start_time", _iso(self.started))
        result: dict[str, Any] = {"status": status}
        if error is not None:
            result["error"] = dict(error)
        result["values"] = self.values
        result["checks"] = [c.to_json() for c in self.checks]
        if self.calibration is not None:
            result["calibration"] = self.calibration
        if self.budgets:
            result["budgets"] = self.budgets
        result.update(extra or {})
        result["provenance"] = self.provenance
        return result

    def write_result(self, status: str, *, error: Mapping[str, Any] | None = None,
                     extra: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Write result.json atomically (again, if the run's end changes what it says);
        a failed write raises RecordError and leaves any earlier result.json whole."""
        result = self.result(status, error=error, extra=extra)
        try:
            write_json_atomic(self.result_path, result)
        except OSError as exc:
            raise RecordError(f"cannot write {self.result_path}: {exc.strerror or exc}") from None
        except ValueError as exc:  # a number JSON cannot hold (not finite): never half-written
            raise RecordError(f"cannot write {self.result_path}: {exc}") from None
        return result

    def close(self) -> None:
        """Close the journal; its lines were flushed as written, so a failing disk loses
        none of them here."""
        with contextlib.suppress(OSError):
            self._journal.close()


def _finite(data: Any) -> Any:
    """`data` with every number that is not finite (inf, nan) as None."""
    if isinstance(data, float):
        return data if math.isfinite(data) else None
    if isinstance(data, dict):
        return {k: _finite(v) for k, v in data.items()}
    if isinstance(data, list | tuple):
        return [_finite(v) for v in data]
    return data


def _iso(t: float) -> str:
    return time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(t))
