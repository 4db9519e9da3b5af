"""Drawn film-cooling-hole scenes for measure_holes.mprog, and how a run of it compares
with the truth of the scene it ran on.

Shared by tests/programs/test_measure_holes_e2e.py (hypothesis draws) and
bench/bench_measure_holes_drawn.py (numpy draws): one scene definition, `draw_hole_scene`,
whose every number comes from a `uniform(lo, hi)` (tests/programs/scene_draw.py).

A scene is a part standing on the table, a set of holes drilled into it, the true axis and
the seeds:

- **The part**: a tube standing for a blade (Ø 6–9 mm, its wall 1.5–2 mm, the hollow its
  cooling passage), or a plate standing on its edge (1.5–3 mm thick, 24–40 mm wide, holes in
  its two broad faces, yawed anywhere); 28–40 mm tall, its centre within ±3 mm of the axis.
- **The holes** (issue 19): Ø 0.3–1.5 mm, depth/diameter 1–3, through where the wall
  allows it and drawn so, else blind with a flat bottom; each drill leans up to 30° from the
  surface normal, round the part (σ, taken out by the table), up or down it (ε, which the
  table cannot take out: the rim is then an ellipse), or both (a share of them,
  `HoleOptions.compound_share`). `HoleOptions` also narrows a set to what a test needs:
  through holes only, a smaller largest diameter, rims kept clear of the program's focus
  band. Round a tube they face evenly spread table angles; on a plate's two faces σ is
  drawn from four bins, so a set of 8 faces at least 4 table angles. They stand at least
  2.5 mm apart in height, so that no other mouth enters a hole's field (half of it is
  0.88 mm high, the largest rim's half-height another 0.83 mm), and each rim, ellipse and
  drilling error included, stays 60 µm inside the camera's field.
- **As drilled**: each true hole is its nominal one drilled off as the default scene's are
  (programs/scenes/measure_holes.toml): the entry 10–35 µm along the surface (round it and
  up it), the drill 0.1–0.5° off in each of σ and ε, the diameter −6 to +10 µm.
- **The axis and the machine**: a calibration block scene (scene_draw.draw_block_scene:
  its origin within ±2 mm of the programs' guess, a tilt up to `max_tilt_deg`), whose seed
  is the holes scene's machine seed: calibrate_axis.mprog calibrates the same CMM and axis.

The nominal holes become a parts file (programs/parts/blade_holes.mprog's format) beside a
copy of measure_holes.mprog in the run's folder, so the shipped program runs unchanged.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from hypothesis import strategies as st

from rotcal.drivers.virtual import parse_scene
from rotcal.drivers.virtual.artifacts import ArtifactSpec, Cuboid, Pin
from rotcal.drivers.virtual.bodies import Material
from rotcal.drivers.virtual.holes import Bore, Solid
from rotcal.drivers.virtual.machine import Truth, VirtualMachine, reveal_truth
from rotcal.drivers.virtual.scene import CameraSpec
from rotcal.drivers.virtual.world import TABLE_FRAME, TrueAxis
from rotcal.geometry import machine_to_table, table_to_machine
from tests.programs.scene_draw import (
    CALIBRATE,
    PROGRAMS,
    UM_PER_MM,
    BlockScene,
    Run,
    Uniform,
    calibrate,
    draw_block_scene,
    hypothesis_uniform,
    run_program,
)

MEASURE = PROGRAMS / "measure_holes.mprog"
TUBE_SHARE = 0.7  # of the scenes: a tube (a blade's stand-in); the others a plate
TUBE_DIAMETER_MM = (6.0, 9.0)
TUBE_WALL_MM = (1.5, 2.0)
PLATE_THICKNESS_MM = (1.5, 3.0)
PLATE_WIDTH_MM = (24.0, 40.0)
PART_HEIGHT_MM = (28.0, 40.0)
PLACEMENT_MM = 3.0  # the part's centre within ± this of the axis, in x and y
HOLE_DIAMETER_MM = (0.3, 1.5)
DEPTH_RATIO = (1.0, 3.0)  # depth / diameter
MAX_LEAN_DEG = 30.0  # the drill from the surface normal
THROUGH_SHARE = 0.7  # of the holes the wall lets through
THROUGH_MARGIN = 1.03  # through holes only: the wall kept this far inside 1-3 diameters
END_MM = 4.0  # no hole nearer the part's top or bottom
MIN_SPACING_MM = 2.5  # between the holes' heights
PLATE_SIDE_MM = (4.0, 3.0)  # a plate face's holes: this far from its centre line, from its edge
ENTRY_OFF_UM = (10.0, 35.0)  # the true entry from the nominal, along the surface
DRILL_OFF_DEG = (0.1, 0.5)  # the true drill from the nominal, in each of σ and ε
DIAMETER_OFF_UM = (-6.0, 10.0)
FIELD_MARGIN_MM = 0.06  # each rim this far inside the field
BOTTOM_MARGIN_MM = 0.05  # a blind hole's bottom this far from the far side
_CAMERA = CameraSpec()
FIELD_HALF_HEIGHT_MM = 0.5 * _CAMERA.height_px * _CAMERA.pixel_size  # 0.883 mm
# measure_holes.mprog's fine focus band: `top` rows above the rim, at least FINE_BAND_ROWS
# of them, begin RIM_GAP_MM above the drawing's rim
RIM_GAP_MM, FINE_BAND_ROWS = 0.08, 40
PART_NAME = "part"


def fine_band_max_diameter_mm(decimation: int) -> float:
    """The largest nominal hole with FINE_BAND_ROWS rows of band above its rim where the
    camera stands at it, on a sensor decimated `decimation` times (1.51 mm at full
    resolution, 1.42 mm at 2×). The drawn scenes keep to it. measure_holes.mprog once
    kept its strip's coarse focus above it; it now lifts the camera up the part for a
    band under 96 rows, so the bound only keeps the draws as the benchmark first drew them."""
    k = _CAMERA.pixel_size * decimation
    return 2.0 * (FIELD_HALF_HEIGHT_MM - FINE_BAND_ROWS * k - RIM_GAP_MM)


@dataclass(frozen=True)
class DrawnHole:
    """One hole: the drawing's (nominal, table frame) and the drilled one (own frame of the
    part: its base centre, yaw 0), mm."""

    name: str
    diameter_mm: float  # nominal
    entry_mm: tuple[float, float, float]  # nominal, table frame: the rim's centre
    direction: tuple[float, float, float]  # nominal, table frame, unit, into the part
    true_diameter_mm: float
    true_entry_mm: tuple[float, float, float]  # own frame
    true_direction: tuple[float, float, float]  # own frame
    depth_mm: float | None  # None: through
    kind: str  # the lean: "round" the part, "along" it (up or down), or "compound"
    lean_deg: float  # nominal, from the surface normal
    elevation_deg: float  # nominal ε: the lean left after the table's turn (signed)

    @property
    def table_angle_deg(self) -> float:
        """The table angle the program turns to for this hole: −atan2(d_y, d_x)."""
        return -math.degrees(math.atan2(self.direction[1], self.direction[0]))

    def record(self) -> str:
        e, d = self.entry_mm, self.direction
        return (f'{{name: "{self.name}", diameter: {self.diameter_mm:.2f} mm, '
                f"entry: ({e[0]:.6f} mm, {e[1]:.6f} mm, {e[2]:.6f} mm), \\\n"
                f"            direction: ({d[0]:.7f}, {d[1]:.7f}, {d[2]:.7f})}}")

    def toml(self) -> str:
        depth = '"through"' if self.depth_mm is None else f"{self.depth_mm!r}"
        return (f'[[objects.holes]]\nname = "{self.name}"\n'
                f"diameter = {self.true_diameter_mm!r}\n"
                f"entry = {[float(v) for v in self.true_entry_mm]}\n"
                f"direction = {[float(v) for v in self.true_direction]}\ndepth = {depth}\n")


@dataclass(frozen=True)
class HoleScene:
    """A drilled part on the calibration block's axis and machine: one drawn case."""

    seed: int  # the holes run's noise; the machine's is the block's seed
    block: BlockScene  # calibrate_axis.mprog's scene: the true axis, the machine seed
    kind: str  # "tube" or "plate"
    size_mm: tuple[float, ...]  # tube: (Ø, height); plate: (thickness, width, height)
    cavity_mm: float  # the tube's hollow, Ø (0 for a plate)
    position_mm: tuple[float, float]  # table frame, from O_R
    yaw_deg: float
    holes: tuple[DrawnHole, ...]

    @property
    def tilt_deg(self) -> float:
        return self.block.tilt_deg

    def part_spec(self) -> dict[str, Any]:
        """The `[[objects]]` entry, holes aside."""
        if self.kind == "tube":
            return {"kind": Pin.KIND, "name": PART_NAME, "size": list(self.size_mm),
                    "cavity": self.cavity_mm, "position": list(self.position_mm),
                    "yaw_deg": self.yaw_deg, "texture_rms": 0.03}
        return {"kind": Cuboid.KIND, "name": PART_NAME, "size": list(self.size_mm),
                "position": list(self.position_mm), "yaw_deg": self.yaw_deg,
                "texture_rms": 0.03}

    def toml(self) -> str:
        (ox, oy, oz), (dx, dy, dz) = self.block.origin_mm, self.block.direction
        lines = [f"seed = {self.seed}", f"machine_seed = {self.block.seed}", "", "[axis]",
                 f"origin = [{ox!r}, {oy!r}, {oz!r}]", f"direction = [{dx!r}, {dy!r}, {dz!r}]",
                 "", "[[objects]]"]
        for key, value in self.part_spec().items():
            lines.append(f"{key} = {value!r}".replace("'", '"'))
        return "\n".join(lines) + "\n\n" + "\n".join(h.toml() for h in self.holes)

    def parts_mprog(self, holes: tuple[DrawnHole, ...]) -> str:
        """The drawing of `holes` (of these), as programs/parts/blade_holes.mprog has it."""
        records = ", \\\n        ".join(h.record() for h in holes)
        return (f"# drawn: {len(holes)} holes in a {self.kind}, table frame (mm)\n"
                f"procedure blade_holes()\n    return [ \\\n        {records}]\nend\n")


