"""`rotcal simulate` end to end: calibrate_axis on drawn machines (decimated sensor, three
trials), on the local pool and on a Dask LocalCluster; interrupted and resumed; failed
trials counted; bad input refused with exit 1."""

from __future__ import annotations

import io
import json
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from rotcal.cli import main
from rotcal.cli.simulate import _duration, _Progress
from rotcal.simulate.store import TrialStore
from rotcal.simulate.trials import TrialResult

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "programs" / "calibrate_axis.mprog"
BASE_SCENE = (ROOT / "programs" / "scenes" / "calibrate_axis.toml").read_text("utf-8")
DRAWS = """
[simulate]
axis_origin_mm = [0.5, 0.5, 0.5]
[simulate.objects.block]
position_mm = [1.0, 1.0]
yaw_deg = 0.02
"""
TRIALS = 3


def _scene(folder: Path, extra: str = DRAWS) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "scene.toml"
    path.write_text(BASE_SCENE + extra, "utf-8")
    return path


def _argv(scene: Path, out: Path, *extra: str) -> list[str]:
    return ["simulate", str(PROGRAM), "--scene", str(scene), "--trials", str(TRIALS),
            "--decimation", "8", "--out", str(out), "--quiet", *extra]


def _trials(out: Path) -> list[dict[str, Any]]:
    """The stored trials, their wall time left out (the one thing that may differ)."""
    with sqlite3.connect(out / "trials.sqlite") as db:
        rows = db.execute("SELECT result FROM trials ORDER BY seed").fetchall()
    return [{k: v for k, v in json.loads(r[0]).items() if k != "wall_s"} for r in rows]


def _summary(out: Path) -> dict[str, Any]:
    data: dict[str, Any] = json.loads((out / "simulation.json").read_text("utf-8"))
    return data


@pytest.fixture(scope="module")
def local_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    folder = tmp_path_factory.mktemp("local")
    out = folder / "sim"
    assert main(_argv(_scene(folder), out, "--workers", "2")) == 0
    return out


def test_the_figures_and_the_page(local_run: Path) -> None:
    summary = _summary(local_run)
    assert summary["finished"] == TRIALS and summary["failed"] == []
    assert summary["draws"]["axis_origin_mm"] == [0.5, 0.5, 0.5]
    for name in ("X0", "Y0", "Z0"):
        v = summary["values"][name]
        assert v["n"] == TRIALS and v["failed"] == 0 and v["unit"] == "mm" and v["of"] == "error"
        assert abs(v["bias"]) < 0.01 and 0 < v["u"] < 0.01  # µm, not mm: the truth is right
        lo, hi = v["interval_95"]
        assert lo <= v["bias"] <= hi
        assert 0 < v["budget_uc"] < 0.002  # the program's own budget: about 0.5 to 0.9 µm
    assert summary["values"]["a"]["of"] == "value"  # no truth
    trials = _trials(local_run)
    assert [t["seed"] for t in trials] == [1, 2, 3]
    assert {"axis.origin.x_mm", "objects.block.yaw_deg", "scale.X_ppm"} <= set(
        trials[0]["sources"])
    page = (local_run / "simulation.html").read_text("utf-8")
    assert page.count("<svg") >= 3 and "Budget against simulation" in page


def test_dask_gives_the_local_pool_s_trials(local_run: Path, tmp_path: Path) -> None:
    distributed = pytest.importorskip("distributed")  # the [simulate] extra; `make test` has it
    out = tmp_path / "dask"
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        code = main(_argv(_scene(tmp_path), out, "--scheduler", cluster.scheduler_address))
    assert code == 0
    assert _trials(out) == _trials(local_run)
    assert _summary(out)["values"] == _summary(local_run)["values"]


