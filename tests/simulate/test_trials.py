"""One trial, in this process: the program's files laid out once, the values taken apart,
the budget's uc and the truth in the value's unit, a drawn scene the simulator refuses."""

from __future__ import annotations

from pathlib import Path

import pytest

from rotcal.cli.common import load_and_check
from rotcal.drivers.virtual import parse_scene
from rotcal.simulate import trials
from rotcal.simulate.truths import truth_map

ROOT = Path(__file__).resolve().parents[2]
PROGRAM = ROOT / "programs" / "measure_holes.mprog"


def _job(program: Path, scene_text: str, decimation: int = 8) -> trials.Job:
    checked = load_and_check(program)
    assert checked.program is not None
    scene = parse_scene(scene_text, "s.toml")
    return trials.Job(checked.program.name, str(program),
                      {k: v for k, v in checked.sources.items() if not k.startswith("rotcal:")},
                      scene_text, "s.toml", (), decimation,
                      truth_map(checked.program.name, scene))


def test_the_program_s_files_keep_their_places(tmp_path: Path) -> None:
    job = _job(PROGRAM, (ROOT / "programs" / "scenes" / "measure_holes.toml").read_text("utf-8"))
    root = trials.write_sources(job, tmp_path)
    assert root == tmp_path / "measure_holes.mprog"
    assert (tmp_path / "parts" / "blade_holes.mprog").is_file()  # included by relative path
    assert load_and_check(root).program is not None


def test_values_are_taken_apart_and_budgets_put_in_their_unit() -> None:
    assert [(leaf.name, leaf.number) for leaf in trials._leaves(
        "p", [1.0, {"x": 2, "ok": True, "s": "a"}])] == [("p[0]", 1.0), ("p[1].x", 2.0)]
    assert trials._budget_uc({"U": 0.98, "k": 2.0, "unit": "µm"}, "mm") == pytest.approx(0.00049)
    assert trials._budget_uc({"U": 1.0, "k": 2.0, "unit": "deg"}, "mm") is None
    assert trials._budget_uc(None, "mm") is None


def test_a_list_of_records_is_taken_apart_with_each_field_s_unit_and_its_record_s_names(
        ) -> None:
    """As the run record writes `holes` (record.py's value_json): a list of entries, each a
    record of entries."""
    hole = {"value": {"name": {"value": "H2", "unit": None},
                      "diameter": {"value": 0.6, "unit": "mm"},
                      "position": {"value": [1.0, 2.0, 3.0], "unit": "mm"},
                      "axis_angle": {"value": 3.5, "unit": "deg"}},
            "unit": None, "kind": "record"}
    leaves = list(trials._leaves("holes", {"value": [hole], "unit": None}))
    assert [(leaf.name, leaf.number, leaf.unit) for leaf in leaves] == [
        ("holes[0].diameter", 0.6, "mm"), ("holes[0].position[0]", 1.0, "mm"),
        ("holes[0].position[1]", 2.0, "mm"), ("holes[0].position[2]", 3.0, "mm"),
        ("holes[0].axis_angle", 3.5, "deg")]
    assert all(leaf.fields == {"name": "H2"} for leaf in leaves)
    assert [(leaf.name, leaf.unit) for leaf in trials._leaves(
        "X0", {"value": 204.8, "unit": "mm"})] == [("X0", "mm")]


def test_one_calibrate_axis_trial_against_its_truth() -> None:
    scene = (ROOT / "programs" / "scenes" / "calibrate_axis.toml").read_text("utf-8")
    trials.prepare(_job(ROOT / "programs" / "calibrate_axis.mprog",
                        scene + "[simulate]\naxis_origin_mm = [1.0, 0.0, 0.0]\n"))
    result = trials.run_trial(4)
    assert result.ok and result.exit_code == 0 and result.error is None
    assert abs(result.values["X0"] - result.truths["X0"]) < 0.005
    assert abs(result.truths["X0"] - 204.8328) <= 1.0 + 1e-3
    assert result.truths["X0"] - 204.8328 == pytest.approx(
        result.sources["axis.origin.x_mm"], abs=2e-3)  # plus the scale's error, µm
    assert result.budget_uc["X0"] == pytest.approx(0.00049, rel=0.05)
    assert result.units["X0"] == "mm" and result.wall_s > 0


def test_a_drawn_scene_the_simulator_refuses_fails_the_trial() -> None:
    scene = (ROOT / "programs" / "scenes" / "calibrate_axis.toml").read_text("utf-8")
    trials.prepare(_job(ROOT / "programs" / "calibrate_axis.mprog",
                        scene + "[simulate.objects.block]\nposition_mm = [500.0, 0.0]\n"))
    result = next(r for r in map(trials.run_trial, range(1, 20)) if not r.ok)
    assert result.exit_code == 1 and result.error is not None
    assert result.error.startswith("the drawn scene cannot be used: s.toml (trial ")
    assert "key 'objects[0].position'" in result.error
