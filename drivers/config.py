"""Machine configuration (TOML) -> a composed `rotcal.machine.Machine`.

A configuration says which driver serves each part, where it is, and its limits, speeds and
timeouts; `programs/machines/*.toml` are commented examples and docs/drivers.md the full
format. Unknown keys and bad values are a `ConfigError` naming the file and the key; every
number has a range (docs/drivers.md), so that a mistaken 1e308 is refused on load rather than
overflowing a socket's timeout mid-run, and the file is bounded (`CONFIG_LIMITS`).

Composition, not inheritance: the virtual parts come from one `VirtualMachine` (built from
the scene), the others from their drivers. When the table is real (Modbus) and the camera
virtual, the virtual world's table follows the real table's encoder after every move, so
the virtual camera sees the artifact where the real table put it. Every table target is
checked against the configured limits here, whatever the driver (safety, issue 6 part 7).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, field_validator, model_validator

from rotcal.drivers.cameras import ImageOrientation, OpenCVCamera, ReplayCamera
from rotcal.drivers.modbus_registers import DEFAULT_COUNTS_PER_TURN, RegisterMap
from rotcal.drivers.modbus_table import (
    MAX_CONNECT_RETRIES,
    MAX_MOVE_TIMEOUT_S,
    MAX_POLL_INTERVAL_S,
    MAX_REQUEST_TIMEOUT_S,
    MAX_RETRY_DELAY_S,
    AngleLimits,
    ModbusTable,
    ModbusTableSettings,
    check_register_fit,
    check_target,
    is_host,
)
from rotcal.drivers.toml_input import InputLimits, first_error, load_toml, read_input
from rotcal.drivers.virtual import Scene, VirtualMachine, load_scene
from rotcal.drivers.virtual.machine import decimation_problem
from rotcal.drivers.virtual.scene import CmmSpec
from rotcal.machine import (
    AXIS_NAMES,
    AxisLimits,
    Camera,
    Frame,
    LinearAxes,
    MachineError,
    RotaryTable,
)

Address = Annotated[int, Field(ge=0, le=65534)]
ImageAxis = Literal["+Y", "-Y", "+Z", "-Z"]
CONFIG_LIMITS = InputLimits("machine configuration")


class ConfigError(Exception):
    """A machine configuration that cannot be used; the message names the file and key."""


class _Section(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, frozen=True, allow_inf_nan=False)


class RegistersSection(_Section):
    target_angle: Address = 0
    actual_angle: Address = 2
    command: Address = 4
    status: Address = 5
    fault_code: Address = 6
    speed: Address = 7
    word_order: Literal["big", "little"] = "big"
    counts_per_turn: Annotated[int, Field(ge=1, le=2**31)] = DEFAULT_COUNTS_PER_TURN

    @model_validator(mode="after")
    def _no_overlap(self) -> RegistersSection:
        self.register_map()  # raises ValueError on overlapping registers
        return self

    def register_map(self) -> RegisterMap:
        return RegisterMap(**self.model_dump())


class ModbusSection(_Section):
    host: str = "127.0.0.1"
    port: Annotated[int, Field(ge=1, le=65535)] = 502
    device_id: Annotated[int, Field(ge=0, le=255)] = 1
    request_timeout_s: Annotated[float, Field(gt=0.0, le=MAX_REQUEST_TIMEOUT_S)] = 1.0
    connect_retries: Annotated[int, Field(ge=1, le=MAX_CONNECT_RETRIES)] = 3
    retry_delay_s: Annotated[float, Field(ge=0.0, le=MAX_RETRY_DELAY_S)] = 0.5
    poll_interval_s: Annotated[float, Field(gt=0.0, le=MAX_POLL_INTERVAL_S)] = 0.02
    in_position_tolerance_deg: Annotated[float, Field(ge=0.0, le=1.0)] = 0.01
    registers: RegistersSection = RegistersSection()

    @field_validator("host")
    @classmethod
    def _names_a_host(cls, host: str) -> str:
        if not is_host(host):
            raise ValueError("must name the controller: an IP address or a host name, "
                             "without spaces (an empty host would mean this computer)")
        return host


class TableSection(_Section):
    driver: Literal["virtual", "modbus"] = "virtual"
    limits_deg: tuple[float, float] = (-360.0, 360.0)
    home_deg: float = 0.0
    # written to a Modbus controller (the virtual one: the scene's)
    speed_deg_s: Annotated[float, Field(gt=0.0, le=3600.0)] = 30.0
    move_timeout_s: Annotated[float, Field(gt=0.0, le=MAX_MOVE_TIMEOUT_S)] = 60.0
    modbus: ModbusSection | None = None

    @model_validator(mode="after")
    def _consistent(self) -> TableSection:
        lower, upper = self.limits_deg
        if not (math.isfinite(lower) and math.isfinite(upper) and lower < upper):
            raise ValueError(f"limits_deg {list(self.limits_deg)} must be finite and increasing")
        if not lower <= self.home_deg <= upper:
            raise ValueError(f"home_deg {self.home_deg} is outside limits_deg")
        if (self.driver == "modbus") != (self.modbus is not None):
            raise ValueError("[table.modbus] is needed for driver = \"modbus\" and only then")
        if self.modbus is not None:
            check_register_fit(self.modbus.registers.register_map(), self.limits(),
                               self.speed_deg_s)
        return self

    def limits(self) -> AngleLimits:
        return AngleLimits(*self.limits_deg)


class AxesSection(_Section):
    driver: Literal["virtual"] = "virtual"
    # optional limits tighter than the machine's travel, mm: X = [lower, upper]
    limits_mm: dict[Literal["X", "Y", "Z"], tuple[float, float]] = {}

    def limits_by_axis(self) -> dict[str, tuple[float, float]]:
        return {str(axis): limits for axis, limits in self.limits_mm.items()}

    @model_validator(mode="after")
    def _ordered(self) -> AxesSection:
        for axis, (lower, upper) in self.limits_mm.items():
            if not (math.isfinite(lower) and math.isfinite(upper) and lower < upper):
                raise ValueError(f"limits_mm.{axis} must be finite and increasing")
        return self


class OpenCVSection(_Section):
    source: int | str = 0  # device index, or a URL or video file
    exposure: float | None = None  # in the backend's units
    gain: float | None = None
    bit_depth: Literal[8, 12, 16] | None = None  # significant bits, when not the pixel type's

    @field_validator("source")
    @classmethod
    def _names_a_camera(cls, source: int | str) -> int | str:
        if isinstance(source, int) and not 0 <= source < 2**31:
            # a negative index crashes some OpenCV builds outright
            raise ValueError("a device index must be from 0 to 2^31 - 1")
        if source == "":
            raise ValueError("an empty source names no camera: give a device index, a URL "
                             "or a video file")
        return source


class ReplaySection(_Section):
    folder: str  # relative to the configuration file
    loop: bool = False


class CameraSection(_Section):
    driver: Literal["virtual", "opencv", "replay"] = "virtual"
    # nominal k; the virtual camera's is the scene's
    pixel_size_mm: Annotated[float, Field(gt=0.0, le=0.1)] | None = None
    # the lens's data sheet, for the autofocus; the virtual camera's come from the scene
    depth_of_field_mm: Annotated[float, Field(gt=0.0, le=100.0)] | None = None
    # blur σ at best focus, in nominal pixels
    in_focus_blur_px: Annotated[float, Field(gt=0.0, le=100.0)] | None = None
    u_axis: ImageAxis = "-Y"  # the machine direction image columns grow along
    v_axis: ImageAxis = "-Z"  # and rows
    opencv: OpenCVSection | None = None
    replay: ReplaySection | None = None

    @model_validator(mode="after")
    def _consistent(self) -> CameraSection:
        for name in ("opencv", "replay"):
            if (self.driver == name) != (getattr(self, name) is not None):
                raise ValueError(f"[camera.{name}] is needed for driver = \"{name}\" and only then")
        if self.driver == "virtual":
            if self.pixel_size_mm is not None:
                raise ValueError("the virtual camera's pixel size is the scene's camera.pixel_size")
            if self.depth_of_field_mm is not None or self.in_focus_blur_px is not None:
                raise ValueError("the virtual camera's lens data come from the scene's camera")
            if (self.u_axis, self.v_axis) != ("-Y", "-Z"):
                raise ValueError("the virtual camera is mounted as the conventions say")
        elif self.pixel_size_mm is None:
            raise ValueError(f"pixel_size_mm (nominal k) is needed for driver = \"{self.driver}\"")
        ImageOrientation(self.u_axis, self.v_axis)
        return self


class VirtualSection(_Section):
    scene: str | None = None  # scene file, relative to the configuration file
    decimation: Annotated[int, Field(ge=1, le=64)] = 1


class MachineSection(_Section):
    name: str = ""
    virtual: VirtualSection = VirtualSection()
    axes: AxesSection = AxesSection()
    table: TableSection = TableSection()
    camera: CameraSection = CameraSection()


@dataclass(frozen=True)
class MachineConfig:
    """A checked configuration and the file it came from (relative paths resolve there)."""

    spec: MachineSection
    source: Path

    def resolve(self, relative: str) -> Path:
        path = Path(relative)
        return path if path.is_absolute() else self.source.parent / path


def parse_machine_config(text: str, source: Path) -> MachineConfig:
    """Check a configuration given as TOML text; `source` names it and anchors paths."""
    raw = load_toml(text, source, ConfigError, CONFIG_LIMITS)
    try:
        spec = MachineSection.model_validate(raw)
    except ValidationError as exc:
        key, message = first_error(exc)
        raise ConfigError(f"{source}: key '{key}': {message}") from None
    return MachineConfig(spec=spec, source=source)


def load_machine_config(path: str | Path) -> MachineConfig:
    p = Path(path)
    return parse_machine_config(read_input(p, CONFIG_LIMITS, ConfigError), p)


# -- guards and adapters the composition puts between the program and the drivers ---------


class LimitedTable:
    """A table that refuses targets outside the configured limits before its driver sees them."""

    def __init__(self, table: RotaryTable, limits: AngleLimits, device: str) -> None:
        self._table, self.limits, self.device = table, limits, device

    def rotate_to(self, angle_deg: float) -> None:
        check_target(self.device, angle_deg, self.limits)
        self._table.rotate_to(angle_deg)

    def read_angle(self) -> float:
        return self._table.read_angle()

    def home(self) -> None:
        self._table.home()


class FollowingTable:
    """A real table driving the virtual world's table: after every move (or failed move),
    the world's table is put where the real encoder says, so virtual images match it."""

    def __init__(self, real: ModbusTable, world: RotaryTable) -> None:
        self.real, self._world = real, world

    def rotate_to(self, angle_deg: float) -> None:
        try:
            self.real.rotate_to(angle_deg)
        finally:
            self._follow()

    def read_angle(self) -> float:
        return self.real.read_angle()

    def home(self) -> None:
        self.rotate_to(self.real.settings.home_deg)

    def _follow(self) -> None:
        try:
            angle_deg = self.real.read_angle()
        except MachineError:
            return  # the real table's own error says what went wrong
        self._world.rotate_to(angle_deg)