# -- drawing ---------------------------------------------------------------------------


def own_solid(kind: str, size_mm: tuple[float, ...], cavity_mm: float) -> Solid:
    """The part's undrilled solid in its own frame (base centre, yaw 0), as the scene's
    artifact builds it."""
    spec: ArtifactSpec = (Pin(name=PART_NAME, size=(size_mm[0], size_mm[1]), cavity=cavity_mm)
                          if kind == "tube" else
                          Cuboid(name=PART_NAME, size=(size_mm[0], size_mm[1], size_mm[2])))
    return spec.solid(TABLE_FRAME, Material(1.0, 0.0, None), 0, 0)


def _unit(v: npt.ArrayLike) -> npt.NDArray[np.float64]:
    a = np.asarray(v, dtype=np.float64)
    out: npt.NDArray[np.float64] = a / np.linalg.norm(a)
    return out


def _drill(normal: npt.NDArray[np.float64], sigma_deg: float, eps_deg: float
           ) -> npt.NDArray[np.float64]:
    """Into the surface whose outward normal is `normal` (horizontal): −normal turned σ
    about +z (round the part), then ε up (negative: down)."""
    s, e = math.radians(sigma_deg), math.radians(eps_deg)
    tangent = np.array([-normal[1], normal[0], 0.0])  # z × normal
    horizontal = -(math.cos(s) * normal + math.sin(s) * tangent)
    return _unit(math.cos(e) * horizontal + np.array([0.0, 0.0, math.sin(e)]))


