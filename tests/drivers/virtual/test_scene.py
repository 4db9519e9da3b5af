"""Scene files: the example is complete and loads to the defaults; shipped scenes load;
every bad input is a SceneError naming the file and the key."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual import EXAMPLE_SCENE, SceneError, load_scene, parse_scene
from rotcal.drivers.virtual.artifacts import ARTIFACT_KINDS, Cuboid
from rotcal.drivers.virtual.scene import SceneSpec

SCENES = Path(__file__).resolve().parents[3] / "programs" / "scenes"


def test_example_is_every_default() -> None:
    scene = parse_scene(EXAMPLE_SCENE)
    assert scene.spec.model_dump(exclude={"objects"}) == \
        SceneSpec().model_dump(exclude={"objects"})
    assert scene.objects == (Cuboid(),)


def test_example_names_every_key() -> None:
    """Each section's every field appears as a key line of the example.

    A key whose default is "left out" (None: TOML has no null) is shown commented out."""
    lines = EXAMPLE_SCENE.splitlines()
    keys = {line.split("=")[0].strip() for line in lines
            if "=" in line and not line.lstrip().startswith("#")}
    commented = {line.lstrip("# ").split("=")[0].strip() for line in lines
                 if line.startswith("# ") and "=" in line.split("#")[1]}
    for name, field in SceneSpec.model_fields.items():
        if name == "objects":
            continue
        if field.default is None:
            assert name in commented and name not in keys, name
            continue
        sub = getattr(field.annotation, "model_fields", None)
        assert (set(sub) <= keys) if sub else name in keys, name
    assert set(Cuboid.model_fields) <= keys


@pytest.mark.parametrize("name", ["calibrate_axis", "verify_gauge_block", "multiangle"])
def test_shipped_scenes_load(name: str) -> None:
    scene = load_scene(SCENES / f"{name}.toml")
    assert scene.source.endswith(f"{name}.toml")
    assert scene.spec.axis.origin == (204.8328, 278.4686, -10.2804)
    assert scene.objects


def test_direction_is_normalised() -> None:
    scene = parse_scene("[axis]\ndirection = [0.0003, -0.0002, 2.0]\n")
    d = scene.spec.axis.direction
    assert math.isclose(math.fsum(c * c for c in d), 1.0, rel_tol=1e-12)
    assert d[2] > 0.9999


@pytest.mark.parametrize(("text", "key", "words"), [
    ("[axis]\ndirection = [0.0, 0.0, 0.0]\n", "axis.direction", "cannot be normalised"),
    ("[axis]\ndirection = [1.0, 0.0, 1.0]\n", "axis.direction", "at most"),
    ("[axis]\norigin = [1.0, 2.0]\n", "axis.origin", "number of values"),
    ("[axis]\norigin = [nan, 2.0, 3.0]\n", "axis.origin[0]", "finite"),
    ("colour = 3\n", "colour", "unknown key"),
    ("[camera]\nbit_depth = 10\n", "camera.bit_depth", "8, 12 or 16"),
    ("[camera]\nwidth_px = \"wide\"\n", "camera.width_px", "integer"),
    ("[errors]\nenabled = 1\n", "errors.enabled", "boolean"),
    ("[cmm]\nx_range = [5.0, 1.0]\n", "cmm.x_range", "below"),
    ("[[objects]]\nkind = \"sphere\"\n", "objects[0].kind", "unknown kind"),
    ("[[objects]]\nsize = [1.0, 2.0, -3.0]\n", "objects[0].size[2]", "greater than 0"),
    ("[[objects]]\nyaw = 1.0\n", "objects[0].yaw", "unknown key"),
    ("[[objects]]\n[[objects]]\nname = \"b\"\nposition = [5.0, 0.0]\n", "objects[1]",
     "overlaps"),
    ("[[objects]]\n[[objects]]\nposition = [50.0, 0.0]\n", "objects[1].name", "already"),
    ("[[objects]]\nposition = [95.0, 0.0]\n", "objects[0].position", "table"),
    ("[[objects]]\nkind = \"cylinder\"\nsize = [2.0, 25.0, 1.0]\n", "objects[0].size",
     "number of values"),
])
def test_bad_scenes_name_file_and_key(text: str, key: str, words: str) -> None:
    with pytest.raises(SceneError) as err:
        parse_scene(text, "bad.toml")
    message = str(err.value)
    assert message.startswith(f"bad.toml: key '{key}': "), message
    assert words in message, message
    assert "\n" not in message


def test_toml_syntax_error_names_the_file(tmp_path: Path) -> None:
    path = tmp_path / "broken.toml"
    path.write_text("seed = \n")
    with pytest.raises(SceneError, match=r"broken\.toml: not valid TOML"):
        load_scene(path)


def test_missing_file_names_it(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match=r"nope\.toml: cannot read"):
        load_scene(tmp_path / "nope.toml")


def test_provenance_is_the_scene_as_loaded() -> None:
    scene = parse_scene("seed = 3\n[[objects]]\nkind = \"cylinder\"\n", "p.toml")
    prov = scene.to_provenance()
    assert prov["source"] == "p.toml"
    assert len(prov["sha256"]) == 64
    assert prov["scene"]["seed"] == 3
    assert prov["scene"]["objects"][0]["kind"] == "cylinder"
    assert prov["scene"]["objects"][0]["size"] == [2.0, 25.0]


@given(st.sampled_from(sorted(ARTIFACT_KINDS)), st.floats(-60.0, 60.0),
       st.floats(-60.0, 60.0), st.floats(-180.0, 180.0))
def test_every_kind_loads_or_says_why(kind: str, x: float, y: float, yaw: float) -> None:
    text = f'[[objects]]\nkind = "{kind}"\nposition = [{x!r}, {y!r}]\nyaw_deg = {yaw!r}\n'
    try:
        scene = parse_scene(text, "k.toml")
    except SceneError as exc:
        assert str(exc).startswith("k.toml: key 'objects[0].position': ")
        return
    assert scene.objects[0].kind == kind
