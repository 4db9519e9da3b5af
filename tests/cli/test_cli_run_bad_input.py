"""`rotcal run` given a user's mistake in a scene, a machine configuration, the command line
or the store: a message naming the file and the key (or the path), a documented exit code
(1: nothing moved, 3: the run aborted), never an internal error (issue 17, items 4 and 7)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rotcal.cli import main
from rotcal.store import SqliteStore
from tests.helpers import sqlite_file

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "programs" / "scenes" / "calibrate_axis.toml"
HYBRID = ROOT / "programs" / "machines" / "hybrid_modbus.toml"
PROGRAM = """\
program "uses_a_calibration"
if has_calibration("calibrate_axis")
    axis = calibration("calibrate_axis")
    o = axis.origin
    report o
end
move X to 190 mm, Y to 280 mm, Z to 5 mm
"""


def run(tmp_path: Path, *extra: str, scene: bool = True) -> int:
    """`rotcal run` of PROGRAM; with `scene`, on the calibration scene unless `extra` names
    one, so that only the mistake under test can refuse the run."""
    program = tmp_path / "prog.mprog"
    program.write_text(PROGRAM, encoding="utf-8")
    args = ["run", str(program), "--decimation", "8", "--out", str(tmp_path / "out"), "--quiet"]
    if scene and "--scene" not in extra:
        args += ["--scene", str(SCENE)]
    return main([*args, *extra])


def refused(capsys: pytest.CaptureFixture[str], start: str) -> None:
    """One message on stderr, starting as `start` says, and no internal error."""
    err = capsys.readouterr().err
    assert err.startswith(start), err
    assert "internal error" not in err and "Traceback" not in err, err


def scene(tmp_path: Path, replace: str, by: str) -> Path:
    path = tmp_path / "bad.toml"
    path.write_text(SCENE.read_text("utf-8").replace(replace, by), encoding="utf-8")
    return path


@pytest.mark.parametrize(("replace", "by", "key"), [
    ("position = [1.5, -2.0]", "position = [1e20, -2]", "objects[0].position[0]"),
    ("position = [1.5, -2.0]", "position = [1e308, -2]", "objects[0].position[0]"),
    ("origin = [204.8328, 278.4686, -10.2804]", "origin = [1e308, 278.4686, -10.2804]",
     "axis.origin[0]"),
    ("position = [1.5, -2.0]", "position = [1.5, -2.0]\ndeep = " + "{a = " * 600 + "1"
     + "}" * 600, ""),  # the RecursionError
])
def test_a_scene_with_absurd_numbers_or_deep_nesting_exits_1_naming_the_key(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], replace: str, by: str,
        key: str) -> None:
    path = scene(tmp_path, replace, by)
    assert run(tmp_path, "--scene", str(path)) == 1
    where = f"key '{key}': " if key else "tables and arrays nest too deeply to read"
    refused(capsys, f"rotcal run: error: {path}: {where}")
    assert not (tmp_path / "out").exists()  # nothing ran


def machine(tmp_path: Path, replace: str, by: str) -> Path:
    path = tmp_path / "machine.toml"
    text = HYBRID.read_text("utf-8")
    assert replace in text
    path.write_text(text.replace(replace, by), encoding="utf-8")
    return path


@pytest.mark.parametrize(("replace", "by", "key"), [
    ("request_timeout_s = 1.0 ", "request_timeout_s = 1e308", "table.modbus.request_timeout_s"),
    ('host = "127.0.0.1" ', 'host = ""', "table.modbus.host"),
    ("[virtual]\n", f"[virtual]\nscene = \"{ROOT / 'missing.toml'}\"\n", ""),
])
def test_a_machine_configuration_with_absurd_values_exits_1_naming_the_key(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], replace: str, by: str,
        key: str) -> None:
    path = machine(tmp_path, replace, by)
    assert run(tmp_path, "--machine", str(path), scene=bool(key)) == 1  # else its own scene
    start = f"rotcal run: error: {path}: key '{key}': " if key else \
        f"rotcal run: error: {ROOT / 'missing.toml'}: cannot read"
    refused(capsys, start)


def test_a_decimation_the_camera_cannot_take_exits_1(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert run(tmp_path, "--decimation", "1000") == 1
    refused(capsys, "rotcal run: error: --decimation: decimation 1000 leaves no usable sensor "
                    "of the scene's 2048 x 1536 px: it must be from 1 to 96")


def aborted_with(tmp_path: Path, words: str) -> None:
    result = json.loads((tmp_path / "out" / "result.json").read_text("utf-8"))
    assert result["status"] == "aborted"
    assert words in result["error"]["message"], result["error"]
    assert "internal error" not in result["error"]["message"]


def test_a_store_with_the_wrong_schema_aborts_the_run_naming_the_store(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    store = tmp_path / "cal.sqlite"
    sqlite_file(store, "CREATE TABLE calibrations (id INTEGER PRIMARY KEY, program TEXT, "
                   "saved_at TEXT)",
            "INSERT INTO calibrations (program, saved_at) VALUES ('a', 'b')")
    assert run(tmp_path, "--store", str(store)) == 3
    aborted_with(tmp_path, f"{store} is not a calibration store rotcal can read")


def test_a_store_row_that_is_not_a_json_object_aborts_the_run(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    store = tmp_path / "cal.sqlite"
    SqliteStore(store).save("calibrate_axis", "r", {"origin_mm": [1.0, 2.0, 3.0]}, {})
    sqlite_file(store, "UPDATE calibrations SET calibration = '[1, 2, 3]'")
    assert run(tmp_path, "--store", str(store)) == 3
    aborted_with(tmp_path, "the calibration of calibration number 1 is not a JSON object")


def test_a_folder_in_the_stores_place_aborts_the_run_saying_so(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    folder = tmp_path / "calibrations"
    folder.mkdir()
    assert run(tmp_path, "--store", str(folder)) == 3
    aborted_with(tmp_path, f"{folder} is a folder, not a calibration store file")


def test_an_empty_store_file_stays_empty_through_a_run_that_reads_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    store = tmp_path / "cal.sqlite"
    store.touch()
    assert run(tmp_path, "--store", str(store)) == 0
    assert store.read_bytes() == b""


def test_a_store_that_cannot_be_written_is_found_before_motion(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """Issue 17 item 7: a store that cannot take the calibration was found only at the save,
    after every measurement. A program that saves one now has its store tried first."""
    program = tmp_path / "saves.mprog"
    program.write_text('program "saves"\nmove X to 190 mm\nx = reading X\n'
                       "save calibration origin (x, x, x), direction (0, 0, 1)\n",
                       encoding="utf-8")
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder", encoding="utf-8")
    code = main(["run", str(program), "--scene", str(SCENE), "--decimation", "8", "--out",
                 str(tmp_path / "out"), "--quiet", "--store", str(blocker / "cal.sqlite")])
    assert code == 1
    assert not (tmp_path / "out").exists()
    refused(capsys, "rotcal run: error: the calibration store")