def _signed(uniform: Uniform, lo: float, hi: float) -> float:
    """A size in lo..hi with a drawn sign."""
    return math.copysign(uniform(lo, hi), uniform(-1.0, 1.0))


def _max_elevation_deg(sigma_deg: float, radius_mm: float, options: HoleOptions) -> float:
    """The largest |ε| with the lean within MAX_LEAN_DEG (cos λ = cos σ cos ε) and the rim's
    half-height r / cos ε, drilling error included, inside the field by FIELD_MARGIN_MM;
    with `options.band_clear_mm`, also that far below measure_holes.mprog's fine focus band,
    which the program starts RIM_GAP_MM above the half-height it takes the rim to have, r."""
    by_lean = math.degrees(math.acos(min(1.0, math.cos(math.radians(MAX_LEAN_DEG))
                                         / math.cos(math.radians(sigma_deg)))))
    offset_mm = 1e-3 * ENTRY_OFF_UM[1]
    rooms = [FIELD_HALF_HEIGHT_MM - FIELD_MARGIN_MM - offset_mm]
    if options.band_clear_mm is not None:
        rooms.append(radius_mm + RIM_GAP_MM - options.band_clear_mm - offset_mm)
    by_field = math.degrees(math.acos(min(1.0, radius_mm / min(rooms))))
    return max(0.0, min(by_lean, by_field) - DRILL_OFF_DEG[1])


