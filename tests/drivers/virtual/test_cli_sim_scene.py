"""`rotcal sim scene`: the example is complete and valid; --check reports files."""

from __future__ import annotations

from pathlib import Path

import pytest

from rotcal.cli import main
from rotcal.drivers.virtual import EXAMPLE_SCENE, parse_scene

SCENES = Path(__file__).resolve().parents[3] / "programs" / "scenes"


def test_example_prints_the_complete_scene(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["sim", "scene", "--example"]) == 0
    out = capsys.readouterr().out
    assert out == EXAMPLE_SCENE
    parse_scene(out)


def test_check_accepts_the_shipped_scenes(capsys: pytest.CaptureFixture[str]) -> None:
    files = [str(p) for p in sorted(SCENES.glob("*.toml"))]
    assert len(files) >= 3
    assert main(["sim", "scene", "--check", *files]) == 0
    assert capsys.readouterr().out.count(": ok") == len(files)


def test_check_reports_a_bad_scene_in_one_line(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    bad = tmp_path / "bad.toml"
    bad.write_text("[axis]\ndirection = [0.0, 0.0, 0.0]\n")
    assert main(["sim", "scene", "--check", str(bad)]) == 1
    err = capsys.readouterr().err
    assert err.startswith(f"rotcal sim scene: error: {bad}: key 'axis.direction': ")
    assert err.count("\n") == 1 and "Traceback" not in err
