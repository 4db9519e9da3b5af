"""Drawn calibration scenes and in-process runs of the shipped programs.

Shared by tests/programs/test_calibrate_axis_e2e.py (hypothesis draws) and
bench/bench_calibration.py (numpy draws): one scene definition, one way to run a program and
read its record, one statement of the verification's verdict outside the program
(`GaugeCriteria`). The ranges are issue 5's acceptance ranges for calibrate_axis.mprog.

The true axis is known here because this module writes the scene; the programs never see it.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from hypothesis import strategies as st

from rotcal import uncertainty
from rotcal.cli import main
from rotcal.cli.common import load_and_check
from rotcal.drivers.virtual import parse_scene
from rotcal.units import Quantity

ROOT = Path(__file__).resolve().parents[2]
PROGRAMS = ROOT / "programs"
CALIBRATE = PROGRAMS / "calibrate_axis.mprog"
CALIBRATE_PAPER = PROGRAMS / "calibrate_axis_paper.mprog"
VERIFY = PROGRAMS / "verify_gauge_block.mprog"
VERIFY_SCENE = PROGRAMS / "scenes" / "verify_gauge_block.toml"

GUESS_MM = (204.8, 278.5, -10.3)  # the programs' default `guess`
ORIGIN_SPREAD_MM = 2.0  # true origin within ± this of guess, in each of X, Y, Z
PLACEMENT_SPREAD_MM = 3.0  # block centre within ± this of the axis, in x and y
YAW_SPREAD_DEG = 0.1  # block yaw within ± this
THICKNESS_RANGE_MM = (15.0, 25.0)  # L, along X
HEIGHT_RANGE_MM = (20.0, 40.0)  # H, along Z
WIDTH_RANGE_MM = (30.0, 50.0)  # along Y
GAUGE_NOMINAL_MM = 80.0  # the verification scene's gauge block length

# `uniform(lo, hi)` returns a number in [lo, hi]: a hypothesis draw or a numpy one.
Uniform = Callable[[float, float], float]


@dataclass(frozen=True)
class BlockScene:
    """A cuboid calibration block on a rotary axis: the truth of one drawn case."""

    seed: int
    origin_mm: tuple[float, float, float]
    direction: tuple[float, float, float]  # unit vector
    thickness_mm: float  # L, along X at table angle 0 (the measured value, exactly)
    width_mm: float  # along Y (true)
    height_mm: float  # H, along Z (the measured value, exactly)
    position_mm: tuple[float, float]  # block base centre, table frame, from O_R
    yaw_deg: float

    @property
    def nominal_width_mm(self) -> float:
        """What a drawing would say: the true width to the nearest millimetre."""
        return float(round(self.width_mm))

    @property
    def tilt_deg(self) -> float:
        return math.degrees(math.acos(min(1.0, self.direction[2])))

    def toml(self) -> str:
        ox, oy, oz = self.origin_mm
        dx, dy, dz = self.direction
        px, py = self.position_mm
        return (
            f"seed = {self.seed}\n\n[axis]\norigin = [{ox!r}, {oy!r}, {oz!r}]\n"
            f"direction = [{dx!r}, {dy!r}, {dz!r}]\n\n[[objects]]\nkind = \"cuboid\"\n"
            f"name = \"block\"\n"
            f"size = [{self.thickness_mm!r}, {self.width_mm!r}, {self.height_mm!r}]\n"
            f"position = [{px!r}, {py!r}]\nyaw_deg = {self.yaw_deg!r}\n"
        )

    def overrides(self) -> list[str]:
        """The measured L and H and the nominal W, as `--set` values."""
        return [f"L={self.thickness_mm:.7f}mm", f"H={self.height_mm:.7f}mm",
                f"W={self.nominal_width_mm:g}mm"]

    def axis_at_height_mm(self, z_mm: float) -> tuple[float, float]:
        """Where the true axis crosses the plane Z = z_mm (machine frame), in X and Y."""
        ox, oy, oz = self.origin_mm
        dx, dy, dz = self.direction
        t = (z_mm - oz) / dz
        return ox + t * dx, oy + t * dy


def draw_direction(uniform: Uniform, max_tilt_deg: float) -> tuple[float, float, float]:
    """An axis direction tilted from +Z by up to `max_tilt_deg`, in any azimuth (+Z, and
    nothing drawn, when that is 0)."""
    if max_tilt_deg <= 0:
        return (0.0, 0.0, 1.0)
    tilt_rad = math.radians(uniform(0.0, max_tilt_deg))
    azimuth_rad = uniform(0.0, 2 * math.pi)
    return (math.sin(tilt_rad) * math.cos(azimuth_rad),
            math.sin(tilt_rad) * math.sin(azimuth_rad), math.cos(tilt_rad))


# The multi-angle program's scene: its pin (default place, table frame at 0°), backlit.
BACKLIT = "[light]\ncoaxial = 0.3\ndiffuse = 0.05\nbacklight = 0.8\n"
PIN_PLACE_MM = (11.0, 6.0)


def pin_toml(place_mm: tuple[float, float] = PIN_PLACE_MM) -> str:
    return ('[[objects]]\nkind = "cylinder"\nname = "pin"\nsize = [1.5, 25.0]\n'
            f"position = [{place_mm[0]!r}, {place_mm[1]!r}]\n")


def scene_toml(seed: int, origin_mm: Sequence[float], direction: Sequence[float],
               light: str, objects: str) -> str:
    """A scene file: the seed, the true axis, a `[light]` section (or "") and objects."""
    return (f"seed = {seed}\n[axis]\norigin = {[float(v) for v in origin_mm]}\n"
            f"direction = {[float(v) for v in direction]}\n{light}{objects}")


INSET = 0.005
"""Hypothesis draws the very ends of a range, where a true origin exactly 2 mm from the
guess meets the programs' own `± 2 mm` check and a nanometre of measurement fails it: its
draws keep this share of each range's width inside each end."""


