"""Bounded TOML input (issue 17, item 5): size, nesting depth and number of values, each
refused with a message naming the limit, for scenes and machine configurations alike."""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import pytest

from rotcal.drivers.config import CONFIG_LIMITS, ConfigError, load_machine_config
from rotcal.drivers.toml_input import InputLimits, load_toml
from rotcal.drivers.virtual import SceneError, load_scene
from rotcal.drivers.virtual.scene import SCENE_LIMITS

Loader = Callable[[Path], object]
KINDS: list[tuple[InputLimits, Loader, type[Exception]]] = [
    (SCENE_LIMITS, load_scene, SceneError),
    (CONFIG_LIMITS, load_machine_config, ConfigError),
]
IDS = ["scene", "configuration"]


class InputError(Exception):
    pass


def load(text: str, limits: InputLimits = SCENE_LIMITS) -> object:
    return load_toml(text, "in.toml", InputError, limits)


@pytest.mark.parametrize(("limits", "loader", "error"), KINDS, ids=IDS)
def test_a_file_larger_than_the_limit_is_refused_naming_it(
        tmp_path: Path, limits: InputLimits, loader: Loader, error: type[Exception]) -> None:
    path = tmp_path / "big.toml"
    path.write_text("# padding\n" * (limits.max_bytes // 10 + 1), encoding="utf-8")
    with pytest.raises(error, match=rf"big\.toml: larger than the 64 KiB a {limits.kind} "
                                    r"may be \(0\.0655 MB\); is it the right file\?"):
        loader(path)


@pytest.mark.parametrize(("limits", "loader", "error"), KINDS, ids=IDS)
@pytest.mark.parametrize("nesting", [
    lambda n: "a = " + "{b = " * n + "1" + "}" * n,  # inline tables
    lambda n: "a = " + "[" * n + "]" * n,  # arrays
    lambda n: "\n".join("[" + ".".join(["t"] * (i + 1)) + "]" for i in range(n)),  # headers
    lambda n: ".".join(["k"] * n) + " = 1",  # a dotted key
], ids=["inline tables", "arrays", "table headers", "dotted key"])
@pytest.mark.parametrize("levels", [9, 200, 3000])
def test_deep_nesting_is_refused_without_a_recursion_error(
        tmp_path: Path, limits: InputLimits, loader: Loader, error: type[Exception],
        nesting: Callable[[int], str], levels: int) -> None:
    text = nesting(levels)
    path = tmp_path / "deep.toml"
    path.write_text(text, encoding="utf-8")
    refused = rf"deep\.toml: .*nest.* {limits.max_depth} levels"
    if len(text) > limits.max_bytes:  # 3000 table headers: the size refuses it first
        refused = r"deep\.toml: larger than the 64 KiB"
    with pytest.raises(error, match=refused):
        loader(path)


def test_nesting_is_counted_from_the_document_and_the_deepest_key_is_named() -> None:
    assert load("[a.b.c.d.e]\nx = [[1]]\n")  # 8 levels: the document, a..e, x, x[0]
    with pytest.raises(InputError, match=r"in\.toml: key 'a\.b\.c\.d\.e\.x\[0\]\[0\]': "
                                         r"tables and arrays nest deeper here than the 8 levels"):
        load("[a.b.c.d.e]\nx = [[[1]]]\n")


def test_more_values_than_the_limit_are_refused_naming_it() -> None:
    limits = InputLimits("scene", max_values=10)
    assert load("x = [1, 2, 3, 4, 5, 6, 7, 8, 9]\n", limits)  # x and its 9 items: 10
    with pytest.raises(InputError, match=r"more values \(keys and array items\) than the 10 "
                                         r"a scene may hold"):
        load("x = [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]\n", limits)


def test_the_largest_file_within_the_limits_is_read_quickly() -> None:
    row = "[[objects]]\nkind = \"cuboid\"\nsize = [1.0, 1.0, 1.0]\n"
    text = row * (SCENE_LIMITS.max_values // 6)  # 6 values a row: within both limits
    assert len(text) <= SCENE_LIMITS.max_bytes
    start = time.perf_counter()
    load(text)
    assert time.perf_counter() - start < 1.0