@dataclass(frozen=True)
class _Site:
    """Where a hole is drilled on the part (own frame): entry, outward normal, tangent."""

    entry: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    sigma_bin: tuple[float, float]  # σ is drawn in this range, deg


def _tube_sites(uniform: Uniform, radius_mm: float, heights: list[float]
                ) -> list[_Site]:
    """Round the tube, one step of 360°/n each (with a jitter of a quarter step), a helix."""
    n = len(heights)
    start, step = uniform(0.0, 360.0), 360.0 / n * (1.0 if uniform(-1.0, 1.0) > 0 else -1.0)
    out = []
    for i, z in enumerate(heights):
        a = math.radians(start + i * step + uniform(-0.25, 0.25) * abs(step))
        normal = np.array([math.cos(a), math.sin(a), 0.0])
        out.append(_Site(np.array([radius_mm * normal[0], radius_mm * normal[1], z]), normal,
                         (-MAX_LEAN_DEG, MAX_LEAN_DEG)))
    return out


def _plate_sites(uniform: Uniform, thickness_mm: float, width_mm: float, heights: list[float]
                 ) -> list[_Site]:
    """Alternately on the two broad faces (the first drawn), each face's holes on one side of
    its centre line, σ from four bins in turn: a set of 8 faces at least 4 table angles."""
    near, edge = PLATE_SIDE_MM
    first = 1.0 if uniform(-1.0, 1.0) > 0 else -1.0
    bins = np.linspace(-MAX_LEAN_DEG, MAX_LEAN_DEG, 5)
    out = []
    for i, z in enumerate(heights):
        face = first if i % 2 == 0 else -first
        normal = np.array([face, 0.0, 0.0])
        y = face * uniform(near, 0.5 * width_mm - edge)  # +x face: +y side; −x face: −y side
        b = (i // 2) % 4
        out.append(_Site(np.array([face * 0.5 * thickness_mm, y, z]), normal,
                         (float(bins[b]), float(bins[b + 1]))))
    return out


class _NoFit(ValueError):
    """A drawn hole the part cannot take as asked (a large hole leaning across a thin wall;
    a blind one where through holes only are asked for): drawn again."""


ATTEMPTS = 50  # draws of a hole's size and drill at one site before giving up


@dataclass(frozen=True)
class HoleOptions:
    """What a scene's hole set may hold, beyond the fixed ranges above."""

    holes: int = 8
    max_tilt_deg: float = 0.0  # the calibration block's axis: tilt from +Z up to this
    max_diameter_mm: float = HOLE_DIAMETER_MM[1]  # see fine_band_max_diameter_mm
    compound_share: float = 0.25  # of the holes: leaning both round the part and along it
    blind: bool = True  # False: through holes only
    band_clear_mm: float | None = None  # see _max_elevation_deg


@dataclass(frozen=True)
class _Part:
    """What drilling a hole needs of the part: its kind and solid (own frame), its radius
    (a tube's), and its own frame → table frame (points, vectors)."""

    kind: str
    radius_mm: float
    solid: Solid
    turn: npt.NDArray[np.float64]
    shift: npt.NDArray[np.float64]

    def drilled_entry(self, uniform: Uniform, site: _Site) -> npt.NDArray[np.float64]:
        """The nominal entry moved 10–35 µm along the surface, round it and up it."""
        off_mm = 1e-3 * uniform(*ENTRY_OFF_UM)
        heading = uniform(0.0, 2.0 * math.pi)
        along, up = off_mm * math.cos(heading), off_mm * math.sin(heading)
        x, y, z = site.entry
        if self.kind == "tube":
            a = math.atan2(y, x) + along / self.radius_mm
            return np.array([self.radius_mm * math.cos(a), self.radius_mm * math.sin(a),
                             z + up])
        tangent = np.array([-site.normal[1], site.normal[0], 0.0])
        out: npt.NDArray[np.float64] = site.entry + along * tangent + np.array([0.0, 0.0, up])
        return out

    def wall_mm(self, entry: npt.NDArray[np.float64], drill: npt.NDArray[np.float64]
                ) -> float:
        """The wall's length along a drill from an entry, mm."""
        return float(self.solid.line_span(entry[np.newaxis, :], drill)[1][0])

    def depth(self, uniform: Uniform, bore: Bore) -> float | None:
        """Through (None) where the wall's length along the drill is 1–3 diameters and
        every generator of the bore leaves the wall on one part of the surface, drawn so
        for THROUGH_SHARE of those; else blind, 1–3 diameters deep, clear of the far side."""
        d = 2.0 * bore.radius_mm
        ring = bore.ring(64)
        ring_out = self.solid.line_span(ring, bore.direction)[1]
        axis_out = self.wall_mm(bore.entry_mm, bore.direction)
        exits = self.solid.surface_part(ring + ring_out[:, np.newaxis] * bore.direction)[1]
        through_fits = bool((exits == exits[0]).all()) and (
            DEPTH_RATIO[0] <= axis_out / d <= DEPTH_RATIO[1])
        deepest = min(DEPTH_RATIO[1] * d, float(ring_out.min()) - BOTTOM_MARGIN_MM)
        if through_fits and (uniform(0.0, 1.0) < THROUGH_SHARE or deepest < d):
            return None
        if deepest < d:
            raise _NoFit(f"{bore.name}: neither through nor blind 1-3 diameters deep "
                         f"({axis_out:.3f} mm of wall along the drill, Ø{d:.3f} mm)")
        return round(uniform(d, deepest), 4)


def _lean(uniform: Uniform, site: _Site, options: HoleOptions) -> tuple[str, float, float]:
    """(kind, σ in deg, ε as a share of its limit, −1..1) of a drill: "round" the part (σ,
    from the site's bin), "along" it (ε, up or down; only where the bin holds σ = 0) or
    "compound" (both)."""
    lo, hi = site.sigma_bin
    if uniform(0.0, 1.0) < options.compound_share:
        return "compound", uniform(lo, hi), uniform(-1.0, 1.0)
    if lo <= 0.0 <= hi and uniform(0.0, 1.0) < 0.5:
        return "along", 0.0, uniform(-1.0, 1.0)
    return "round", uniform(lo, hi), 0.0


def _diameter_range(site: _Site, part: _Part, sigma_deg: float, options: HoleOptions
                    ) -> tuple[float, float]:
    """Where the nominal diameter is drawn, mm (on the drawing's 0.01 mm): the whole range,
    or for through holes only the diameters the wall is 1–3 of along the drill at any ε
    the lean allows (a hypothesis draw at the ends of its ranges then still fits)."""
    top = min(HOLE_DIAMETER_MM[1], options.max_diameter_mm)
    lo, hi = HOLE_DIAMETER_MM[0], top
    if not options.blind:
        steepest = _max_elevation_deg(sigma_deg, 0.0, HoleOptions())
        wall_mm = [part.wall_mm(site.entry, _drill(site.normal, sigma_deg, eps))
                   for eps in (0.0, steepest)]
        lo = max(lo, THROUGH_MARGIN * max(wall_mm) / DEPTH_RATIO[1])
        hi = min(hi, min(wall_mm) / (THROUGH_MARGIN * DEPTH_RATIO[0]))
    lo, hi = math.ceil(lo * 100.0) / 100.0, math.floor(hi * 100.0) / 100.0
    if lo > hi:
        raise _NoFit(f"no through hole of Ø{HOLE_DIAMETER_MM} mm fits the wall here")
    return lo, hi


def _drawn_hole(uniform: Uniform, name: str, site: _Site, part: _Part, options: HoleOptions
                ) -> DrawnHole:
    """A hole at `site`, drawn again (size, drill, depth) until the part takes it."""
    for _ in range(ATTEMPTS):
        try:
            return _one_hole(uniform, name, site, part, options)
        except _NoFit:
            continue
    raise ValueError(f"{name}: no hole in {ATTEMPTS} draws fits the {part.kind} here")


def _one_hole(uniform: Uniform, name: str, site: _Site, part: _Part, options: HoleOptions
              ) -> DrawnHole:
    kind, sigma, eps_share = _lean(uniform, site, options)
    lo, hi = _diameter_range(site, part, sigma, options)
    diameter = min(max(round(uniform(lo, hi), 2), lo), hi)
    eps = eps_share * _max_elevation_deg(sigma, 0.5 * diameter, options)
    nominal_drill = _drill(site.normal, sigma, eps)
    true_drill = _drill(site.normal, sigma + _signed(uniform, *DRILL_OFF_DEG),
                        eps + _signed(uniform, *DRILL_OFF_DEG))
    true_entry = part.drilled_entry(uniform, site)
    true_diameter = round(diameter + 1e-3 * uniform(*DIAMETER_OFF_UM), 5)
    depth = part.depth(uniform, Bore(name, true_entry, true_drill, 0.5 * true_diameter, None))
    if depth is not None and not options.blind:
        raise _NoFit(f"{name}: blind")
    entry, drill = part.turn @ site.entry + part.shift, part.turn @ nominal_drill
    return DrawnHole(
        name=name, diameter_mm=diameter, entry_mm=(float(entry[0]), float(entry[1]),
                                                   float(entry[2])),
        direction=(float(drill[0]), float(drill[1]), float(drill[2])),
        true_diameter_mm=true_diameter,
        true_entry_mm=(float(true_entry[0]), float(true_entry[1]), float(true_entry[2])),
        true_direction=(float(true_drill[0]), float(true_drill[1]), float(true_drill[2])),
        depth_mm=depth, kind=kind,
        lean_deg=math.degrees(math.acos(min(1.0, float(-nominal_drill @ site.normal)))),
        elevation_deg=eps)


def _heights(uniform: Uniform, height_mm: float, n: int) -> list[float]:
    """n heights evenly spaced (a drawn step, at least MIN_SPACING_MM), the pattern
    anywhere on the part END_MM clear of its ends."""
    span = height_mm - 2.0 * END_MM
    if n == 1:
        return [END_MM + uniform(0.0, span)]
    if span / (n - 1) < MIN_SPACING_MM:
        raise ValueError(f"{n} holes do not fit {height_mm:.1f} mm of part "
                         f"{MIN_SPACING_MM} mm apart")
    step = uniform(MIN_SPACING_MM, span / (n - 1))
    start = END_MM + uniform(0.0, span - step * (n - 1))
    return [start + i * step for i in range(n)]


def draw_hole_scene(uniform: Uniform, seed: int, machine_seed: int,
                    options: HoleOptions = HoleOptions()) -> HoleScene:
    """One scene: a part and its holes as `options` ask, on the axis of a calibration
    block scene whose seed, `machine_seed`, is the machine's; `seed` for the run."""
    block = draw_block_scene(uniform, machine_seed, options.max_tilt_deg)
    kind = "tube" if uniform(0.0, 1.0) < TUBE_SHARE else "plate"
    height = round(uniform(*PART_HEIGHT_MM), 3)
    position = (uniform(-PLACEMENT_MM, PLACEMENT_MM), uniform(-PLACEMENT_MM, PLACEMENT_MM))
    heights = _heights(uniform, height, options.holes)
    if kind == "tube":
        diameter = round(uniform(*TUBE_DIAMETER_MM), 3)
        cavity = round(diameter - 2.0 * uniform(*TUBE_WALL_MM), 3)
        size: tuple[float, ...] = (diameter, height)
        yaw, radius = 0.0, 0.5 * diameter
        sites = _tube_sites(uniform, radius, heights)
    else:
        thickness = round(uniform(*PLATE_THICKNESS_MM), 3)
        width = round(uniform(*PLATE_WIDTH_MM), 3)
        size, cavity = (thickness, width, height), 0.0
        yaw, radius = round(uniform(-180.0, 180.0), 4), 0.0
        sites = _plate_sites(uniform, thickness, width, heights)
    c, s = math.cos(math.radians(yaw)), math.sin(math.radians(yaw))
    part = _Part(kind, radius, own_solid(kind, size, cavity),
                 np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]),
                 np.array([position[0], position[1], 0.0]))
    drawn = tuple(_drawn_hole(uniform, f"H{i + 1}", site, part, options)
                  for i, site in enumerate(sites))
    scene = HoleScene(seed=seed, block=block, kind=kind, size_mm=size, cavity_mm=cavity,
                      position_mm=position, yaw_deg=yaw, holes=drawn)
    parse_scene(scene.toml())  # a drawn scene the simulator refuses is a bug here
    return scene