def hypothesis_uniform(draw: st.DrawFn) -> Uniform:
    """A `uniform(lo, hi)` for the scene drawers, drawing with hypothesis, ends inset."""
    def uniform(lo: float, hi: float) -> float:
        inset = INSET * (hi - lo)
        return draw(st.floats(lo + inset, hi - inset, allow_nan=False))

    return uniform


def draw_block_scene(uniform: Uniform, seed: int, max_tilt_deg: float = 0.0) -> BlockScene:
    """One scene inside the acceptance ranges; a tilt of up to `max_tilt_deg` if asked."""
    origin = tuple(g + uniform(-ORIGIN_SPREAD_MM, ORIGIN_SPREAD_MM) for g in GUESS_MM)
    direction = draw_direction(uniform, max_tilt_deg)
    scene = BlockScene(
        seed=seed,
        origin_mm=(origin[0], origin[1], origin[2]),
        direction=direction,
        thickness_mm=round(uniform(*THICKNESS_RANGE_MM), 7),
        width_mm=round(uniform(*WIDTH_RANGE_MM), 4),
        height_mm=round(uniform(*HEIGHT_RANGE_MM), 7),
        position_mm=(uniform(-PLACEMENT_SPREAD_MM, PLACEMENT_SPREAD_MM),
                     uniform(-PLACEMENT_SPREAD_MM, PLACEMENT_SPREAD_MM)),
        yaw_deg=uniform(-YAW_SPREAD_DEG, YAW_SPREAD_DEG),
    )
    parse_scene(scene.toml())  # a drawn scene the simulator refuses is a bug here
    return scene


@dataclass(frozen=True)
class Run:
    """What one `rotcal run` left: its exit code and the parts of its record we use."""

    exit_code: int
    result: dict[str, Any]
    captures: int

    def value(self, name: str) -> Any:
        return self.result["values"][name]["value"]

    @property
    def origin_mm(self) -> tuple[float, float, float]:
        x, y, z = self.result["calibration"]["origin_mm"]
        return float(x), float(y), float(z)

    @property
    def machine_time_s(self) -> float:
        # a program refused by its checks moved nothing and has no provenance
        return float(self.result.get("provenance", {}).get("machine_time_s", 0.0))

    @property
    def failed_checks(self) -> list[str]:
        return [c["name"] for c in self.result.get("checks", []) if not c["passed"]]


def run_program(program: Path, scene: Path, out: Path, store: Path,
                overrides: list[str] | None = None, decimation: int = 1) -> Run:
    """`rotcal run` in this process, its output silenced by --quiet only."""
    sets = list(overrides or [])
    argv = ["run", str(program), "--scene", str(scene), "--out", str(out), "--store",
            str(store), "--decimation", str(decimation), "--quiet"]
    for s in sets:
        argv += ["--set", s]
    code = main(argv)
    if not (out / "result.json").is_file():  # refused before anything moved (exit 1)
        return Run(code, {"status": "invalid", "values": {}}, 0)
    result: dict[str, Any] = json.loads((out / "result.json").read_text("utf-8"))
    journal = (out / "journal.jsonl").read_text("utf-8").splitlines()
    captures = sum(1 for line in journal if json.loads(line)["event"] == "capture")
    return Run(code, result, captures)