class LimitedAxes:
    """Linear axes whose configured limits (tighter than travel) are enforced before moving."""

    def __init__(self, axes: LinearAxes, limits_mm: Mapping[str, tuple[float, float]]) -> None:
        self._axes = axes
        self._limits = {
            name: self.narrowed(axes.limits(name), limits_mm.get(name)) for name in axes.names
        }

    @staticmethod
    def narrowed(travel: AxisLimits, configured: tuple[float, float] | None) -> AxisLimits:
        if configured is None:
            return travel
        return AxisLimits(max(travel.lower_mm, configured[0]), min(travel.upper_mm, configured[1]))

    @property
    def names(self) -> tuple[str, ...]:
        return self._axes.names

    def limits(self, axis: str) -> AxisLimits:
        if axis not in self._limits:
            raise MachineError(f"CMM axis {axis}", "no such axis", hint="the axes are X, Y, Z")
        return self._limits[axis]

    def move_to(self, targets: Mapping[str, float]) -> None:
        for axis, target_mm in targets.items():
            limits = self.limits(axis)
            if not (math.isfinite(target_mm) and limits.contains(target_mm)):
                raise MachineError(
                    f"CMM axis {axis}",
                    f"target {target_mm:g} mm is outside the configured limits "
                    f"[{limits.lower_mm:g}, {limits.upper_mm:g}] mm; nothing moved",
                    hint="the machine configuration's axes.limits_mm refuse it",
                )
        self._axes.move_to(targets)

    def read(self, axis: str) -> float:
        return self._axes.read(axis)

    def lock(self, axis: str) -> None:
        self._axes.lock(axis)

    def unlock(self, axis: str) -> None:
        self._axes.unlock(axis)

    def is_locked(self, axis: str) -> bool:
        return self._axes.is_locked(axis)

    def home(self) -> None:
        self._axes.home()


