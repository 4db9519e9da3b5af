"""`rotcal run` and `rotcal check` end to end on the virtual machine (decimated sensor)."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import cv2
import pytest

from rotcal.cli import main, run

ROOT = Path(__file__).resolve().parents[2]
SCENE = ROOT / "programs" / "scenes" / "calibrate_axis.toml"

PROGRAM = """\
program "smoke"
param L = 20 mm "block thickness"
rotate table to 0 deg
move X to 190 mm, Y to 280 mm, Z to 5 mm
capture
x = reading X
report x
check x within 190 mm ± 1 um
"""


def _run(tmp: Path, text: str, *extra: str) -> tuple[int, Path]:
    tmp.mkdir(parents=True, exist_ok=True)
    program = tmp / "prog.mprog"
    program.write_text(text, encoding="utf-8")
    out = tmp / "out"
    code = main(["run", str(program), "--scene", str(SCENE), "--decimation", "8", "--out",
                 str(out), "--quiet", *extra])
    return code, out


def _result(out: Path) -> dict[str, object]:
    data: dict[str, object] = json.loads((out / "result.json").read_text("utf-8"))
    return data


def test_run_completes_with_record(tmp_path: Path) -> None:
    code, out = _run(tmp_path, PROGRAM)
    assert code == 0
    result = _result(out)
    assert result["status"] == "completed"
    values = result["values"]
    assert isinstance(values, dict) and values["x"]["unit"] == "mm"
    assert values["x"]["value"] == pytest.approx(190.0, abs=0.001)
    provenance = result["provenance"]
    assert isinstance(provenance, dict)
    for key in ("program_text", "program_sha256", "parameters", "machine", "scene",
                "rotcal_version", "start_time", "end_time", "machine_time_s", "seed"):
        assert key in provenance, key
    assert provenance["seed"] == 7
    assert provenance["machine_seed"] == 7  # the scene gives none: its seed is its machine
    assert (out / "images" / "capture_0001.png").is_file()
    events = [json.loads(line)["event"] for line in
              (out / "journal.jsonl").read_text("utf-8").splitlines()]
    assert events[0] == "start" and events[-1] == "end" and "capture" in events


def test_a_run_computes_on_one_opencv_thread(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """The CPU per machine second is the issue-20 figure: a run asks OpenCV for one
    thread (run.RUN_THREADS), whatever the process had."""
    threads: list[int] = []
    monkeypatch.setattr(cv2, "setNumThreads", threads.append)
    code, _ = _run(tmp_path, PROGRAM)
    assert code == 0
    assert threads == [run.RUN_THREADS] == [1]


def test_failed_check_exits_4(tmp_path: Path) -> None:
    code, _ = _run(tmp_path / "passing", PROGRAM, "--set", "L=20.5mm")
    assert code == 0
    failing = PROGRAM.replace("± 1 um", "± 1 um\ncheck x within 1 mm ± 1 um")
    code, out = _run(tmp_path / "failing", failing)
    assert code == 4
    checks = _result(out)["checks"]
    assert isinstance(checks, list) and [c["passed"] for c in checks] == [True, False]


def test_invalid_program_exits_1_and_nothing_moves(tmp_path: Path,
                                                   capsys: pytest.CaptureFixture[str]) -> None:
    code, out = _run(tmp_path, PROGRAM + "move X to 900 mm\n")
    assert code == 1
    assert not out.exists()
    assert "outside the travel of X" in capsys.readouterr().err


def test_set_of_the_wrong_dimension_is_an_error(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    code, _ = _run(tmp_path, PROGRAM, "--set", "L=3deg")
    assert code == 1
    assert "the parameter is a quantity in mm, the value is a quantity in deg" in (
        capsys.readouterr().err)


@pytest.mark.parametrize(("value", "message"), [
    ("guess=(204.8mm, 278.5mm)", "the parameter has 3 components, the value 2"),
    ("L=-5mm", "'L' admits (0 mm, 200 mm), not -5 mm"),
    ("L=0mm", "'L' admits (0 mm, 200 mm), not 0 mm"),
    ("L=1e-400mm", "'L' admits (0 mm, 200 mm), not 0 mm"),  # an underflow to 0
])
def test_set_of_the_wrong_shape_or_out_of_range_is_refused_before_motion(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], value: str, message: str) -> None:
    """Issue 17 item 6: these once passed the checker, and the table turned before the run
    aborted (or ended in "focus curve is flat")."""
    out = tmp_path / "out"
    code = main(["run", str(ROOT / "programs" / "calibrate_axis.mprog"), "--set", value,
                 "--decimation", "8", "--out", str(out), "--quiet"])
    assert code == 1
    assert not out.exists()
    assert message in capsys.readouterr().err


def test_machine_error_aborts_with_exit_3_and_partial_record(tmp_path: Path) -> None:
    code, out = _run(tmp_path, PROGRAM + "far = reading X + 400 mm\nmove X to far\n")
    assert code == 3
    result = _result(out)
    assert result["status"] == "aborted"
    error = result["error"]
    assert isinstance(error, dict) and error["line"] == 10
    assert result["values"]["x"]["value"] == pytest.approx(190.0, abs=0.001)  # type: ignore[index]


def test_check_command_and_python_m(tmp_path: Path) -> None:
    program = tmp_path / "ok.mprog"
    program.write_text(PROGRAM, encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "rotcal", "check", str(program)],
                          capture_output=True, text=True, check=False)
    assert (done.returncode, done.stdout, done.stderr) == (0, "", "")
    bad = tmp_path / "bad.mprog"
    bad.write_text("move X 3 mm\n", encoding="utf-8")
    done = subprocess.run([sys.executable, "-m", "rotcal", "check", str(bad)],
                          capture_output=True, text=True, check=False)
    assert done.returncode == 1
    assert "Traceback" not in done.stderr and ":1:8: error:" in done.stderr


def test_help_for_every_command(capsys: pytest.CaptureFixture[str]) -> None:
    for command in (["--help"], ["check", "--help"], ["run", "--help"]):
        with pytest.raises(SystemExit) as info:
            main(command)
        assert info.value.code == 0
    assert "--set" in capsys.readouterr().out


def test_small_values_print_with_their_digits(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    """A value far under its unit's resolution (10 nm in mm) keeps its digits instead."""
    text = ('program "small"\nu = 3.217e-8 mm\nv = (0 mm, 0.25 mm, 2e-5 mm)\nw = 0.5 mm\n'
            "report u, v, w\n")
    program = tmp_path / "small.mprog"
    program.write_text(text, encoding="utf-8")
    assert main(["run", str(program), "--out", str(tmp_path / "out")]) == 0
    shown = capsys.readouterr().out
    assert "u = 3.217e-08 mm (no uncertainty)" in shown
    assert "v = (0.00000, 0.25000, 2e-05) mm (no uncertainty)" in shown
    assert "w = 0.50000 mm (no uncertainty)" in shown


