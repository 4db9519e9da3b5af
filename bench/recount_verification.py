"""The verification's verdict rows, recounted from a stored bench_calibration run, no rerun.

`python -m bench.recount_verification` adds them to a run in bench/results.json that
predates them (the live bench counts them itself, and keeps each scene's lengths and U in
bench_calibration.RAW_FILE). Such a run, like that of 2026-12-17 09:29 UTC, kept only what
its section shows: the lengths (to 0.01 µm) of the scenes it listed, and, by the listing
rule (`bench_calibration.listed`), that every length of the other scenes lay within ±2 µm.
Those are counted at that bound: a length with |E| ≤ 2 µm is within MPE_E (2.74 µm), and its
U is at least the budget's U for lengths that do not scatter, so |E|/U is at most 2 µm over
that. If the bound did not decide a criterion, the recount stops rather than guess. The
counting is the live bench's (`count_verdicts`, `verdict_rows`, `GaugeCriteria`).

The rows go where the live bench puts them, and a note says when and from what they were
counted; a section that already has them is left alone.
"""

from __future__ import annotations

import re
import time
from collections.abc import Sequence
from dataclasses import asdict
from typing import Any

from bench.bench_calibration import (
    LENGTHS_PER_SCENE,
    VERDICT_AFTER,
    VERIFY_SCENES,
    WITHIN_UM,
    count_verdicts,
    verdict_rows,
)
from bench.run import load_previous, write_results
from tests.programs.scene_draw import GAUGE_NOMINAL_MM, UM_PER_MM, GaugeCriteria

MODULE = "bench_calibration"
LISTED = re.compile(r"^scene (?P<index>\d+) \(seed \d+\): .*: lengths − 80 mm \(µm\) "
                    r"(?P<errors>[-+0-9., ]+); ")
NOT_VERIFIED = "not verified: "

Scenes = list[tuple[Sequence[float], float]]


def _from_notes(criteria: GaugeCriteria, notes: Sequence[str]) -> tuple[Scenes, str]:
    """The listed scenes from their noted lengths; the others at their bound."""
    scenes: Scenes = []
    for note in notes:
        match = LISTED.match(note)
        if match:
            errors_um = [float(e) for e in match["errors"].split(",")]
            lengths_mm = [GAUGE_NOMINAL_MM + e / UM_PER_MM for e in errors_um]
            scenes.append((errors_um, criteria.expanded_um(lengths_mm)))
    verified = VERIFY_SCENES - sum(1 for n in notes if n.startswith(NOT_VERIFIED))
    unlisted = verified - len(scenes)
    least_u_um = criteria.expanded_um([GAUGE_NOMINAL_MM] * LENGTHS_PER_SCENE)
    if criteria.verdict(WITHIN_UM, least_u_um) != (True, True):
        raise SystemExit(f"the ±{WITHIN_UM:g} µm bound does not decide the verdict; rerun "
                         "the bench")
    scenes += [([WITHIN_UM] * LENGTHS_PER_SCENE, least_u_um)] * unlisted
    how = (f"{len(scenes) - unlisted} listed scenes from their noted lengths (to 0.01 µm), U "
           f"from the program's budget on them; the other {unlisted}, whose lengths the run "
           f"did not keep, at their bound: every length within ±{WITHIN_UM:g} µm (hence within"
           f" MPE_E {criteria.mpe_e_um:.3g} µm) and U at least {least_u_um:.2f} µm (the "
           f"budget with no scatter), so |E|/U ≤ {WITHIN_UM / least_u_um:.2f}")
    return scenes, how


def recount(entry: dict[str, Any], criteria: GaugeCriteria) -> bool:
    """Add the verdict rows to the stored verification section, in place; False when it
    has them already."""
    section = next(s for s in entry["sections"] if s["title"].startswith("Verification:"))
    scenes, how = _from_notes(criteria, section["notes"])
    rows = verdict_rows(criteria, count_verdicts(criteria, scenes))
    if any(r["metric"] == rows[0].metric for r in section["rows"]):
        return False
    after = next(i for i, r in enumerate(section["rows"]) if r["metric"] == VERDICT_AFTER) + 1
    section["rows"][after:after] = [asdict(r) for r in rows]
    today = time.strftime("%Y-%m-%d", time.gmtime())
    section["notes"].append(f"The verdict's rows (lengths within ±{WITHIN_UM:g} µm, within "
                            f"MPE_E, with E/U within ±1) were counted on {today} from the stored "
                            f"run of {entry['measured']}, not rerun: {how}.")
    return True


def main() -> int:
    modules = load_previous()
    if not recount(modules[MODULE], GaugeCriteria.of_program()):
        print("the stored verification section has its verdict rows already")
        return 0
    write_results(modules)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