class StampedCamera:
    """A camera whose frames carry the axis readings and table angle at capture, with its
    lens's configured data (None where the configuration gives none)."""

    def __init__(self, camera: OpenCVCamera | ReplayCamera, axes: LinearAxes,
                 table: RotaryTable, lens: CameraSection) -> None:
        self.camera, self._axes, self._table = camera, axes, table
        self.depth_of_field_mm = lens.depth_of_field_mm
        self.in_focus_blur_px = lens.in_focus_blur_px

    @property
    def shape(self) -> tuple[int, int]:
        return self.camera.shape

    @property
    def pixel_size_mm(self) -> float:
        return self.camera.pixel_size_mm

    def capture(self) -> Frame:
        readings_mm = {name: self._axes.read(name) for name in self._axes.names}
        table_deg = self._table.read_angle()
        return replace(self.camera.capture(), readings_mm=readings_mm, table_deg=table_deg)


# -- the composed machine -------------------------------------------------------------------


class ComposedMachine:
    """Implements rotcal.machine.Machine from parts; close() releases connections."""

    def __init__(
        self,
        axes: LinearAxes,
        table: RotaryTable,
        camera: Camera,
        *,
        scene: Scene,
        clock_s: Callable[[], float],
        stoppers: tuple[Callable[[], None], ...],
        closers: tuple[Callable[[], None], ...],
        description: dict[str, Any],
    ) -> None:
        self.scene = scene  # of the virtual parts, for the run record's provenance
        self._axes, self._table, self._camera = axes, table, camera
        self._clock_s, self._stoppers, self._closers = clock_s, stoppers, closers
        self._description = description

    @property
    def axes(self) -> LinearAxes:
        return self._axes

    @property
    def table(self) -> RotaryTable:
        return self._table

    @property
    def camera(self) -> Camera:
        return self._camera

    def stop(self) -> None:
        """Stop every part that can stop; never raises (it runs while failing already)."""
        for stop in self._stoppers:
            try:
                stop()
            except Exception:  # best effort by contract
                continue

    def clock_s(self) -> float:
        return self._clock_s()

    def describe(self) -> dict[str, Any]:
        return self._description

    def close(self) -> None:
        for close in self._closers:
            close()