@st.composite
def hole_scenes(draw: st.DrawFn, options: HoleOptions) -> HoleScene:
    """`draw_hole_scene` with hypothesis's draws, the seeds drawn too."""
    seed, machine_seed = draw(st.integers(0, 2**31 - 1)), draw(st.integers(0, 2**31 - 1))
    return draw_hole_scene(hypothesis_uniform(draw), seed, machine_seed, options)


# -- running and comparing --------------------------------------------------------------


def calibrate_scene(scene: HoleScene, work: Path, decimation: int) -> Run:
    """calibrate_axis.mprog on the scene's block (its store: work/cal.sqlite)."""
    return calibrate(CALIBRATE, scene.block, work, decimation)


def measure_scene(scene: HoleScene, work: Path, decimation: int,
                  holes: tuple[DrawnHole, ...] | None = None, out: str = "holes",
                  axis_from: str | None = None) -> Run:
    """The shipped program, copied into `work` beside the drawing of `holes` (default: all
    the scene's), on the drilled part, in the store calibrate_scene filled; in the stored
    calibration of the program `axis_from` (default: the program's own, calibrate_axis)."""
    program = work / "measure_holes.mprog"
    shutil.copy(MEASURE, program)
    (work / "parts").mkdir(exist_ok=True)
    (work / "parts" / "blade_holes.mprog").write_text(
        scene.parts_mprog(scene.holes if holes is None else holes), encoding="utf-8")
    scene_file = work / "holes.toml"
    scene_file.write_text(scene.toml(), encoding="utf-8")
    overrides = [] if axis_from is None else [f'axis_from="{axis_from}"']
    return run_program(program, scene_file, work / out, work / "cal.sqlite", overrides,
                       decimation=decimation)