def calibrate(program: Path, scene: BlockScene, work: Path, decimation: int = 1) -> Run:
    """Write the scene under `work` and run a calibration program on it."""
    work.mkdir(parents=True, exist_ok=True)
    scene_file = work / "scene.toml"
    scene_file.write_text(scene.toml(), encoding="utf-8")
    return run_program(program, scene_file, work / program.stem, work / "cal.sqlite",
                       scene.overrides(), decimation)


def gauge_scene_toml(scene: BlockScene, seed: int) -> str:
    """The shipped verification scene on the machine of `scene` (its axis, and its seed as
    the machine seed), with `seed` for the run: the same CMM, a new run on it."""
    ox, oy, oz = scene.origin_mm
    dx, dy, dz = scene.direction
    lines = []
    section = ""
    for line in VERIFY_SCENE.read_text("utf-8").splitlines():
        stripped = line.strip()
        if stripped.startswith("["):
            section = stripped
        if section == "" and stripped.startswith("machine_seed"):
            line = f"machine_seed = {scene.seed}"
        elif section == "" and stripped.startswith("seed"):
            line = f"seed = {seed}"
        elif section == "[axis]" and stripped.startswith("origin"):
            line = f"origin = [{ox!r}, {oy!r}, {oz!r}]"
        elif section == "[axis]" and stripped.startswith("direction"):
            line = f"direction = [{dx!r}, {dy!r}, {dz!r}]"
        lines.append(line)
    text = "\n".join(lines) + "\n"
    loaded = parse_scene(text)
    assert loaded.seeds.machine == scene.seed and loaded.seeds.run == seed, "scene keys moved"
    return text


def verify(scene: BlockScene, work: Path, seed: int, decimation: int = 1) -> Run:
    """verify_gauge_block.mprog on the gauge scene on this scene's machine (`seed` for the
    run), using the calibration that `calibrate(..., work)` stored."""
    scene_file = work / "gauge.toml"
    scene_file.write_text(gauge_scene_toml(scene, seed), encoding="utf-8")
    return run_program(VERIFY, scene_file, work / "verify", work / "cal.sqlite",
                       decimation=decimation)


UM_PER_MM = 1000.0


@dataclass(frozen=True)
class GaugeCriteria:
    """verify_gauge_block.mprog's verdict on a length, restated outside the program for the
    bench, which counts the verdicts over its scenes (and for the test that holds the two to
    the same answers): the error E within the CMM's MPE_E at the gauge's length, and
    |E| ≤ U, with U (k = 2) from the program's budget of one length."""

    nominal_mm: float
    mpe_a_um: float  # MPE_E = a + b·L/1000 mm
    mpe_b_um: float
    l_mpe_mm: float  # the travel of the budget's CMM indication term
    focus_bias_um: float
    x0_bias_um: float
    coverage: float = 2.0

    @classmethod
    def of_program(cls) -> GaugeCriteria:
        """The program's own parameters, as its defaults give them."""
        checked = load_and_check(VERIFY).program
        assert checked is not None, "verify_gauge_block.mprog does not check clean"

        def mm(name: str) -> float:
            value = checked.params[name]
            assert isinstance(value, Quantity)
            return value.value

        return cls(mm("nominal"), UM_PER_MM * mm("mpe_a"), UM_PER_MM * mm("mpe_b"),
                   mm("L_mpe"), UM_PER_MM * mm("focus_bias"), UM_PER_MM * mm("x0_bias"))

    @property
    def mpe_e_um(self) -> float:
        """The verdict's MPE_E, at the gauge's length: 2.74 µm at 80 mm."""
        return self.mpe_a_um + self.mpe_b_um * self.nominal_mm / 1000.0

    def expanded_um(self, lengths_mm: Sequence[float]) -> float:
        """U of one length, as the program's budget gives it: the lengths' scatter (type A,
        one reading) and the type B terms: the CMM's MPE over L_mpe (not the gauge's
        length), a focus bias and the stored X0's error, each twice in 2·X0 − XA − XB."""
        mpe_budget_um = self.mpe_a_um + self.mpe_b_um * self.l_mpe_mm / 1000.0
        components = [
            uncertainty.type_a([UM_PER_MM * x for x in lengths_mm], "single", "repeatability"),
            uncertainty.type_b(mpe_budget_um / 2, "uniform", "cmm_indication"),
            uncertainty.type_b(self.focus_bias_um, "uniform", "focus_bias", sensitivity=2.0),
            uncertainty.type_b(self.x0_bias_um, "uniform", "axis_x0", sensitivity=2.0),
        ]
        return uncertainty.combine(components, self.coverage).U

    def verdict(self, error_um: float, expanded_um: float) -> tuple[bool, bool]:
        """(within MPE_E, |E|/U ≤ 1) for one length's error."""
        return abs(error_um) <= self.mpe_e_um, abs(error_um) <= expanded_um