def scene_for(config: MachineConfig, scene: Scene | None = None) -> Scene | None:
    """The scene given, else the configuration's [virtual] scene, else none."""
    if scene is not None:
        return scene
    if config.spec.virtual.scene is not None:
        return load_scene(config.resolve(config.spec.virtual.scene))
    return None


def _modbus_table(config: MachineConfig) -> ModbusTable:
    table = config.spec.table
    modbus = table.modbus
    assert modbus is not None  # checked on load
    return ModbusTable(
        ModbusTableSettings(
            host=modbus.host,
            port=modbus.port,
            device_id=modbus.device_id,
            registers=modbus.registers.register_map(),
            limits=table.limits(),
            speed_deg_s=table.speed_deg_s,
            home_deg=table.home_deg,
            request_timeout_s=modbus.request_timeout_s,
            move_timeout_s=table.move_timeout_s,
            connect_retries=modbus.connect_retries,
            retry_delay_s=modbus.retry_delay_s,
            poll_interval_s=modbus.poll_interval_s,
            in_position_tolerance_deg=modbus.in_position_tolerance_deg,
        )
    )


def _real_camera(config: MachineConfig) -> OpenCVCamera | ReplayCamera:
    camera = config.spec.camera
    assert camera.pixel_size_mm is not None  # checked on load
    orientation = ImageOrientation(camera.u_axis, camera.v_axis)
    if camera.opencv is not None:
        o = camera.opencv
        return OpenCVCamera(o.source, pixel_size_mm=camera.pixel_size_mm, orientation=orientation,
                            exposure=o.exposure, gain=o.gain, bit_depth=o.bit_depth)
    assert camera.replay is not None  # checked on load
    return ReplayCamera(config.resolve(camera.replay.folder), pixel_size_mm=camera.pixel_size_mm,
                        orientation=orientation, loop=camera.replay.loop)


