from pathlib import Path

import pytest

from tests.report.records import aborted_record, budget_record, calibration_record


@pytest.fixture(scope="session")
def calibration_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("calibration")
    return calibration_record(folder / "run", folder / "store.sqlite")


@pytest.fixture(scope="session")
def aborted_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("aborted")
    return aborted_record(folder, folder / "store.sqlite")


@pytest.fixture(scope="session")
def budget_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("budget")
    return budget_record(folder / "run", folder / "store.sqlite")
