"""bodies.FieldCache: a field is made once for its key, held read-only, and the least
recently used go first past the count or the bytes held (the renderer's use of it:
test_render_layers.py)."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import numpy.typing as npt
import pytest

from rotcal.drivers.virtual import bodies
from rotcal.drivers.virtual.bodies import FieldCache
from rotcal.drivers.virtual.coverage import Roi

Make = Callable[[], tuple[npt.NDArray[np.float32], ...]]


def maker(made: list[str], name: str, size: int = 4) -> tuple[str, Make]:
    """A key and its maker, which notes in `made` each time it makes the field."""
    def make() -> tuple[npt.NDArray[np.float32], ...]:
        made.append(name)
        return (np.zeros(size, dtype=np.float32),)
    return name, make


def test_a_field_is_made_once_for_its_key_and_held_read_only() -> None:
    fields, made = FieldCache(), list[str]()
    first = fields.field(*maker(made, "a"))
    again = fields.field(*maker(made, "a"))
    assert made == ["a"] and again[0] is first[0]
    assert not first[0].flags.writeable
    fields.field(*maker(made, "b"))
    assert made == ["a", "b"]


def test_the_least_recently_used_go_first_past_the_bytes_held(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bodies, "_KEPT_FIELD_BYTES", 3 * 400)  # three fields of 400 bytes
    fields, made = FieldCache(), list[str]()
    for name in ("a", "b", "c"):
        fields.field(*maker(made, name, 100))
    fields.field(*maker(made, "a", 100))  # used again: now the most recent
    fields.field(*maker(made, "d", 100))  # four past the bound: "b" goes
    fields.field(*maker(made, "a", 100))
    fields.field(*maker(made, "b", 100))
    assert made == ["a", "b", "c", "d", "b"]


def test_the_newest_field_is_held_even_alone_past_the_bound(
        monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(bodies, "_KEPT_FIELD_BYTES", 10)
    fields, made = FieldCache(), list[str]()
    fields.field(*maker(made, "big", 100))
    fields.field(*maker(made, "big", 100))
    assert made == ["big"]


@pytest.mark.parametrize(("xp", "fp"), [([0.034, 0.070, 0.109], [0.0, 1.0, 0.0]),
                                         ([-0.035, 0.0], [1.0, 0.0]),
                                         ([1.405, 1.718], [0.0, 1.0])])
def test_a_traced_surface_s_hat_is_np_interp_s_in_float32(xp: list[float], fp: list[float]
                                                           ) -> None:
    """bodies.traced: a level's hat over a float32 depth field (a blade's first hits, mm
    from its base, about −3 mm), in float32, within float32's rounding of np.interp of the
    defocus in float64 (the knots are taken off in two parts, so the steep hat keeps the
    depth's precision)."""
    focus = -3.1  # the focal plane's x from the base's, mm
    depth = (focus + np.random.default_rng(2).uniform(-0.1, 1.9, (40, 50))).astype(np.float32)
    roi = Roi(0, 0, 50, 40)
    got = bodies.traced(lambda r: depth, focus)(xp, np.array(fp))(roi)
    want = np.interp(depth.astype(np.float64) - focus, xp, fp)
    assert got.dtype == np.float32
    assert float(np.abs(got - want).max()) < 2e-7
    assert (got > 0).any() and (got < 1).any()
