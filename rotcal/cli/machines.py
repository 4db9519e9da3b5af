"""Which machine a command runs on: the built-in virtual one (with a scene) or a config.

A run's virtual parts see the scene named by `--scene`, else `scenes/<program name>.toml`
beside the program, else (with `--machine`) the configuration's `[virtual] scene`. The
built-in example scene is used only when asked for, `--scene example`; a program that uses
the machine with no scene found is refused, naming the places looked at. A program that
never touches the machine runs with none (`NoMachine`).
"""

from __future__ import annotations

import argparse
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, NoReturn

from rotcal.cli.common import UsageError
from rotcal.machine import AXIS_NAMES, AxisLimits, Frame, Machine, MachineError, Window

if TYPE_CHECKING:  # the drivers are imported only when a run needs them
    from rotcal.drivers.config import MachineConfig
    from rotcal.drivers.virtual.scene import CmmSpec, Scene

EXAMPLE = "example"  # --scene example: the built-in example scene


def add_machine_arguments(p: argparse.ArgumentParser, scene: bool = True) -> None:
    p.add_argument("--machine", type=Path, metavar="CONFIG",
                   help="a machine configuration (TOML); default: the built-in virtual machine")
    if scene:
        p.add_argument("--scene", metavar="SCENE",
                       help="the virtual machine's scene (TOML), or 'example' for the built-in "
                            "example scene; default: scenes/<program name>.toml beside the "
                            "program")
        p.add_argument("--decimation", type=int, default=1, metavar="N",
                       help="virtual machine only: an N-times smaller sensor with the same "
                            "field of view (faster, for tests); default 1")


def default_scene(program: Path) -> Path:
    return program.parent / "scenes" / f"{program.stem}.toml"


@dataclass
class MachineChoice:
    config: Path | None
    scene: Path | None
    decimation: int
    example: bool = False  # --scene example

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> MachineChoice:
        decimation = getattr(args, "decimation", 1)
        if decimation < 1:
            raise UsageError("--decimation must be a whole number of at least 1")
        scene = getattr(args, "scene", None)
        example = scene == EXAMPLE
        return cls(args.machine, None if scene is None or example else Path(scene),
                   decimation, example)

    @property
    def asked(self) -> bool:
        """Whether a machine or a scene was named on the command line."""
        return self.config is not None or self.scene is not None or self.example

    def scene_path(self, program: Path | None) -> Path | None:
        """The scene given, or the program's default (`scenes/<stem>.toml` beside it)."""
        if self.scene is not None:
            return self.scene
        if program is not None and default_scene(program).is_file():
            return default_scene(program)
        return None

    def missing_scene(self, program: Path) -> str | None:
        """Why a run of `program` has no scene, naming every place looked at; None when it
        has one (given, beside the program, the configuration's, or the example asked for)."""
        if self.example or self.scene_path(program) is not None:
            return None
        looked = [str(default_scene(program))]
        if self.config is not None:
            if self._config().spec.virtual.scene is not None:
                return None
            looked.append(f"the [virtual] scene of {self.config} (not set)")
        return (f"no scene for {program}: looked for {' and '.join(looked)}; give one with "
                f"--scene FILE, or --scene {EXAMPLE} for the built-in example scene")

    def _scene(self, program: Path | None) -> Scene | None:
        """The scene chosen for `program`; None when none is given or found."""
        from rotcal.drivers.virtual import EXAMPLE_SCENE, SceneError, load_scene, parse_scene

        path = self.scene_path(program)
        try:
            if self.example:
                return parse_scene(EXAMPLE_SCENE, "<built-in example scene>")
            return None if path is None else load_scene(path)
        except SceneError as exc:
            raise UsageError(str(exc)) from None

    def _config(self) -> MachineConfig:
        from rotcal.drivers.config import ConfigError, load_machine_config

        assert self.config is not None
        try:
            return load_machine_config(self.config)
        except ConfigError as exc:
            raise UsageError(str(exc)) from None

    def limits(self, program: Path | None = None) -> dict[str, AxisLimits]:
        """Travel limits for the checker, without building (or connecting to) a machine:
        the chosen scene's CMM, else the virtual CMM's default travel (a run without a
        scene is refused later, when its program turns out to use the machine). A
        decimation the scene's camera cannot take is refused here, before anything is
        built."""
        from rotcal.drivers.virtual import SceneError
        from rotcal.drivers.virtual.scene import CmmSpec

        scene = self._scene(program)
        if self.config is not None:
            from rotcal.drivers.compose import checker_limits, scene_for
            from rotcal.drivers.config import ConfigError

            try:
                config = self._config()
                given_by, decimation = "--decimation", self.decimation
                if decimation == 1:  # the configuration's own, then
                    given_by = f"{self.config}: key 'virtual.decimation'"
                    decimation = config.spec.virtual.decimation
                _check_decimation(scene_for(config, scene), decimation, given_by)
                return checker_limits(config, scene)
            except (ConfigError, SceneError) as exc:  # the configuration's own scene, too
                raise UsageError(str(exc)) from None
        _check_decimation(scene, self.decimation, "--decimation")
        return travel(scene.spec.cmm if scene is not None else CmmSpec())

    def build(self, program: Path) -> tuple[Machine, dict[str, Any]]:
        """The machine, and what the run record's provenance says of it."""
        if self.config is not None:
            return self._configured(program)
        from rotcal.drivers.virtual import VirtualMachine

        scene = self._scene(program)
        if scene is None:
            raise UsageError(self.missing_scene(program) or "no scene")
        machine = VirtualMachine(scene, decimation=self.decimation)
        provenance = {"machine": machine.describe(), **_scene_facts(scene),
                      "scene_file": str(self.scene_path(program) or "<built-in example>")}
        return machine, provenance

    def _configured(self, program: Path) -> tuple[Machine, dict[str, Any]]:
        from rotcal.drivers.compose import build_machine
        from rotcal.drivers.config import ConfigError
        from rotcal.drivers.virtual import SceneError

        scene = self._scene(program)
        try:
            machine = build_machine(self._config(), scene=scene,
                                    decimation=self.decimation if self.decimation > 1 else None)
        except (ConfigError, SceneError) as exc:
            raise UsageError(str(exc)) from None
        given = "<built-in example>" if self.example else self.scene_path(program)
        provenance = {"machine": machine.describe(), "machine_config": str(self.config),
                      **_scene_facts(machine.scene),
                      "scene_file": str(given or "<from the configuration>")}
        return machine, provenance


