"""Which value meets which truth: the mapping as data, checked against the scene."""

from __future__ import annotations

from pathlib import Path

import pytest

from rotcal.drivers.virtual import VirtualMachine, load_scene, parse_scene
from rotcal.drivers.virtual.machine import reveal_truth
from rotcal.simulate.truths import TruthError, resolved, target_for, truth_map, truth_mm

ROOT = Path(__file__).resolve().parents[2]

BLOCK = '[[objects]]\nkind = "cuboid"\nname = "block"\n'


def test_the_defaults_and_the_scene_s_own_entries() -> None:
    scene = parse_scene('[simulate]\ntruth = { H = "objects.block.size.2" }\n' + BLOCK)
    mapping = truth_map("calibrate_axis", scene)
    assert mapping["X0"] == "axis.origin.x" and mapping["H"] == "objects.block.size.2"
    assert target_for("lengths[3]", {"lengths[*]": "objects.gauge.size.0"}) == \
        "objects.gauge.size.0"
    assert target_for("X1", mapping) is None


@pytest.mark.parametrize(("target", "words"), [
    ("axis.origin.w", "unknown truth 'axis.origin.w'; known: axis.origin.x|y|z, "
                      "objects.NAME.size.I, holes.NAME.entry.x|y|z, holes.NAME.diameter"),
    ("objects.pin.size.0", "no object 'pin' in the scene"),
    ("objects.block.size.3", "'block' has 3 dimensions (0 to 2)"),
    ("holes.H1.entry.x", "no hole 'H1' in the scene"),
    ("holes.H1.diameter", "no hole 'H1' in the scene"),
    ("holes.{name}.entry.x", "no holes in the scene"),
])
def test_a_target_the_scene_cannot_give_names_file_and_key(target: str, words: str) -> None:
    scene = parse_scene(f'[simulate]\ntruth = {{ V = "{target}" }}\n' + BLOCK, "t.toml")
    with pytest.raises(TruthError) as caught:
        truth_map("any", scene)
    assert str(caught.value) == f"t.toml: key 'simulate.truth.V': {words}"


def test_a_default_the_scene_cannot_give_is_said() -> None:
    """verify_gauge_block's lengths are compared with a gauge named "gauge"."""
    with pytest.raises(TruthError, match="the default truths of 'verify_gauge_block': key "
                                         "'lengths\\[\\*\\]': no object 'gauge'"):
        truth_map("verify_gauge_block", parse_scene(BLOCK))


def test_a_pattern_s_index_may_be_fixed_and_the_most_particular_pattern_wins() -> None:
    mapping = {"holes[*].position[0]": "x", "holes[*].position[1]": "y", "p[*].q[*]": "any",
               "p[*].q[2]": "third"}
    assert target_for("holes[3].position[1]", mapping) == "y"
    assert target_for("holes[3].position[2]", mapping) is None
    assert target_for("p[0].q[2]", mapping) == "third"
    assert target_for("p[0].q[1]", mapping) == "any"
    assert target_for("holes[3]x.position[1]", mapping) is None


def test_a_target_s_field_is_the_record_s_text_field() -> None:
    assert resolved("holes.{name}.entry.x", {"name": "H7"}) == "holes.H7.entry.x"
    assert resolved("holes.{name}.entry.x", {"kind": "H7"}) is None
    assert resolved("axis.origin.x", {}) == "axis.origin.x"


def test_measure_holes_each_hole_by_its_name_against_its_true_entry_and_diameter() -> None:
    """The holes are reported as a list by index; the truth is the scene's hole of the same
    name, in the true table frame (as bench/bench_measure_holes.py compares)."""
    scene = load_scene(ROOT / "programs" / "scenes" / "measure_holes.toml")
    mapping = truth_map("measure_holes", scene)
    truth = reveal_truth(VirtualMachine(scene, decimation=8))
    bores = {b.name: b for b in truth.holes_in_table_frame()}
    assert len(bores) == 8
    for name, bore in bores.items():
        fields = {"name": name}
        for i, axis in enumerate("xyz"):
            target = resolved(target_for(f"holes[5].position[{i}]", mapping) or "", fields)
            assert target == f"holes.{name}.entry.{axis}"
            assert truth_mm(target, scene, truth) == bore.entry_mm[i]
        diameter = resolved(target_for("holes[0].diameter", mapping) or "", fields)
        assert diameter is not None
        assert truth_mm(diameter, scene, truth) == pytest.approx(2 * bore.radius_mm)
        assert 0.2 < truth_mm(diameter, scene, truth) < 2.0  # mm: the drawing's Ø 0.3–1.5
    assert target_for("holes[0].axis_angle", mapping) is None
    with pytest.raises(TruthError, match="no hole 'H9' in the scene"):
        truth_mm("holes.H9.diameter", scene, truth)