def checker_limits(config: MachineConfig, scene: Scene | None = None) -> dict[str, AxisLimits]:
    """The axes' limits for the static checker, without building or connecting anything:
    the virtual travel (from the scene, as `build_machine` picks it; without one, the
    virtual CMM's default travel) within `limits_mm`."""
    chosen = scene_for(config, scene)
    cmm = chosen.spec.cmm if chosen is not None else CmmSpec()
    travel = (cmm.x_range, cmm.y_range, cmm.z_range)
    configured = config.spec.axes.limits_by_axis()
    return {
        name: LimitedAxes.narrowed(AxisLimits(*r), configured.get(name))
        for name, r in zip(AXIS_NAMES, travel, strict=True)
    }


def build_machine(
    config: MachineConfig, *, scene: Scene | None = None, decimation: int | None = None
) -> ComposedMachine:
    """Compose the configured machine. `scene` (e.g. `rotcal run --scene`) overrides the
    configuration's [virtual] scene (without either: a ConfigError; the built-in example
    scene is used only when given), and `decimation` its [virtual] decimation."""
    spec = config.spec
    chosen_scene = scene_for(config, scene)
    if chosen_scene is None:
        raise ConfigError(f"{config.source}: no scene for the virtual parts: set [virtual] "
                          "scene, or give one (rotcal run --scene FILE, or --scene example)")
    if decimation is None:
        problem = decimation_problem(chosen_scene, spec.virtual.decimation)
        if problem is not None:
            raise ConfigError(f"{config.source}: key 'virtual.decimation': {problem}")
    vm = VirtualMachine(chosen_scene, decimation=decimation or spec.virtual.decimation)
    axes: LinearAxes = LimitedAxes(vm.axes, spec.axes.limits_by_axis())
    stoppers: list[Callable[[], None]] = [vm.stop]
    closers: list[Callable[[], None]] = []
    table: RotaryTable
    if spec.table.driver == "modbus":
        real = _modbus_table(config)
        table = FollowingTable(real, vm.table) if spec.camera.driver == "virtual" else real
        stoppers.append(real.stop)
        closers.append(real.close)
        table_description = real.describe()
    else:
        table = LimitedTable(vm.table, spec.table.limits(), "rotary table (virtual)")
        table_description = {"driver": "virtual", "limits_deg": list(spec.table.limits_deg)}
    camera: Camera
    if spec.camera.driver == "virtual":
        camera = vm.camera
        camera_description: dict[str, Any] = {"driver": "virtual"}
    else:
        real_camera = _real_camera(config)
        camera = StampedCamera(real_camera, axes, table, spec.camera)
        if isinstance(real_camera, OpenCVCamera):
            closers.append(real_camera.close)
        camera_description = real_camera.describe()
    start_s = time.monotonic()
    virtual_clock = spec.axes.driver == "virtual"  # the axes' simulated time paces the run
    return ComposedMachine(
        axes, table, camera,
        scene=chosen_scene,
        clock_s=vm.clock_s if virtual_clock else (lambda: time.monotonic() - start_s),
        stoppers=tuple(stoppers),
        closers=tuple(closers),
        description={
            "kind": "composed",
            "config": str(config.source),
            "name": spec.name,
            "virtual": vm.describe(),
            "axes": {"driver": spec.axes.driver,
                     "limits_mm": {k: list(v) for k, v in spec.axes.limits_mm.items()}},
            "table": table_description,
            "camera": camera_description,
        },
    )


def load_machine(
    path: str | Path, *, scene: Scene | None = None, decimation: int | None = None
) -> ComposedMachine:
    """Read, check and compose a machine configuration (`rotcal run --machine CONFIG`)."""
    return build_machine(load_machine_config(path), scene=scene, decimation=decimation)
