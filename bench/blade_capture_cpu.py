"""CPU ms a capture of measure_holes' drilled blade, at its Ø1.2 mm hole H3 (the pose of
tests/drivers/virtual/test_camera.py): the whole frame, the strip of columns through the
hole (528 × 1536 sensor px, measure_holes' coarse focus) and the band window above it
(272 × 184 sensor px, its fine focus), in a focus scan (X in 5 µm steps about the face:
what the camera keeps, it keeps) and at a new pose (Y 0.5 µm on each time).

    python -m bench.blade_capture_cpu [DECIMATION [REPEATS]]     (defaults: 2, 9)

The median of REPEATS captures after one untimed, the process's CPU time (user + system,
cv2's threads included). Not part of `bench.run`: a check of the renderer's speed to run
before and after a change (docs/virtual-machine.md, "The drilled blade").
"""

from __future__ import annotations

import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

from rotcal.drivers.virtual import VirtualMachine, load_scene
from rotcal.machine import Window

SCENE = Path(__file__).resolve().parents[1] / "programs" / "scenes" / "measure_holes.toml"
H3 = {"X": 202.652, "Y": 279.237, "Z": 1.7195}  # the blade's face in focus above H3
H3_TABLE_DEG = 70.00122913045558
STRIP_PX = (760, 0, 528, 1536)  # u0, v0, width, height on the full sensor
BAND_PX = (888, 0, 272, 184)


def ms_a_capture(vm: VirtualMachine, step: Callable[[int], object], window: Window | None,
                 repeats: int) -> float:
    """Median CPU ms of `repeats` captures of `window`, `step(i)` (untimed) before each."""
    step(-1)
    vm.camera.capture(window)
    times = []
    for i in range(repeats):
        step(i)
        t0 = time.process_time()
        vm.camera.capture(window)
        times.append(time.process_time() - t0)
    return 1e3 * statistics.median(times)


def main(decimation: int = 2, repeats: int = 9) -> None:
    vm = VirtualMachine(load_scene(SCENE), decimation=decimation)
    vm.table.rotate_to(H3_TABLE_DEG)
    vm.axes.move_to(H3)
    def window(px: tuple[int, int, int, int]) -> Window:
        u0, v0, width, height = (n // decimation for n in px)
        return Window(u0, v0, width, height, vm.camera.shape)

    strip, band = window(STRIP_PX), window(BAND_PX)

    def scan(i: int) -> None:
        vm.axes.move_to({"X": H3["X"] + 0.005 * (i % 9 - 4)})

    def new_pose(i: int) -> None:
        vm.axes.move_to({"X": H3["X"], "Y": H3["Y"] + 0.0005 * (i + 2)})

    for name, part in (("whole frame", None), ("strip", strip), ("band", band)):
        for what, step in (("focus scan", scan), ("new pose", new_pose)):
            vm.axes.move_to(H3)
            ms = ms_a_capture(vm, step, part, repeats)
            print(f"decimation {decimation}, {name}, {what}: {ms:.1f} ms CPU a capture",
                  flush=True)


if __name__ == "__main__":
    main(*(int(a) for a in sys.argv[1:3]))
