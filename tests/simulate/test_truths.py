"""Which value meets which truth: the mapping as data, checked against the scene."""

from __future__ import annotations

import pytest

from rotcal.drivers.virtual import parse_scene
from rotcal.simulate.truths import TruthError, target_for, truth_map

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
                      "objects.NAME.size.I, holes.NAME.entry.x|y|z"),
    ("objects.pin.size.0", "no object 'pin' in the scene"),
    ("objects.block.size.3", "'block' has 3 dimensions (0 to 2)"),
    ("holes.H1.entry.x", "no hole 'H1' in the scene"),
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
