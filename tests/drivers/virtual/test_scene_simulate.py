"""A scene's `[simulate]` table (rotcal simulate): bad input named by file and key."""

from __future__ import annotations

import pytest

from rotcal.drivers.virtual import SceneError, parse_scene

BLOCK = '[[objects]]\nkind = "cuboid"\nname = "block"\n'


@pytest.mark.parametrize(("table", "key", "words"), [
    ("axis_origin_mm = [1.0, -1.0, 0.0]", "simulate.axis_origin_mm[1]", "greater than or equal"),
    ("axis_tilt_deg = 2.0", "simulate.axis_tilt_deg", "less than or equal to 1"),
    ("spread = 1.0", "simulate.spread", "unknown key"),
    ("machine = 1", "simulate.machine", "valid boolean"),
    ("objects = { pin = { yaw_deg = 0.1 } }", "simulate.objects.pin",
     "no object of that name (the scene's: 'block')"),
    ("objects = { block = { size_u_mm = [0.001] } }", "simulate.objects.block.size_u_mm",
     "has 1 values; 'block' has 3 dimensions"),
    ("objects = { block = { position = [1.0, 1.0] } }", "simulate.objects.block.position",
     "unknown key"),
    ("truth = { X0 = 3 }", "simulate.truth.X0", "valid string"),
])
def test_bad_simulate_table_names_its_key(table: str, key: str, words: str) -> None:
    with pytest.raises(SceneError) as caught:
        parse_scene(f"[simulate]\n{table}\n{BLOCK}", "s.toml")
    message = str(caught.value)
    assert message.startswith(f"s.toml: key '{key}': "), message
    assert words in message


def test_a_good_table_loads() -> None:
    scene = parse_scene("[simulate]\naxis_tilt_deg = 0.05\nobjects = { block = { "
                        "position_mm = [3.0, 3.0], size_u_mm = [0.0005, 0.0, 0.0005] } }\n"
                        + BLOCK)
    assert scene.spec.simulate.objects["block"].position_mm == (3.0, 3.0)
    assert scene.spec.simulate.machine
