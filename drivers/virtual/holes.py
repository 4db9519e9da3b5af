"""Drilled round holes: their geometry, their checks, and how the camera sees into them.

A hole (`Bore`) is a straight round bore: the drill's axis through the entry point (the
centre of the rim, on the surface) along its unit direction (into the material), a radius,
and a depth along the axis (a flat bottom) or none (through: it runs until it leaves the
part). A `Drilled` body is a convex solid (a block, a cylinder) with bores in it:

- **Mouths.** Each bore opens where it meets the surface: its entry, and for a through
  hole its exit. A mouth's rim is the exact intersection of the bore's cylinder with the
  surface (computed point by point along the bore's generators), projected along the view:
  an ellipse on a plane face, with axes d and d·|cos i| for a hole inclined i from the
  view. It is drawn as a polygon of enough vertices that it departs from the curve by
  under 0.001 px, and its pixels' coverage is exact, as for every silhouette.
- **The surface around it** keeps its own patches and blur (its depth's); the mouths are
  cut out of its coverage exactly (`Patch.cutouts`).
- **Into the bore.** Inside a mouth the line of sight runs on in the void until it meets
  the bore's wall, its bottom, or leaves the part (a through hole: the backlight shows).
  Each pixel is traced at s × s points (s from 1 to 3, as the hole's size in pixels
  allows), and is blurred by the depth of what it meets, through the renderer's
  blended blur levels, so a deep wall is further out of focus than the rim. The mouth
  is the aperture it is all seen through (`Patch.aperture`): a pixel's return cone meets
  the face where it crosses it outside the mouth, so the bore's blurred light stays
  within the mouth (blurred by the rim's own defocus); the share of the cone that the
  mouth passes but that the chief ray's surface does not fill (it meets the wall near the
  rim) is left dark. Without it a flat bottom 2 mm down a Ø1 mm hole, its blur σ ≈ 30 px
  at 2×, spilled up to +800 DN (saturating) over the face for 40 px past the rim.
- **Light in the bore.** The coaxial light runs along the line of sight and so reaches
  whatever the camera sees: it returns albedo·coaxial·cos^p as on a face. The ring light
  reaches a point in the bore only through the mouth: its share is the view factor of the
  mouth's disc from that point (a wall element at depth s in a bore of radius r:
  F = (X² + 2)/(2√(X² + 4)) − X/2 with X = s/r, ½ at the rim, ≈ (r/s)³ deep down; the
  bottom's centre: F = 1/(1 + X²)). A through hole's far opening shows the backlight,
  which lights the wall by its own view factor. Interreflections are left out (the
  walls are dark: they would add a few per cent of a few per cent).
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass, replace
from functools import partial
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from rotcal.drivers.virtual import polygons as pg
from rotcal.drivers.virtual.bodies import (
    BLOCK_PX,
    Body,
    FieldCache,
    Lighting,
    Patch,
    Shader,
    blended_patches,
)
from rotcal.drivers.virtual.coverage import Roi, bounding_roi, coverage
from rotcal.drivers.virtual.optics import Blur, View

Vec = npt.NDArray[np.float64]
Image = npt.NDArray[np.float32]
ON_SURFACE_MM = 1e-3  # an entry point this close to the surface is on it
MIN_TO_SURFACE_DEG = 5.0  # a drill closer to the surface than this skims it
_RIM_SAG_PX = 1e-3  # the rim polygon departs from the curve by at most this
_RIM_SAMPLES = (64, 4096)
_SAMPLE_BUDGET = 250_000  # rays traced per mouth, at most: sets s × s per pixel
_MAX_SUBSAMPLES = 2
_EX = np.array([1.0, 0.0, 0.0])  # the line of sight


@dataclass(frozen=True)
class Bore:
    """A drilled round hole, machine frame (mm): what the truth knows of it."""

    name: str
    entry_mm: Vec  # rim centre: where the axis meets the surface
    direction: Vec  # unit, into the material
    radius_mm: float
    depth_mm: float | None  # along the axis to its flat bottom; None: through

    def axis_point(self, s_mm: npt.ArrayLike) -> Vec:
        return np.asarray(self.entry_mm + np.multiply.outer(np.asarray(s_mm), self.direction))

    def ring(self, n: int) -> Vec:
        """n points round the bore's circle through the entry, ⟂ its axis, (n, 3)."""
        h = self.direction
        helper = _EX if abs(h[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        m1 = helper - (helper @ h) * h
        m1 /= np.linalg.norm(m1)
        m2 = np.cross(h, m1)
        phi = np.linspace(0.0, 2.0 * math.pi, n, endpoint=False)
        out: Vec = self.entry_mm + self.radius_mm * (np.cos(phi)[:, None] * m1
                                                     + np.sin(phi)[:, None] * m2)
        return out


class Solid(Body, Protocol):
    """A convex body that can be drilled: it answers where lines cross its surface."""

    def line_span(self, points: npt.NDArray[np.floating[Any]], direction: Vec,
                  origin: Vec | None = None) -> tuple[npt.NDArray[np.floating[Any]],
                                                      npt.NDArray[np.floating[Any]]]: ...

    def surface_part(self, points: Vec) -> tuple[Vec, npt.NDArray[np.intp], Vec]: ...

    @property
    def shape_key(self) -> Hashable: ...

    def patches(self, view: View, blur: Blur, lighting: Lighting, visible: pg.Polygon,
                fields: FieldCache | None = None, cutouts: tuple[pg.Polygon, ...] = ()
                ) -> list[Patch]:
        """Body.patches, knowing the mouths that the drilled body cuts out of them."""
        ...


def bore_problem(solid: Solid, bore: Bore, table_up: Vec) -> tuple[str, str] | None:
    """What is wrong with drilling `bore` into `solid`, as (key, message), or None.

    The key is the hole's own (`entry`, `direction`, `depth`); the checks are those the
    renderer relies on: the entry on the surface, the drill into it at least 5° from the
    surface, each rim on one face (a plane face's rim is one ellipse), a blind hole's
    bottom inside the part, and the entry not on the face that stands on the table (whose
    outward normal is −`table_up`).
    """
    c, h = bore.entry_mm[np.newaxis, :], bore.direction
    distance, part, normal = solid.surface_part(c)
    if abs(distance[0]) > ON_SURFACE_MM:
        where = "outside" if distance[0] > 0 else "inside"
        return "entry", (f"is {abs(distance[0]):.4g} mm {where} the surface; an entry lies "
                         f"on it (within {ON_SURFACE_MM} mm)")
    into = -float(normal[0] @ h)
    if into <= 0.0:
        return "direction", "points out of the part; a hole is drilled into it"
    to_surface = 90.0 - math.degrees(math.acos(min(1.0, into)))
    if to_surface < MIN_TO_SURFACE_DEG:
        return "direction", (f"is {to_surface:.3g}° from the surface; a drill at least "
                             f"{MIN_TO_SURFACE_DEG}° from it is needed")
    if normal[0] @ table_up < -0.999:
        return "entry", "is on the face that stands on the table"
    ring = bore.ring(_RIM_SAMPLES[0])
    s_in, s_out = solid.line_span(ring, h)
    if not (s_in <= s_out).all() or (
            solid.surface_part(ring + s_in[:, None] * h)[1] != part[0]).any():
        return "entry", "the rim reaches past the edge of its face; keep the hole inside it"
    if bore.depth_mm is None:
        exit_parts = solid.surface_part(ring + s_out[:, None] * h)[1]
        if (exit_parts != exit_parts[0]).any():
            return "entry", "the exit rim reaches past the edge of a face"
        return None
    bottom = ring + bore.depth_mm * h
    if (solid.surface_part(bottom)[0] >= 0.0).any():
        return "depth", (f"{bore.depth_mm} mm reaches past the part's far side "
                         f"({float(solid.line_span(c, h)[1][0]):.4g} mm along the drill "
                         "from the entry); make it shorter, or \"through\"")
    return None


def _wall_view_factor(x: npt.NDArray[np.float32]) -> npt.NDArray[np.float32]:
    """View factor from a bore's wall at depth x·r to its mouth's disc (radius r)."""
    out: npt.NDArray[np.float32] = (x * x + 2.0) / (2.0 * np.sqrt(x * x + 4.0)) - 0.5 * x
    return out


def _bottom_view_factor(x: float) -> float:
    """View factor from a flat bottom's centre at depth x·r to the mouth's disc."""
    return 1.0 / (1.0 + x * x)


@dataclass(frozen=True)
class Mouth:
    """Where a bore opens on the surface, seen by the camera: the rim as a polygon."""

    bore: Bore
    polygon: pg.Polygon  # the rim, in pixels
    axial_mm: float  # where on the axis the mouth is: 0 at the entry, the length at the exit
    far_axial_mm: float | None  # a through hole's other mouth (None: blind)


@dataclass(frozen=True)
class Drilled:
    """A convex solid with round holes in it (a drilled plate, a drilled cylinder)."""

    solid: Solid
    bores: tuple[Bore, ...]
    albedo: float

    @property
    def name(self) -> str:
        return self.solid.name

    def silhouette(self, view: View, fields: FieldCache | None = None) -> pg.Polygon:
        return self.solid.silhouette(view, fields)

    def first_hit(self, view: View, point_px: Vec) -> float | None:
        return self.solid.first_hit(view, point_px)

    def patches(self, view: View, blur: Blur, lighting: Lighting, visible: pg.Polygon,
                fields: FieldCache | None = None) -> list[Patch]:
        fields = FieldCache() if fields is None else fields
        mouths = [m for b in self.bores for m in self._mouths(b, view, fields)
                  if not pg.is_empty(pg.intersect(m.polygon, visible))]
        cuts = tuple(m.polygon for m in mouths)
        out = self.solid.patches(view, blur, lighting, visible, fields, cuts)
        if not mouths:
            return out
        out = [replace(p, cutouts=p.cutouts + cuts) for p in out]
        for m in mouths:
            out += _BoreView(self.solid, m, self.albedo, view, lighting, fields).patches(blur)
        return out

    def _mouths(self, bore: Bore, view: View, fields: FieldCache) -> list[Mouth]:
        """The bore's mouths that face the camera (their centre is the first surface on
        the line of sight); the rims kept in `fields` (they follow the view's plane, not
        its focus)."""
        h = bore.direction
        length = float(self.solid.line_span(bore.entry_mm[np.newaxis, :], h)[1][0])
        ends = [(0.0, 0)] if bore.depth_mm is not None else [(0.0, 0), (length, 1)]
        out = []
        for axial, side in ends:
            centre = bore.axis_point(axial)[np.newaxis, :]
            first = self.solid.line_span(centre, _EX)[0][0]
            if abs(first) > ON_SURFACE_MM:
                continue  # the mouth faces away, or the part hides it
            key = ("rim", self.solid.shape_key, _bore_key(bore), side, view.projection_key)
            rim, = fields.field(key, partial(self._rim, bore, side, view))
            out.append(Mouth(bore, rim, axial,
                             None if bore.depth_mm is not None else length - axial))
        return out

    def _rim(self, bore: Bore, side: int, view: View) -> tuple[pg.Polygon]:
        """The rim of the bore's entry (side 0) or exit (1) in pixels (alone in a tuple, a
        field's form): enough points round
        it to depart from the curve by under `_RIM_SAG_PX`."""
        radius_px = bore.radius_mm / view.pixel_mm
        n = int(np.clip(math.ceil(math.pi * math.sqrt(radius_px / (2.0 * _RIM_SAG_PX))),
                        *_RIM_SAMPLES))
        ring = bore.ring(n)
        h = bore.direction
        rim = ring + self.solid.line_span(ring, h)[side][:, None] * h
        return (pg.hull(view.to_px(rim[:, 1], rim[:, 2])),)


def _bore_key(bore: Bore) -> Hashable:
    return (bore.entry_mm.tobytes(), bore.direction.tobytes(), bore.radius_mm, bore.depth_mm)


class _BoreView:
    """What the camera sees through one mouth: shade and defocus, traced per pixel.

    The lines of sight are traced from the entry's x (not the focal point's), so what they
    meet keeps in `fields` while the focal point moves along them: a focus scan only moves
    its defocus. The pixels whose sight meets the part are kept in the order of the depth
    they meet, so a blur level finds its own (those within its hat) without a pass over the
    mouth's box."""

    def __init__(self, solid: Solid, mouth: Mouth, albedo: float, view: View,
                 lighting: Lighting, fields: FieldCache | None = None) -> None:
        self._solid = solid
        self._mouth = mouth
        self._albedo = albedo
        self._view = view
        self._lighting = lighting
        self._fields = FieldCache() if fields is None else fields
        self._box = bounding_roi(mouth.polygon)

    def patches(self, blur: Blur) -> list[Patch]:
        b, m = self._mouth.bore, self._mouth
        key = ("bore", self._solid.shape_key, _bore_key(b), m.axial_mm, m.far_axial_mm,
               self._albedo, self._lighting, self._view.plane_affine().tobytes(), self._box)
        shade, unweighted, rows, cols, met_x = self._fields.field(
            key, lambda: self._trace(self._box))
        if rows.size == 0:
            return []
        # the defocus of each pixel whose sight meets the part, in increasing order
        seen = met_x - (self._view.focus_mm[0] - b.entry_mm[0])
        levels = blur.levels(float(seen[0]), float(seen[-1]))
        poly, box = m.polygon, self._box

        def within(lo: float, hi: float) -> slice:
            """The pixels (in depth order) whose defocus lies in lo..hi."""
            return slice(int(np.searchsorted(seen, lo, "left")),
                         int(np.searchsorted(seen, hi, "right")))

        low, high = poly.min(axis=0), poly.max(axis=0)

        def support(lo: float, hi: float) -> list[pg.Polygon]:
            """The box of the pixels whose defocus lies in lo..hi, a pixel wider, within
            the mouth's: the mouth (the patches' aperture) bounds it where it counts
            (render.py), a 4-vertex polygon clipped at no cost."""
            at = within(lo, hi)
            if at.start >= at.stop:
                return []
            r, c = rows[at], cols[at]
            u0 = max(box.u0 + float(c.min()) - 1.0, float(low[0]))
            v0 = max(box.v0 + float(r.min()) - 1.0, float(low[1]))
            u1 = min(box.u0 + float(c.max()) + 1.0, float(high[0]))
            v1 = min(box.v0 + float(r.max()) + 1.0, float(high[1]))
            return [np.array([[u0, v0], [u1, v0], [u1, v1], [u0, v1]])]

        def hat(xp: list[float], fp: Vec) -> Shader:
            """np.interp of the defocus at the pixels within the hat, 0 elsewhere: where
            the sight misses the part or passes through, coverage · (L − B) is 0."""
            at = within(xp[0] if fp[0] == 0.0 else -math.inf,
                        xp[-1] if fp[-1] == 0.0 else math.inf)

            def weight(roi: Roi) -> Image:
                w = np.zeros(roi.shape, dtype=np.float32)
                r, c = rows[at] + (box.v0 - roi.v0), cols[at] + (box.u0 - roi.u0)
                keep = (r >= 0) & (r < w.shape[0]) & (c >= 0) & (c < w.shape[1])
                w[r[keep], c[keep]] = np.interp(seen[at][keep], xp, fp)
                return w
            return weight

        rim_x = float(b.axis_point(m.axial_mm)[0])
        return blended_patches(poly, levels, self._view.focus_mm[0],
                               lambda roi: self._cut(shade, roi).copy(), hat, support,
                               unweighted=lambda roi: self._cut(unweighted, roi),
                               aperture=(poly, rim_x))

    def _cut(self, a: Image, roi: Roi) -> Image:
        """The part over an ROI inside the box of an image over the box."""
        b = self._box
        return a[roi.v0 - b.v0:roi.v1 - b.v0, roi.u0 - b.u0:roi.u1 - b.u0]

    def _trace(self, roi: Roi) -> tuple[Image, Image, npt.NDArray[np.int32],
                                        npt.NDArray[np.int32], Vec]:
        """Trace k × k lines of sight in each pixel the mouth touches (float32, from the
        entry point: 0.1 nm over the few mm a hole spans): (radiance; the mouth's
        coverage · (radiance − backlight), what every level of it weights; the rows and
        columns in the ROI of the pixels whose sight meets the part, and the x of what each
        meets from the entry's, in increasing x)."""
        cov = coverage(self._mouth.polygon, roi)
        traced = cov > 0.0
        rows, cols = np.nonzero(traced)
        k = int(np.clip(math.isqrt(_SAMPLE_BUDGET // max(rows.size, 1)), 1, _MAX_SUBSAMPLES))
        offsets = (np.arange(k) + 0.5) / k - 0.5
        u = (cols + roi.u0)[:, None, None] + offsets[None, None, :]
        v = (rows + roi.v0)[:, None, None] + offsets[None, :, None]
        plane = self._view.plane_affine()
        entry = self._mouth.bore.entry_mm
        points = np.empty((rows.size, k, k, 3), dtype=np.float32)
        points[..., 0] = 0.0  # the lines start on the entry's x
        points[..., 1] = plane[0, 0] * u + plane[0, 1] * v + (plane[0, 2] - entry[1])
        points[..., 2] = plane[1, 0] * u + plane[1, 1] * v + (plane[1, 2] - entry[2])
        radiance, hit, through = self._sights(points.reshape(-1, 3))
        shade = np.zeros(roi.shape, dtype=np.float32)
        shade[rows, cols] = radiance.reshape(-1, k * k).mean(axis=1)
        # where the sight passes through, the backlight shows and there is nothing to blur:
        # a pixel's depth is that of what it meets elsewhere; a pixel that is all through
        # is left out of the levels (it adds nothing at any blur)
        met = ~through.reshape(-1, k * k)
        count = met.sum(axis=1)
        depth = np.where(met, hit.reshape(-1, k * k), 0.0).sum(axis=1, dtype=np.float64)
        met = count > 0
        met_x = depth[met] / count[met]
        by_depth = np.argsort(met_x, kind="stable")
        unweighted = shade - np.float32(self._lighting.backlight)
        unweighted *= cov
        at = np.asarray(np.column_stack([rows, cols])[met][by_depth], dtype=np.int32)
        return shade, unweighted, at[:, 0], at[:, 1], met_x[by_depth]  # int32: kept

    def _sights(self, points: npt.NDArray[np.float32]
                ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32],
                           npt.NDArray[np.bool_]]:
        """`_sight` of each point, `BLOCK_PX` at a time (each line on its own)."""
        radiance = np.empty(len(points), dtype=np.float32)
        hit = np.empty(len(points), dtype=np.float32)
        through = np.empty(len(points), dtype=np.bool_)
        for i in range(0, len(points), BLOCK_PX):
            at = slice(i, i + BLOCK_PX)
            radiance[at], hit[at], through[at] = self._sight(points[at])
        return radiance, hit, through

    def _sight(self, points: npt.NDArray[np.float32]
               ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32],
                          npt.NDArray[np.bool_]]:
        """(radiance, x of what is met, passes through) along +X from each point (mm from
        the entry), through the mouth."""
        bore, light = self._mouth.bore, self._lighting
        h, r = bore.direction.astype(np.float32), bore.radius_mm
        s_in, s_out = self._solid.line_span(points, _EX, bore.entry_mm)
        wh = points @ h
        w_perp = points - wh[:, None] * h
        e_perp = (_EX - bore.direction[0] * bore.direction).astype(np.float32)
        qa = float(e_perp @ e_perp)
        if qa > 1e-12:
            qb = 2.0 * (w_perp @ e_perp)
            qc = np.einsum("ij,ij->i", w_perp, w_perp) - np.float32(r * r)
            t_wall = (-qb + np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
        else:  # sighting straight down the bore: no wall in the way
            t_wall = np.full(len(points), np.inf, dtype=np.float32)
        t_wall = np.maximum(t_wall, s_in)
        if bore.depth_mm is not None and h[0] > 1e-6:
            t_bottom = (np.float32(bore.depth_mm) - wh) / h[0]
        else:
            t_bottom = np.full(len(points), np.inf, dtype=np.float32)
        through = (s_out < np.minimum(t_wall, t_bottom)) | (s_in > s_out)
        on_bottom = ~through & (t_bottom < t_wall)
        t = np.where(through, s_out, np.minimum(t_wall, t_bottom))
        t = np.where(np.isfinite(t), t, 0.0)  # a line that misses the part: at the entry
        axial = wh + t * h[0]
        rho_x = w_perp[:, 0] + t * e_perp[0]  # the wall's x offset from the axis: its facing
        facing = np.where(on_bottom, h[0], rho_x / np.float32(r))
        near = np.abs(axial - np.float32(self._mouth.axial_mm)) / np.float32(r)
        sky = _wall_view_factor(near)
        if bore.depth_mm is not None:
            sky = np.where(on_bottom, _bottom_view_factor(bore.depth_mm / r), sky)
        radiance = light.radiance(self._albedo, facing, sky)
        if self._mouth.far_axial_mm is not None:
            far = np.abs(axial - np.float32(self._mouth.far_axial_mm)) / np.float32(r)
            radiance = radiance + np.float32(self._albedo * light.backlight) \
                * _wall_view_factor(far)
        seen = np.where(through, np.float32(light.backlight), radiance).astype(np.float32)
        return seen, (points[:, 0] + t).astype(np.float32), through