def test_the_console_shows_records_field_by_field_and_flags_a_nominal_pixel_size(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code, _ = _run(tmp_path, """\
program "console"
k = camera_pixel_size()
fit = fit_line([0 px, 10 px, 20 px], [1 mm, 1.0115 mm, 1.0231 mm])
budget x_um "the reading"
    scale = type B uniform 1 um
end
move X to 190 mm
x = reading X
report fit "a line fit", x ± x_um "the reading"
check x within 190 mm ± 1 um guard 0.2 um
""")
    assert code == 0
    shown = capsys.readouterr().out.splitlines()
    start = shown.index("fit: line fit — a line fit")
    assert shown[start + 1:start + 4] == ["    fit.slope = 0.0011550 mm/px",
                                          "    fit.intercept = 0.99998 mm",
                                          "    fit.residual = 2.35702e-05 mm"]
    assert "    fit.points = 3" in shown
    assert "x = 190.00000 mm ± 1.2 µm (k = 2) — the reading" in shown
    assert ("check x (line 10): 190000.000 µm, limits [189999, 190001] µm, guard band "
            "0.20 µm: conforms (guarded acceptance)") in shown
    assert ("note: the pixel size is the camera's nominal 0.0092000 mm/px (its data sheet, "
            f"camera_pixel_size() at {tmp_path / 'prog.mprog'}:2), not a calibrated one: no "
            "stored pixel-size calibration was read") in shown


def test_an_error_in_a_library_procedure_names_its_caller(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """The console's error line keeps the library's line first, and says who called it."""
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "far.mprog").write_text(
        "procedure step(d)\n    move X by d\nend\n\nprocedure twice(d)\n    step(d)\n"
        "    step(d)\nend\n", encoding="utf-8")
    code, out = _run(tmp_path, 'include "lib/far.mprog"\nmove X to 190 mm\ntwice(200 mm)\n')
    assert code == 3
    library, main_file = tmp_path / "lib" / "far.mprog", tmp_path / "prog.mprog"
    lines = capsys.readouterr().err.splitlines()
    at = next(i for i, line in enumerate(lines) if ": error: " in line)
    assert lines[at].startswith(f"{library}:2:5: error: machine error: ")
    assert lines[at + 1] == (f"  in step, called from {library}:7:5 in twice, called from "
                             f"{main_file}:3:1")
    error = _result(out)["error"]
    assert isinstance(error, dict)
    assert [c["procedure"] for c in error["called_from"]] == ["step", "twice"]


@pytest.mark.parametrize(("last", "code", "status"), [
    ("check x within 1 mm ± 1 um", 0, "completed"),
    ("check x within 2 mm ± 1 um", 4, "completed"),
    ("y = x / (x - x)", 3, "aborted"),
], ids=["passed", "failed-check", "aborted"])
def test_a_closed_stdout_loses_only_the_console_lines(tmp_path: Path, last: str, code: int,
                                                      status: str) -> None:
    """stdout a pipe whose reader is gone (`| head` that has read enough): the run keeps its
    own exit code, its report and its error message, and says nothing of a broken pipe."""
    program = tmp_path / "table.mprog"
    program.write_text(f'program "table"\nx = 1 mm\nreport x\n{last}\n', encoding="utf-8")
    out = tmp_path / "out"
    reader, writer = os.pipe()
    os.close(reader)  # closed before the run prints: every write to stdout meets EPIPE
    try:
        done = subprocess.run([sys.executable, "-m", "rotcal", "run", str(program), "--out",
                               str(out), "--quiet"], stdout=writer, stderr=subprocess.PIPE,
                              text=True, check=False, timeout=60)
    finally:
        os.close(writer)
    assert "internal error" not in done.stderr and "Traceback" not in done.stderr
    assert "Broken pipe" not in done.stderr and "BrokenPipeError" not in done.stderr
    assert done.returncode == code
    assert (out / "report.html").is_file()
    assert _result(out)["status"] == status
    assert ("division by zero" in done.stderr) == (status == "aborted")
