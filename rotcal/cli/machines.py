"""Which machine a command runs on: the built-in virtual one (with a scene) or a config."""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rotcal.cli.common import UsageError
from rotcal.machine import AXIS_NAMES, AxisLimits, Machine

if TYPE_CHECKING:  # the drivers are imported only when a run needs them
    from rotcal.drivers.virtual.scene import Scene


def add_machine_arguments(p: argparse.ArgumentParser, scene: bool = True) -> None:
    p.add_argument("--machine", type=Path, metavar="CONFIG",
                   help="a machine configuration (TOML); default: the built-in virtual machine")
    if scene:
        p.add_argument("--scene", type=Path, metavar="SCENE",
                       help="the virtual machine's scene (TOML); default: "
                            "scenes/<program name>.toml beside the program")
        p.add_argument("--decimation", type=int, default=1, metavar="N",
                       help="virtual machine only: an N-times smaller sensor with the same "
                            "field of view (faster, for tests); default 1")


@dataclass
class MachineChoice:
    config: Path | None
    scene: Path | None
    decimation: int

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> MachineChoice:
        decimation = getattr(args, "decimation", 1)
        if decimation < 1:
            raise UsageError("--decimation must be a whole number of at least 1")
        return cls(args.machine, getattr(args, "scene", None), decimation)

    def scene_path(self, program: Path | None) -> Path | None:
        """The scene given, or the program's default (`scenes/<stem>.toml` beside it)."""
        if self.scene is not None:
            return self.scene
        if program is not None:
            default = program.parent / "scenes" / f"{program.stem}.toml"
            if default.is_file():
                return default
        return None

    def _scene(self, program: Path | None) -> Any:
        from rotcal.drivers.virtual import EXAMPLE_SCENE, SceneError, load_scene, parse_scene

        path = self.scene_path(program)
        try:
            if path is None:
                return parse_scene(EXAMPLE_SCENE, "<built-in example scene>")
            return load_scene(path)
        except SceneError as exc:
            raise UsageError(str(exc)) from None

    def limits(self, program: Path | None = None) -> dict[str, AxisLimits]:
        """Travel limits for the checker, without building (or connecting to) a machine."""
        if self.config is not None:
            from rotcal.drivers.config import ConfigError, checker_limits, load_machine_config

            scene = self._scene(program) if self.scene_path(program) else None
            try:
                return checker_limits(load_machine_config(self.config), scene)
            except ConfigError as exc:
                raise UsageError(str(exc)) from None
        cmm = self._scene(program).spec.cmm
        ranges = (cmm.x_range, cmm.y_range, cmm.z_range)
        return {a: AxisLimits(*r) for a, r in zip(AXIS_NAMES, ranges, strict=True)}

    def build(self, program: Path) -> tuple[Machine, dict[str, Any]]:
        """The machine, and what the run record's provenance says of it."""
        if self.config is not None:
            return self._configured(program)
        from rotcal.drivers.virtual import VirtualMachine

        scene = self._scene(program)
        machine = VirtualMachine(scene, decimation=self.decimation)
        provenance = {"machine": machine.describe(), **_scene_facts(scene),
                      "scene_file": str(self.scene_path(program) or "<built-in example>")}
        return machine, provenance


    def _configured(self, program: Path) -> tuple[Machine, dict[str, Any]]:
        from rotcal.drivers.config import ConfigError, build_machine, load_machine_config

        assert self.config is not None
        scene = self._scene(program) if self.scene_path(program) else None
        try:
            machine = build_machine(load_machine_config(self.config), scene=scene,
                                    decimation=self.decimation if self.decimation > 1 else None)
        except ConfigError as exc:
            raise UsageError(str(exc)) from None
        provenance = {"machine": machine.describe(), "machine_config": str(self.config),
                      **_scene_facts(machine.scene),
                      "scene_file": str(self.scene_path(program) or "<from the configuration>")}
        return machine, provenance


def _scene_facts(scene: Scene) -> dict[str, Any]:
    """What the run record says of a virtual scene: its content and both of its seeds."""
    return {"scene": scene.to_provenance(), "seed": scene.seeds.run,
            "machine_seed": scene.seeds.machine}
