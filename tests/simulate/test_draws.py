"""A trial's scene: reproducible from its seed, each source inside its stated range."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual import parse_scene
from rotcal.drivers.virtual.artifacts import Cuboid
from rotcal.simulate.draws import draw_scene, toml_text

ROOT = Path(__file__).resolve().parents[2]
BASE = (ROOT / "programs" / "scenes" / "calibrate_axis.toml").read_text("utf-8")
DRAWN = BASE + """
[simulate]
axis_origin_mm = [2.0, 1.0, 0.5]
axis_tilt_deg = 0.05
[simulate.objects.block]
position_mm = [3.0, 3.0]
yaw_deg = 0.1
size_u_mm = [0.0005, 0.0, 0.0005]
"""


@given(st.integers(1, 10**6))
def test_a_trial_is_its_seed_and_stays_in_range(seed: int) -> None:
    scene = parse_scene(DRAWN, "drawn.toml")
    first, again = draw_scene(scene, seed), draw_scene(scene, seed)
    assert first == again
    drawn = parse_scene(first.text)  # the simulator takes every drawn scene
    assert drawn.seeds.run == seed
    for stated, at, half in zip(scene.spec.axis.origin, drawn.spec.axis.origin,
                                (2.0, 1.0, 0.5), strict=True):
        assert abs(at - stated) <= half
    assert drawn.spec.axis.direction[2] >= 0.999999  # within 0.05°
    block, stated_block = drawn.objects[0], scene.objects[0]
    assert isinstance(block, Cuboid) and isinstance(stated_block, Cuboid)
    assert abs(block.position[0] - stated_block.position[0]) <= 3.0
    assert abs(block.yaw_deg - stated_block.yaw_deg) <= 0.1
    assert block.size[1] == stated_block.size[1]  # width not drawn (σ 0)
    s = first.sources
    assert s["axis.origin.x_mm"] == pytest.approx(drawn.spec.axis.origin[0]
                                                  - scene.spec.axis.origin[0])
    assert s["objects.block.size.0_mm"] == pytest.approx(block.size[0] - stated_block.size[0])
    assert "objects.block.size.1_mm" not in s
    assert "simulate" not in tomllib.loads(first.text)


def test_by_default_each_trial_is_a_new_machine_and_nothing_else_moves() -> None:
    scene = parse_scene(BASE, "base.toml")
    a, b = parse_scene(draw_scene(scene, 1).text), parse_scene(draw_scene(scene, 2).text)
    assert a.seeds.machine != b.seeds.machine
    assert a.spec.axis == b.spec.axis == scene.spec.axis
    assert a.objects == b.objects == scene.objects
    assert draw_scene(scene, 1).sources == {}


def test_one_machine_when_asked() -> None:
    scene = parse_scene(BASE + "[simulate]\nmachine = false\n", "one.toml")
    seeds = {parse_scene(draw_scene(scene, s).text).seeds for s in (1, 2)}
    assert {m.machine for m in seeds} == {scene.seeds.machine}
    assert {m.run for m in seeds} == {1, 2}


def test_turning_a_source_on_leaves_the_others_draws() -> None:
    plain = parse_scene(BASE + "[simulate]\naxis_origin_mm = [1.0, 0.0, 0.0]\n")
    more = parse_scene(BASE + "[simulate]\naxis_origin_mm = [1.0, 0.0, 0.0]\n"
                       "axis_tilt_deg = 0.01\n")
    assert (draw_scene(plain, 5).sources["axis.origin.x_mm"]
            == draw_scene(more, 5).sources["axis.origin.x_mm"])


scalars = st.one_of(st.booleans(), st.integers(-10**6, 10**6), st.text(max_size=8),
                    st.floats(allow_nan=False, allow_infinity=False))
keys = st.text(min_size=1, max_size=6)
tables = st.recursive(
    st.dictionaries(keys, scalars, max_size=4),
    lambda inner: st.dictionaries(keys, st.one_of(scalars, inner, st.lists(scalars, max_size=3),
                                                  st.lists(inner, max_size=2)), max_size=4),
    max_leaves=12)


@given(tables)
def test_toml_text_reads_back_as_written(table: dict[str, object]) -> None:
    def plain(v: object) -> object:
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [plain(x) for x in v]
        return v

    assert tomllib.loads(toml_text(table)) == plain(table)
