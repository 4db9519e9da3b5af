"""Run bench/bench_*.py and write bench/results.json and bench/results.md.

Each module defines `run() -> list[Section]`. Usage: `python -m bench.run [NAME ...]`: with
names, only those benchmarks run and their figures replace theirs in the results files, the
others' figures are kept (each module's entry says when it was measured).
"""

from __future__ import annotations

import importlib
import json
import os
import platform
import sys
import time
from pathlib import Path
from typing import Any

from bench.common import Row, Section

HERE = Path(__file__).resolve().parent


def _fmt(value: float | None) -> str:
    if value is None:
        return "–"
    return f"{value:.4g}"


def to_markdown(sections: list[Section], meta: dict[str, str]) -> str:
    lines = ["# Benchmark results", ""]
    lines += [f"- {k}: {v}" for k, v in meta.items()]
    for s in sections:
        lines += ["", f"## {s.title}", "", "| metric | ours | baseline | unit | target | met |",
                  "|---|---|---|---|---|---|"]
        for r in s.rows:
            met = "" if r.met is None else ("yes" if r.met else "**no**")
            lines.append(f"| {r.metric} | {_fmt(r.ours)} | {_fmt(r.baseline)} | {r.unit} "
                         f"| {r.target} | {met} |")
        lines += [""] + [f"- {n}" for n in s.notes]
    return "\n".join(lines) + "\n"


def load_previous() -> dict[str, Any]:
    try:
        data = json.loads((HERE / "results.json").read_text("utf-8"))
        modules: dict[str, Any] = data["modules"]
        return modules
    except (OSError, ValueError, KeyError, TypeError):
        return {}


def main(argv: list[str]) -> int:
    names = argv or sorted(p.stem for p in HERE.glob("bench_*.py"))
    measured: dict[str, Any] = {}
    for name in names:
        module = importlib.import_module(f"bench.{name}")
        t0 = time.perf_counter()
        got = module.run()
        seconds = time.perf_counter() - t0
        print(f"{name}: {seconds:.1f} s", file=sys.stderr)
        measured[name] = {"measured": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
                          "seconds": round(seconds, 1), "sections": [s.to_json() for s in got]}
    # read what is there only now: a benchmark of another module that finished meanwhile stays
    write_results(load_previous() | measured)
    return 0


def write_results(modules: dict[str, Any]) -> None:
    """bench/results.json and bench/results.md from every module's entry."""
    meta = {
        "machine": f"{platform.machine()}, {platform.python_implementation()} "
                   f"{platform.python_version()}, {os.cpu_count()} cores",
        "benchmarks": ", ".join(f"{n} ({m['measured']})" for n, m in sorted(modules.items())),
    }
    (HERE / "results.json").write_text(
        json.dumps({"meta": meta, "modules": modules}, indent=2, ensure_ascii=False) + "\n")
    sections = [section_of(s) for _, m in sorted(modules.items()) for s in m["sections"]]
    (HERE / "results.md").write_text(to_markdown(sections, meta))


def section_of(data: Any) -> Section:
    return Section(str(data["title"]), [Row(**r) for r in data["rows"]],
                   list(data.get("notes", [])))


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