def measured_holes(run: Run) -> list[dict[str, Any]]:
    """The holes a run measured (a record each, its fields' values): the reported list, or
    on an abort the list as far as it got (docs/language.md, `unreported_values`)."""
    result = run.result
    if "holes" in result["values"]:
        listed = result["values"]["holes"]["value"]
    else:
        listed = next((v["value"] for v in result.get("unreported_values", [])
                       if v["name"] == "holes" and v["procedure"] is None), [])
    return [{k: f["value"] for k, f in h["value"].items()} for h in listed]


@dataclass(frozen=True)
class HoleRuns:
    """calibrate_axis.mprog on the block, then measure_holes.mprog on the drilled part."""

    calibration: Run
    holes: Run | None  # None when the calibration failed


def run_hole_scene(scene: HoleScene, work: Path, decimation: int,
                   calibration_decimation: int | None = None) -> HoleRuns:
    """The block calibrated (at `calibration_decimation`, default `decimation`), then every
    hole measured."""
    cal = calibrate_scene(scene, work, calibration_decimation or decimation)
    if cal.exit_code != 0:
        return HoleRuns(cal, None)
    return HoleRuns(cal, measure_scene(scene, work, decimation))


@dataclass(frozen=True)
class HoleError:
    """One measured hole against the truth (µm, deg); the table frame's x, y, z."""

    name: str
    drawn: DrawnHole
    position_um: tuple[float, float, float]  # measured − true
    axis_part_um: tuple[float, float, float]  # what the stored axis alone puts it off by
    in_view_um: tuple[float, float, float]  # the own error in the machine frame at the
    # hole's table angle: along the view (the focus: +X, deeper), across it (+Y), up (+Z)
    diameter_um: float
    angle_to_view_deg: float  # the true drill's to the line of sight, at the table angle
    axis_angle_error_deg: float  # measured − that

    @property
    def own_um(self) -> tuple[float, float, float]:
        """The measurement's own error: the axis's part taken out."""
        p, a = self.position_um, self.axis_part_um
        return p[0] - a[0], p[1] - a[1], p[2] - a[2]


