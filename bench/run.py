"""Run every bench/bench_*.py and write bench/results.json and bench/results.md.

Each module defines `run() -> list[Section]`. Usage: `python -m bench.run [NAME ...]`.
"""

from __future__ import annotations

import importlib
import json
import platform
import sys
import time
from pathlib import Path

from bench.common import Section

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


def main(argv: list[str]) -> int:
    names = argv or sorted(p.stem for p in HERE.glob("bench_*.py"))
    sections: list[Section] = []
    for name in names:
        module = importlib.import_module(f"bench.{name}")
        t0 = time.perf_counter()
        got = module.run()
        print(f"{name}: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
        sections.extend(got)
    meta = {
        "date": time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()),
        "machine": f"{platform.machine()}, {platform.python_implementation()} "
                   f"{platform.python_version()}",
        "benchmarks": ", ".join(names),
    }
    (HERE / "results.json").write_text(
        json.dumps({"meta": meta, "sections": [s.to_json() for s in sections]}, indent=2) + "\n"
    )
    (HERE / "results.md").write_text(to_markdown(sections, meta))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
