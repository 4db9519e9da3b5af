"""Which scene a run sees: the one given or found, the example only when asked, and none for
a program that never uses the machine."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from rotcal.cli import main
from rotcal.cli.machines import NoMachine
from rotcal.machine import MachineError

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = 'program "moves"\nmove X to 190 mm\nx = reading X\nreport x\n'


def _program(tmp: Path, text: str = PROGRAM) -> Path:
    program = tmp / "moves.mprog"
    program.write_text(text, encoding="utf-8")
    return program


def _result(out: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / "result.json").read_text(encoding="utf-8"))
    return data


def test_a_missing_scene_is_an_error_naming_where_it_was_looked_for(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    code = main(["run", str(_program(tmp_path)), "--decimation", "8", "--out", str(out),
                 "--quiet"])
    assert code == 1
    err = capsys.readouterr().err
    assert f"no scene for {tmp_path / 'moves.mprog'}: looked for " \
           f"{tmp_path / 'scenes' / 'moves.toml'}" in err
    assert "--scene example" in err and "nothing was moved" in err
    assert not out.exists()


def test_a_configuration_without_a_scene_names_both_places(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    config = ROOT / "programs" / "machines" / "virtual.toml"  # its scene is commented out
    out = tmp_path / "out"
    code = main(["run", str(_program(tmp_path)), "--machine", str(config), "--out", str(out),
                 "--quiet"])
    assert code == 1
    err = capsys.readouterr().err
    assert str(tmp_path / "scenes" / "moves.toml") in err
    assert f"the [virtual] scene of {config} (not set)" in err
    assert not out.exists()


def test_a_scene_file_given_but_absent_is_an_error_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    absent = tmp_path / "nowhere.toml"
    code = main(["run", str(_program(tmp_path)), "--scene", str(absent), "--out",
                 str(tmp_path / "out"), "--quiet"])
    assert code == 1
    assert f"{absent}: cannot read" in capsys.readouterr().err
    assert not (tmp_path / "out").exists()


def test_the_example_scene_runs_when_asked_for(tmp_path: Path) -> None:
    out = tmp_path / "out"
    code = main(["run", str(_program(tmp_path)), "--scene", "example", "--decimation", "8",
                 "--out", str(out), "--quiet"])
    assert code == 0
    provenance = _result(out)["provenance"]
    assert provenance["scene_file"] == "<built-in example>"
    assert provenance["scene"]["source"] == "<built-in example scene>"


def test_the_scene_beside_the_program_is_found(tmp_path: Path) -> None:
    scene = tmp_path / "scenes" / "moves.toml"
    scene.parent.mkdir()
    scene.write_text((ROOT / "programs" / "scenes" / "calibrate_axis.toml").read_text("utf-8"),
                     encoding="utf-8")
    out = tmp_path / "out"
    assert main(["run", str(_program(tmp_path)), "--decimation", "8", "--out", str(out),
                 "--quiet"]) == 0
    assert _result(out)["provenance"]["scene_file"] == str(scene)


def test_a_program_that_never_uses_the_machine_needs_no_scene(tmp_path: Path) -> None:
    """paper_table1: a budget from the paper's table, no motion, no scene of its name."""
    program = ROOT / "programs" / "paper_table1.mprog"
    assert not (program.parent / "scenes" / "paper_table1.toml").exists()
    out = tmp_path / "out"
    assert main(["run", str(program), "--out", str(out), "--quiet"]) == 0
    result = _result(out)
    assert result["status"] == "completed" and result["values"]["U_um"]["unit"] == "µm"
    assert result["provenance"]["machine"]["kind"] == "none"
    assert "scene" not in result["provenance"]
    report = (out / "report.html").read_text(encoding="utf-8")
    assert "none: the program never uses the machine" in report


def test_a_machine_free_program_says_when_a_scene_given_is_not_used(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    program = _program(tmp_path, 'x = 2 mm\ny = x / 2\nreport y\n')
    assert main(["run", str(program), "--scene", "example", "--out", str(tmp_path / "out"),
                 "--quiet"]) == 0
    assert "never uses the machine; it runs with none" in capsys.readouterr().err


def test_check_without_a_scene_uses_the_virtual_cmm_travel(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`rotcal check` needs no scene: it checks the travel of the virtual CMM's defaults."""
    assert main(["check", str(_program(tmp_path))]) == 0
    assert capsys.readouterr().err == ""
    assert main(["check", str(_program(tmp_path, PROGRAM + "move Z to 250 mm\n"))]) == 1
    assert "outside the travel of Z (-300 mm to 200 mm)" in capsys.readouterr().err


def test_no_machine_refuses_any_use() -> None:
    machine = NoMachine()
    assert machine.axes.is_locked("X") is False and machine.clock_s() == 0.0
    machine.stop()
    with pytest.raises(MachineError, match="this run has no machine"):
        machine.axes.move_to({"X": 1.0})
    with pytest.raises(MachineError, match="this run has no machine"):
        machine.camera.capture()
