"""verify_gauge_block.mprog's verdict: each length within the CMM's MPE_E and within its U.

On the shipped scenes after calibrate_axis.mprog, on a 4× decimated sensor (512 × 384 px:
the focus scatters about 1.3 µm per length there, against 0.23 µm at full resolution, where
the default scene's lengths are within +0.37 to +1.21 µm; docs/calibration.md). So here the
MPE_E check may fail on a length (one of the ten does at 4×), while every length stays within
its U, whose type A part is that scatter. The bench restates the verdict outside the program
(GaugeCriteria); these tests hold the two to the same answers.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import pytest

from tests.programs.scene_draw import (
    CALIBRATE,
    GAUGE_NOMINAL_MM,
    PROGRAMS,
    UM_PER_MM,
    VERIFY,
    GaugeCriteria,
    Run,
    run_program,
)

DECIMATION = 4
SCENES = PROGRAMS / "scenes"
MPE_E_80_MM_UM = 2.74  # (2.5 + 3·80/1000) µm


@pytest.fixture(scope="module")
def store(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The default scene's axis, calibrated once for this module's runs."""
    work = tmp_path_factory.mktemp("gauge")
    cal = run_program(CALIBRATE, SCENES / "calibrate_axis.toml", work / "cal",
                      work / "cal.sqlite", decimation=DECIMATION)
    assert cal.exit_code == 0, cal.result.get("error")
    return work / "cal.sqlite"


def _verify(store: Path, out: Path, *sets: str) -> Run:
    run = run_program(VERIFY, SCENES / "verify_gauge_block.toml", out, store, list(sets),
                      decimation=DECIMATION)
    assert run.result["status"] == "completed", run.result.get("error")
    return run


def _checks(run: Run, name: str) -> list[dict[str, Any]]:
    return [c for c in run.result["checks"] if c["name"] == name]


def _judged_by_its_limits(check: dict[str, Any]) -> bool:
    within = float(check["lower"]) <= float(check["value"]) <= float(check["upper"])
    return bool(check["passed"]) == within


def test_each_length_is_judged_by_both_criteria(store: Path, tmp_path: Path) -> None:
    """The shipped program, no flags: ten lengths, each with its MPE_E check and its En
    check in the record; every length within its U; the exit status follows the checks."""
    run = _verify(store, tmp_path / "verify")
    lengths = run.value("lengths")
    u_um = run.value("U_um")
    assert len(lengths) == 10
    errors, normalised = _checks(run, "E_um"), _checks(run, "En")
    assert len(errors) == len(normalised) == 10
    for length, e, en in zip(lengths, errors, normalised, strict=True):
        assert e["value"] == pytest.approx(UM_PER_MM * (length - GAUGE_NOMINAL_MM), abs=1e-9)
        assert (e["unit"], e["nominal"], e["lower"], e["upper"]) == (
            "µm", 0.0, pytest.approx(-MPE_E_80_MM_UM), pytest.approx(MPE_E_80_MM_UM))
        assert en["value"] == pytest.approx(e["value"] / u_um, rel=1e-12)
        assert (en["unit"], en["lower"], en["upper"]) == ("1", -1.0, 1.0)
        assert _judged_by_its_limits(e) and _judged_by_its_limits(en)
        assert en["passed"], f"a length beyond its U: E {e['value']:+.2f} µm, U {u_um:.2f} µm"
    assert run.value("mpe_E_um") == pytest.approx(MPE_E_80_MM_UM)
    assert run.exit_code == (0 if all(c["passed"] for c in errors) else 4)
    assert math.isclose(run.value("mean_mm"), sum(lengths) / len(lengths), rel_tol=1e-12)
    # the bench's restatement (GaugeCriteria): the program's U from the lengths alone, and
    # each length's two verdicts
    criteria = GaugeCriteria.of_program()
    assert criteria.expanded_um(lengths) == pytest.approx(u_um, rel=1e-9)
    assert criteria.mpe_e_um == pytest.approx(MPE_E_80_MM_UM, rel=1e-12)
    for e, en in zip(errors, normalised, strict=True):
        assert criteria.verdict(e["value"], u_um) == (e["passed"], en["passed"])


def test_a_gauge_10_um_off_its_certificate_fails_both_criteria(
        store: Path, tmp_path: Path) -> None:
    """The certificate says 80.010 mm for the 80 mm block: every error is about −10 µm
    (the lengths scatter by about 1.3 µm here), beyond MPE_E (2.75 µm at 80.01 mm) and
    beyond U (about 4 µm here). Exit 4."""
    run = _verify(store, tmp_path / "verify", "repeats=3", "nominal=80.010mm")
    errors, normalised = _checks(run, "E_um"), _checks(run, "En")
    assert len(errors) == len(normalised) == 3
    assert all(e["value"] < -MPE_E_80_MM_UM and not e["passed"] for e in errors)
    assert all(en["value"] < -1 and not en["passed"] for en in normalised)
    assert run.exit_code == 4


def test_a_smaller_mpe_fails_a_length_its_uncertainty_explains(
        store: Path, tmp_path: Path) -> None:
    """The two criteria are separate: a CMM specified to 0.1 µm fails lengths whose error
    its own budget's U still covers."""
    run = _verify(store, tmp_path / "verify", "repeats=3", "mpe_a=0.1um", "mpe_b=0um")
    errors, normalised = _checks(run, "E_um"), _checks(run, "En")
    assert all(e["upper"] == pytest.approx(0.1) and _judged_by_its_limits(e) for e in errors)
    failed = [e for e in errors if not e["passed"]]
    assert failed, [e["value"] for e in errors]
    assert all(abs(e["value"]) > 0.1 for e in failed)
    assert all(en["passed"] for en in normalised)
    assert run.exit_code == 4