def test_an_interrupted_run_resumes_to_the_same_figures(local_run: Path,
                                                         tmp_path: Path) -> None:
    scene, out = _scene(tmp_path), tmp_path / "sim"
    proc = subprocess.Popen([sys.executable, "-m", "rotcal", *_argv(scene, out, "--workers",
                                                                     "1")],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while _stored(out) < 1 and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 3, err
    assert "the same command resumes" in err
    kept = _stored(out)
    assert 1 <= kept < TRIALS, "the run was not cut short"
    assert main(_argv(scene, out, "--workers", "2")) == 0
    assert _summary(out)["values"] == _summary(local_run)["values"]
    store = TrialStore(out / "trials.sqlite", _identity(out))
    assert store.finished_count() == TRIALS == len(store.done_seeds())  # none ran twice
    store.close()


def _stored(out: Path) -> int:
    try:
        with sqlite3.connect(f"file:{out / 'trials.sqlite'}?mode=ro", uri=True) as db:
            return int(db.execute("SELECT COUNT(*) FROM trials").fetchone()[0])
    except sqlite3.Error:
        return 0


def _identity(out: Path) -> dict[str, Any]:
    with sqlite3.connect(out / "trials.sqlite") as db:
        identity: dict[str, Any] = json.loads(db.execute(
            "SELECT identity FROM simulation").fetchone()[0])
    return identity


def test_aborting_trials_are_counted_with_their_error(tmp_path: Path,
                                                      capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "sim"
    argv = _argv(_scene(tmp_path, ""), out, "--workers", "1", "--set", "reach=0.2mm")
    argv[argv.index("--trials") + 1] = "2"
    assert main(argv) == 0
    summary = _summary(out)
    assert summary["finished"] == 0 and [f["seed"] for f in summary["failed"]] == [1, 2]
    for failed in summary["failed"]:
        assert failed["exit_code"] == 3
        assert failed["error"].startswith("rotcal:lib/focus.mprog:")
        assert "focus along X" in failed["error"]
    assert "0 of 2 trials finished" in capsys.readouterr().out
    assert "Failed trials" in (out / "simulation.html").read_text("utf-8")
    assert [TrialResult.from_json(t).ok for t in _trials(out)] == [False, False]


@pytest.mark.parametrize(("extra", "words"), [
    ("[simulate]\naxis_tilt_deg = 3.0\n",
     "scene.toml: key 'simulate.axis_tilt_deg': Input should be less than or equal to 1"),
    ('[simulate]\ntruth = { X0 = "axis.origin.q" }\n',
     "scene.toml: key 'simulate.truth.X0': unknown truth 'axis.origin.q'"),
])
def test_a_bad_simulate_table_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                         extra: str, words: str) -> None:
    out = tmp_path / "sim"
    assert main(_argv(_scene(tmp_path, extra), out)) == 1
    err = capsys.readouterr().err
    assert words in err and "nothing was run" in err
    assert not (out / "trials.sqlite").exists()


def test_other_bad_input_is_refused(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    scene = _scene(tmp_path, "")
    full = tmp_path / "full"
    full.mkdir()
    (full / "notes.txt").write_text("mine", "utf-8")
    assert main(_argv(scene, full)) == 1
    assert "holds other files" in capsys.readouterr().err
    assert main([*_argv(scene, tmp_path / "a"), "--trials", "0"]) == 1
    assert "--trials must be at least 1" in capsys.readouterr().err
    assert main([*_argv(scene, tmp_path / "a"), "--workers", "2", "--scheduler", "x:1"]) == 1
    assert "a Dask cluster has its own" in capsys.readouterr().err
    assert main([*_argv(scene, tmp_path / "b"), "--set", "L=20"]) == 1
    assert "nothing was run" in capsys.readouterr().err
    assert main(_argv(scene, tmp_path / "c", "--trials", "1")) == 0
    capsys.readouterr()
    assert main(_argv(scene, tmp_path / "c", "--set", "L=20.001mm")) == 1
    assert "another simulation" in capsys.readouterr().err
    assert main(_argv(scene, tmp_path / "d", "--store", str(tmp_path / "none.sqlite"))) == 1
    assert "--store" in capsys.readouterr().err


def test_progress_shows_done_failed_and_time_left() -> None:
    stream = io.StringIO()
    progress = _Progress(4, 1, stream)
    progress.count(TrialResult(1, True, 0))  # found stored: counted, not shown
    progress(TrialResult(2, False, 3, "x"))
    progress(TrialResult(3, True, 0))
    lines = stream.getvalue().splitlines()
    assert lines[0].startswith("trials 2/4 done, 1 failed, about ")
    assert lines[1].startswith("trials 3/4 done, 1 failed, about ") and lines[1].endswith(" left")
    assert (_duration(42.4), _duration(125), _duration(7300)) == ("42 s", "2 min 5 s",
                                                                  "2 h 1 min")