def travel(cmm: CmmSpec) -> dict[str, AxisLimits]:
    ranges = (cmm.x_range, cmm.y_range, cmm.z_range)
    return {a: AxisLimits(*r) for a, r in zip(AXIS_NAMES, ranges, strict=True)}


def _check_decimation(scene: Scene | None, decimation: int, given_by: str) -> None:
    """Refuse a decimation the scene's camera cannot take; without a scene there is nothing
    to check (a run that needs one is refused for that)."""
    from rotcal.drivers.virtual.machine import decimation_problem

    problem = None if scene is None else decimation_problem(scene, decimation)
    if problem is not None:
        raise UsageError(f"{given_by}: {problem}")


def _scene_facts(scene: Scene) -> dict[str, Any]:
    """What the run record says of a virtual scene: its content and both of its seeds."""
    return {"scene": scene.to_provenance(), "seed": scene.seeds.run,
            "machine_seed": scene.seeds.machine}


NO_MACHINE_PROVENANCE: dict[str, Any] = {
    "machine": {"kind": "none", "why": "the program never uses the machine"}}


def _unused() -> NoReturn:
    raise MachineError("machine", "this run has no machine: its program was judged never to "
                       "use one", hint="a bug in rotcal; please report it with the program")


class NoMachine:
    """The machine of a run whose program never touches one (decided before the run, from
    the program): no axis is locked, there is nothing to stop, and machine time stays 0 s.
    Any other use is a MachineError, since it would mean that decision was wrong."""

    @property
    def axes(self) -> NoMachine:
        return self

    @property
    def table(self) -> NoMachine:
        return self

    @property
    def camera(self) -> NoMachine:
        return self

    def stop(self) -> None:
        """Nothing moves, so there is nothing to stop."""

    def clock_s(self) -> float:
        return 0.0

    def take_notices(self) -> list[str]:
        return []

    def describe(self) -> dict[str, Any]:
        return dict(NO_MACHINE_PROVENANCE["machine"])

    # LinearAxes: only the run's opening "unlock any locked axis" reaches these
    @property
    def names(self) -> tuple[str, ...]:
        return ()

    def is_locked(self, axis: str) -> bool:
        return False

    def limits(self, axis: str) -> AxisLimits:
        _unused()

    def move_to(self, targets: Mapping[str, float]) -> None:
        _unused()

    def read(self, axis: str) -> float:
        _unused()

    def lock(self, axis: str) -> None:
        _unused()

    def unlock(self, axis: str) -> None:
        _unused()

    def home(self) -> None:
        _unused()

    # RotaryTable and Camera
    def rotate_to(self, angle_deg: float) -> None:
        _unused()

    def read_angle(self) -> float:
        _unused()

    @property
    def shape(self) -> tuple[int, int]:
        _unused()

    @property
    def pixel_size_mm(self) -> float:
        _unused()

    def capture(self, window: Window | None = None) -> Frame:
        _unused()
