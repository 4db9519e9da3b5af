"""Hypothesis profiles: `ci` (derandomized, no deadline, bounded) and `dev` (larger).

Select with HYPOTHESIS_PROFILE=ci|dev; the default is `dev` for a bare `pytest` and `ci` when
CI is set. `make test` selects `ci` unless told otherwise, so the README's command gives the
same examples on every machine.
"""

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "ci", derandomize=True, deadline=None, max_examples=40, print_blob=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.register_profile(
    "dev", deadline=None, max_examples=200, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci" if os.environ.get("CI") else "dev"))


@pytest.fixture(autouse=True)
def _private_calibration_store(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Every test gets its own calibration store, never the user's."""
    monkeypatch.setenv("ROTCAL_STORE", str(tmp_path / "calibrations.sqlite"))
