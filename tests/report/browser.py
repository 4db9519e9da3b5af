"""Opening a report in headless Chromium (Debian's `chromium`, installed by CI)."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import pytest

from tests.report.html_scan import scan

CHROMIUM = Path("/usr/bin/chromium")
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run",
         "--hide-scrollbars"]


def chromium() -> str:
    """The browser's path; a missing browser fails the test (CI installs it), never skips."""
    found = str(CHROMIUM) if CHROMIUM.exists() else shutil.which("chromium")
    if found is None:
        pytest.fail("chromium is not installed: run .ci/install-system-packages.sh (make test "
                    "does) — the report's browser test needs /usr/bin/chromium", pytrace=False)
    return found


def _run(args: list[str], profile: Path) -> subprocess.CompletedProcess[str]:
    command = [chromium(), *FLAGS, f"--user-data-dir={profile}", *args]
    done = subprocess.run(command, capture_output=True, text=True, timeout=120, check=False)
    assert done.returncode == 0, f"chromium failed ({done.returncode}): {done.stderr[-2000:]}"
    return done


def self_check(report: Path, profile: Path) -> dict[str, Any]:
    """What the report's own script found once the page had loaded."""
    done = _run(["--virtual-time-budget=5000", "--dump-dom", report.resolve().as_uri()], profile)
    element = scan(done.stdout).by_id("selfcheck")
    assert "data-result" in element.attrs, "the self-check script did not run"
    result: dict[str, Any] = json.loads(element.attrs["data-result"])
    return result


def screenshot(report: Path, png: Path, profile: Path, size: tuple[int, int]) -> None:
    _run([f"--screenshot={png}", f"--window-size={size[0]},{size[1]}",
          report.resolve().as_uri()], profile)
