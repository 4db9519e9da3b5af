"""The virtual four-axis vision CMM (issue 4): scene files, world, optics, machine.

    scene = load_scene("programs/scenes/calibrate_axis.toml")
    vm = VirtualMachine(scene)            # a rotcal.machine.Machine
"""

from rotcal.drivers.virtual.machine import VirtualMachine
from rotcal.drivers.virtual.scene import Scene, SceneError, load_scene, parse_scene
from rotcal.drivers.virtual.scene_example import EXAMPLE_SCENE

__all__ = ["EXAMPLE_SCENE", "Scene", "SceneError", "VirtualMachine", "load_scene",
           "parse_scene"]
