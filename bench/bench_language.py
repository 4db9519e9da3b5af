"""Parse and check a generated 10,000-line program (target: under 1 s together)."""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from bench.common import Row, Section
from rotcal.check import check
from rotcal.loader import load_program
from rotcal.syntax import parse

LINES = 10_000


def generate(lines: int = LINES) -> str:
    """A program of `lines` lines mixing every statement kind, valid and warning-free."""
    out = ['program "generated"', 'param L = 20 mm "block thickness"',
           "procedure half(a, b)", "    return (a + b) / 2", "end", "total = 0 mm",
           "lengths = []"]
    i = 0
    while len(out) + 14 + 3 <= lines:
        i += 1
        out += [
            f"# block {i}",
            f"move X to {100 + i % 300} mm, Y by 0.5 mm",
            "rotate table to 180 deg",
            f"x{i} = half(L, {i % 7} mm) + 2 um * {i}",
            f"append lengths x{i}",
            f"if x{i} > 12 mm and not x{i} > 1 m",
            f"    total = total + x{i} / 1000",
            "else",
            "    lock X",
            "    unlock X",
            "end",
            f"repeat 2 as j{i}",
            f"    total = total + j{i} * 1 um",
            "end",
        ]
    out += ["m = mean(lengths)", "report total, m", "check total within 1 m ± 1 m"]
    out = out[:-3] + ["# padding"] * (lines - len(out)) + out[-3:]
    return "\n".join(out) + "\n"


def run() -> list[Section]:
    text = generate()
    n_lines = text.count("\n")
    parse(text, "warm-up")  # builds the parser once, as a long-lived process would
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "generated.mprog"
        path.write_text(text, encoding="utf-8")
        best_parse = best_total = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            loaded = load_program(path, path.name)
            t1 = time.perf_counter()
            assert loaded.unit is not None
            result = check(loaded.unit)
            t2 = time.perf_counter()
            assert result.program is not None, result.errors[:3]
            best_parse, best_total = min(best_parse, t1 - t0), min(best_total, t2 - t0)
    section = Section("Language: parse and check", notes=[
        f"A generated program of {n_lines} lines, every statement kind; best of 3 runs, "
        "grammar already built (a one-time ~0.2 s per process)."])
    section.rows += [
        Row("parse 10,000 lines", best_parse, "s"),
        Row("parse + check 10,000 lines", best_total, "s", target="< 1 s",
            met=best_total < 1.0),
    ]
    return [section]
