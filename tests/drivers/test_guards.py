"""The guards between program and drivers: the followers that keep the virtual world where
the real parts stand, the camera that stamps its frames with the readings (the limiting
guards are tested through composed machines, in test_compose.py)."""

from __future__ import annotations

from collections.abc import Mapping

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rotcal.drivers.config import CameraSection
from rotcal.drivers.guards import FollowingAxes, StampedCamera
from rotcal.drivers.virtual import EXAMPLE_SCENE, VirtualMachine, parse_scene
from rotcal.drivers.virtual.axes import VirtualAxes
from rotcal.machine import MachineError, Window

SCENE = parse_scene(EXAMPLE_SCENE, "example")
TOLERANCE_MM = 0.002


def new_axes(text: str = EXAMPLE_SCENE) -> VirtualAxes:
    return VirtualMachine(parse_scene(text, "scene"), decimation=16).axes


targets = st.dictionaries(
    st.sampled_from("XYZ"), st.floats(10.0, 190.0).map(lambda v: round(v, 4)), min_size=1)


@settings(max_examples=10, deadline=None)
@given(st.lists(targets, min_size=1, max_size=6))
def test_a_world_following_a_served_twin_stands_where_the_all_virtual_axes_stand(
    moves: list[dict[str, float]],
) -> None:
    """The same scene and seed on both sides: the world, given the same commands, draws the
    same settling scatter, so it stands exactly where an all-virtual machine would."""
    real, world, alone = new_axes(), new_axes(), new_axes()
    following = FollowingAxes(real, world, TOLERANCE_MM)
    for move in moves:
        following.move_to(move)
        alone.move_to(move)
    following.home()
    alone.home()
    assert (world._true_position_mm() == alone._true_position_mm()).all()
    assert all(world.read(n) == real.read(n) == following.read(n) for n in "XYZ")


def test_a_world_apart_from_the_real_axes_is_put_where_they_read() -> None:
    """A real CMM homes elsewhere than the scene's virtual one: the world follows it."""
    real = new_axes(EXAMPLE_SCENE.replace("home = [0.0, 0.0, 200.0]", "home = [100.0, 50.0, 0.0]"))
    world = new_axes()
    following = FollowingAxes(real, world, TOLERANCE_MM)
    following.home()
    assert all(abs(world.read(n) - real.read(n)) <= TOLERANCE_MM for n in "XYZ")
    assert world.read("X") == pytest.approx(100.0, abs=TOLERANCE_MM)


class StallingAxes(VirtualAxes):
    """Axes that stop halfway and fail, as a real CMM hitting an obstacle does."""

    def move_to(self, targets: Mapping[str, float]) -> None:
        halfway = {n: (self.read(n) + t) / 2 for n, t in targets.items()}
        super().move_to(halfway)
        raise MachineError("CMM", "stopped by a collision")


def test_after_a_failed_move_the_world_stands_where_the_real_axes_stopped() -> None:
    seeded = new_axes()
    real = StallingAxes(SCENE.spec.cmm, SCENE.spec.errors, SCENE.seeds, seeded._clock)
    world = new_axes()
    following = FollowingAxes(real, world, TOLERANCE_MM)
    start = real.read("X")
    with pytest.raises(MachineError, match="collision"):
        following.move_to({"X": start + 100.0})
    assert world.read("X") == pytest.approx(start + 50.0, abs=TOLERANCE_MM)
    assert abs(world.read("X") - real.read("X")) <= TOLERANCE_MM


def test_locks_and_limits_are_the_real_axes() -> None:
    real, world = new_axes(), new_axes()
    following = FollowingAxes(real, world, TOLERANCE_MM)
    following.lock("Y")
    assert real.is_locked("Y") and not world.is_locked("Y") and following.is_locked("Y")
    with pytest.raises(MachineError, match="locked"):
        following.move_to({"Y": 20.0})
    following.unlock("Y")
    assert following.limits("Z") == real.limits("Z")


def test_a_stamped_camera_reads_the_window_asked_and_stamps_it() -> None:
    """The camera under it reads the window (issue 20); the frame carries the readings."""
    vm = VirtualMachine(SCENE, decimation=16)
    camera = StampedCamera(vm.camera, vm.axes, vm.table, CameraSection())
    vm.axes.move_to({"X": 150.0, "Y": 120.0})
    window = Window(8, 4, 32, 16, camera.shape)
    frame = camera.capture(window)
    assert frame.window == window and frame.pixels.shape == (16, 32)
    assert frame.readings_mm == {n: vm.axes.read(n) for n in "XYZ"}
    assert frame.table_deg == vm.table.read_angle()