def truth_of(scene: HoleScene, decimation: int) -> Truth:
    return reveal_truth(VirtualMachine(parse_scene(scene.toml()), decimation=decimation))


def _um(a: Sequence[float], b: npt.NDArray[np.float64]) -> tuple[float, float, float]:
    x, y, z = (UM_PER_MM * (p - q) for p, q in zip(a, b, strict=True))
    return x, y, z


def hole_errors(scene: HoleScene, calibration: Run, measured: list[dict[str, Any]],
                decimation: int) -> list[HoleError]:
    """Each measured hole's errors. The axis's part is where a perfect measurement lands:
    the true entry at the run's table angle, as the CMM's scales read it, taken into the
    table frame through the stored calibration (its origin's error, and for a tilted axis
    the tilt calibrate_axis.mprog does not measure), in the table's own axes of the stored
    direction, as measure_holes.mprog takes them (the simulator's convention)."""
    truth = truth_of(scene, decimation)
    true_in_table = {b.name: b for b in truth.world.holes(None)}
    drawn = {h.name: h for h in scene.holes}
    axis = calibration.result["calibration"]
    basis = TrueAxis(np.zeros(3), np.asarray(axis["direction"], dtype=np.float64)).table_basis()
    out = []
    for hole in measured:
        name, theta = hole["name"], hole["table_angle"]
        true = true_in_table[name]
        at_angle = {b.name: b for b in truth.world.holes(theta)}[name]
        perfect = (basis.T @ machine_to_table(truth.scale_reading_mm(at_angle.entry_mm),
                                              axis["origin_mm"], axis["direction"],
                                              math.radians(theta))).tolist()
        to_view = math.degrees(math.acos(min(1.0, abs(float(at_angle.direction[0])))))
        seen = table_to_machine(basis @ hole["position"], axis["origin_mm"], axis["direction"],
                                math.radians(theta))
        out.append(HoleError(
            name=name, drawn=drawn[name], position_um=_um(hole["position"], true.entry_mm),
            axis_part_um=_um(perfect, true.entry_mm),
            in_view_um=_um(seen, np.array(truth.scale_reading_mm(at_angle.entry_mm))),
            diameter_um=UM_PER_MM * (hole["diameter"] - 2.0 * true.radius_mm),
            angle_to_view_deg=to_view, axis_angle_error_deg=hole["axis_angle"] - to_view))
    return out
