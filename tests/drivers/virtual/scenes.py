"""Scene text for the virtual-machine tests: small sensors, and noise off when asked."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from rotcal.drivers.virtual import Scene, VirtualMachine, parse_scene

PAPER_ORIGIN = np.array([204.8328, 278.4686, -10.2804])
K_MM = 1.15e-3  # nominal pixel size at full resolution
DECIMATION = 4  # 512 × 384 px, same field of view


def scene_text(objects: str = "", *, errors: bool = False, texture: bool = True,
               seed: int = 7, axis: str = "", extra: str = "") -> str:
    """A scene: paper axis unless `axis` (TOML lines of [axis]) is given."""
    body = f"seed = {seed}\n[axis]\n{axis or 'origin = [204.8328, 278.4686, -10.2804]'}\n"
    body += f"[errors]\nenabled = {'true' if errors else 'false'}\n{extra}\n"
    if not objects:
        objects = ('[[objects]]\nkind = "cuboid"\nsize = [20.0, 40.0, 30.0]\n'
                   'position = [0.0, 0.0]\n')
    if not texture:
        objects = objects.replace("[[objects]]\n", "[[objects]]\ntexture_rms = 0.0\n")
    return body + objects


def machine(text: str, decimation: int = DECIMATION) -> VirtualMachine:
    return VirtualMachine(parse_scene(text, "test.toml"), decimation=decimation)


def scene(text: str) -> Scene:
    return parse_scene(text, "test.toml")


def step_fraction(pixels: npt.NDArray[np.integer], dark: float, bright: float
                  ) -> npt.NDArray[np.float64]:
    """Pixel values as the covered fraction between two flat levels."""
    return (pixels.astype(np.float64) - dark) / (bright - dark)
