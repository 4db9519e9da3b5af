"""The composed machine: protocol, frames, determinism, and the truth kept out of reach."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual import VirtualMachine, parse_scene
from rotcal.drivers.virtual.machine import reveal_truth
from rotcal.machine import Camera, Frame, Machine
from tests.drivers.virtual.scenes import PAPER_ORIGIN, machine, scene_text


def session(vm: VirtualMachine) -> tuple[list[bytes], list[dict[str, float]]]:
    """A fixed little sequence of commands; the images and readings it gives."""
    images, readings = [], []
    for angle, dy in ((0.0, 20.3), (180.0, -20.2), (37.5, 0.0)):
        vm.table.rotate_to(angle)
        vm.axes.move_to({"X": float(PAPER_ORIGIN[0] - 10), "Y": float(PAPER_ORIGIN[1] + dy),
                         "Z": float(PAPER_ORIGIN[2] + 15)})
        frame = vm.camera.capture()
        images.append(frame.pixels.tobytes())
        readings.append(dict(frame.readings_mm) | {"table": frame.table_deg})
    return images, readings


def test_same_scene_and_seed_give_byte_identical_images() -> None:
    text = scene_text(errors=True, seed=42)
    first, second = session(machine(text)), session(machine(text))
    assert first == second
    other = session(machine(scene_text(errors=True, seed=43)))
    assert other[0] != first[0]


def _made(vm: VirtualMachine) -> tuple[float, float, list[tuple[float, float, float]]]:
    """What a machine is: its true pixel size, roll and scale errors."""
    truth = reveal_truth(vm)
    return truth.pixel_mm, truth.roll_rad, [
        (s.linear_ppm, s.period_mm, s.phase_rad) for s in truth.scales.values()]


def test_one_machine_seed_is_one_machine_whatever_the_run_seed() -> None:
    first = machine(scene_text(errors=True, seed=42).replace(
        "seed = 42\n", "seed = 42\nmachine_seed = 5\n"))
    second = machine(scene_text(errors=True, seed=43).replace(
        "seed = 43\n", "seed = 43\nmachine_seed = 5\n"))
    assert _made(first) == _made(second)
    assert session(first)[0][0] != session(second)[0][0]  # the noise is the run's


def test_a_scene_without_machine_seed_is_the_machine_of_its_seed() -> None:
    implicit = machine(scene_text(errors=True, seed=42))
    explicit = machine(scene_text(errors=True, seed=42).replace(
        "seed = 42\n", "seed = 42\nmachine_seed = 42\n"))
    other = machine(scene_text(errors=True, seed=43))
    assert _made(implicit) == _made(explicit) != _made(other)
    assert session(implicit) == session(explicit)


def test_the_virtual_machine_is_a_machine() -> None:
    vm = machine(scene_text(errors=True))
    assert isinstance(vm, Machine)
    assert isinstance(vm.camera, Camera)
    assert vm.camera.shape == (384, 512)
    assert math.isclose(vm.camera.pixel_size_mm, 4 * 1.15e-3)
    vm.stop()


def test_frames_carry_readings_and_bit_depth() -> None:
    for depth, dtype in ((8, np.uint8), (12, np.uint16), (16, np.uint16)):
        vm = machine(scene_text(extra=f"[camera]\nbit_depth = {depth}\n"))
        vm.axes.move_to({"X": 194.8328, "Y": 278.4686, "Z": 4.7196})
        frame = vm.camera.capture()
        assert isinstance(frame, Frame)
        assert frame.pixels.dtype == dtype and frame.bit_depth == depth
        assert int(frame.pixels.max()) <= 2 ** depth - 1
        assert frame.readings_mm == {"X": 194.833, "Y": 278.4685, "Z": 4.7195}


def test_full_resolution_is_the_paper_sensor() -> None:
    vm = VirtualMachine(parse_scene(scene_text()))
    assert vm.camera.shape == (1536, 2048)
    assert vm.camera.pixel_size_mm == 1.15e-3


def test_capture_advances_the_clock_by_exposure_and_the_sensor_s_readout() -> None:
    """A whole frame: 5 ms exposure, then 1536 + 46 rows of 5.98 µs (the IMX252 at 12 bits),
    longer than the link's 8 ms (docs/virtual-machine.md, "Frame time"); the decimated
    sensor stands for the whole one."""
    vm = machine(scene_text())
    start = vm.clock_s()
    vm.camera.capture()
    assert math.isclose(vm.clock_s() - start, 0.005 + (1536 + 46) * 5.98e-6)


def public_values(obj: Any, depth: int = 0) -> list[Any]:
    """Every value reachable through public attributes and properties (not methods)."""
    out: list[Any] = []
    for name in dir(obj):
        if name.startswith("_"):
            continue
        value = getattr(obj, name)
        if callable(value):
            continue
        out.append(value)
        if depth < 2 and hasattr(value, "__dict__"):
            out += public_values(value, depth + 1)
    return out


def numbers_in(values: list[Any]) -> list[float]:
    found: list[float] = []
    for v in values:
        if isinstance(v, float | int) and not isinstance(v, bool):
            found.append(float(v))
        elif isinstance(v, np.ndarray) and v.dtype.kind == "f":
            found += [float(x) for x in v.ravel()[:1000]]
        elif isinstance(v, tuple | list):
            found += numbers_in(list(v))
        elif isinstance(v, dict):
            found += numbers_in(list(v.values()))
    return found


def assert_truth_hidden(vm: VirtualMachine, secrets: list[float]) -> None:
    """No secret is among the numbers of describe() or of any public attribute."""
    parts = (vm, vm.axes, vm.table, vm.camera)
    reachable = numbers_in([vm.describe(), *(v for p in parts for v in public_values(p))])
    for secret in secrets:
        assert all(not math.isclose(n, secret, rel_tol=1e-12) for n in reachable), secret


axes = st.tuples(st.floats(150.0, 350.0), st.floats(150.0, 350.0), st.floats(-50.0, 50.0))
tilts = st.tuples(st.floats(0.0, 0.05), st.floats(0.0, 360.0))
blocks = st.tuples(st.floats(5.0, 40.0), st.floats(5.0, 40.0), st.floats(3.0, 40.0))


@given(axes, tilts, blocks, st.tuples(st.floats(-10.0, 10.0), st.floats(-10.0, 10.0)),
       st.floats(-20.0, 20.0), st.floats(0.5, 5.0), st.floats(0.0, 360.0),
       st.integers(0, 2 ** 40))
def test_drawn_scenes_load_render_and_keep_the_truth_hidden(
        origin: tuple[float, float, float], tilt: tuple[float, float],
        size: tuple[float, float, float], position: tuple[float, float], yaw: float,
        pin_mm: float, angle: float, seed: int) -> None:
    t, az = math.radians(tilt[0]), math.radians(tilt[1])
    d = [math.sin(t) * math.cos(az), math.sin(t) * math.sin(az), math.cos(t)]
    origin = (origin[0] + 0.01371, origin[1] + 0.02939, origin[2] + 0.03113)  # no round values
    text = (f"seed = {seed}\n[axis]\norigin = [{origin[0]!r}, {origin[1]!r}, {origin[2]!r}]\n"
            f"direction = [{d[0]!r}, {d[1]!r}, {d[2]!r}]\n"
            f'[[objects]]\nkind = "cuboid"\nsize = [{size[0]!r}, {size[1]!r}, {size[2]!r}]\n'
            f"position = [{position[0]!r}, {position[1]!r}]\nyaw_deg = {yaw!r}\n"
            f'[[objects]]\nkind = "cylinder"\nsize = [{pin_mm!r}, 20.0]\n'
            f"position = [60.0, 0.0]\n")
    vm = VirtualMachine(parse_scene(text, "drawn.toml"), decimation=8)
    vm.table.rotate_to(angle)
    vm.axes.move_to({"X": origin[0] - 12.0, "Y": origin[1] + 0.37, "Z": origin[2] + 2.13})
    frame = vm.camera.capture()
    assert frame.pixels.shape == (192, 256) and frame.pixels.dtype == np.uint16
    assert 0 < int(frame.pixels.max()) <= 4095
    truth = reveal_truth(vm)
    assert_truth_hidden(vm, [*origin, *truth.focal_point_mm.tolist(), truth.table_deg,
                             truth.pixel_mm])
