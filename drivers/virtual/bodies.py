"""Solids in the machine frame at one table angle, as the renderer sees them.

A body answers three questions for a camera view: its silhouette (a convex polygon in
pixels), where a ray first meets it (for occlusion between bodies), and its visible surface
cut into patches of one blur each (`Patch`), each able to shade its own pixels.
Two shapes cover the artifacts so far: convex polyhedra (blocks, gauge blocks) and right
circular cylinders (pins, the table itself).
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, Protocol

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.drivers.virtual import polygons as pg
from rotcal.drivers.virtual.coverage import Roi, bounding_roi, coverage
from rotcal.drivers.virtual.optics import Blur, View, blur_radius_px
from rotcal.drivers.virtual.texture import TEXEL_MM, TILE_TEXELS, sample_plane

Vec = npt.NDArray[np.float64]
Image = npt.NDArray[np.float32]
_FACING_EPS = 1e-9  # |n_x| below this: a face seen exactly edge-on
_HALF_GRID_TEXELS = 1.5  # texture sampled on a half grid when a pixel spans ≤ this many
_GRAZING = 0.02  # a face turned further than this (cos) shows its texture foreshortened
# ≥ 50×, far below a pixel: it is rendered at its mean brightness, over coarser blur levels
_GRAZING_STRIDE = 8
BLOCK_PX = 1 << 14
"""Rays traced at a time (a curved face's pixels, a bore's lines of sight): their few
dozen temporaries stay in the processor's cache, which a whole field's would not (4x
faster on a bore's 180 000 rays, measured)."""


@dataclass(frozen=True)
class Lighting:
    """Light levels as fractions of the sensor's full well at the set exposure."""

    coaxial: float  # through-the-lens light, returned by faces turned toward the camera
    diffuse: float  # ring light, returned by every surface
    backlight: float  # behind the scene: what the camera sees past the artifacts
    coaxial_exponent: float  # lobe of the coaxial return: albedo·coaxial·cos^p

    def radiance(self, albedo: float, facing: npt.ArrayLike,
                 sky: float | npt.NDArray[np.floating[Any]] = 1.0
                 ) -> npt.NDArray[np.floating[Any]]:
        """Radiance of a surface whose normal makes cos = `facing` with −X (its precision).

        `sky` is the share of the ring light's hemisphere the surface sees (1 on an open
        face; less inside a hole, holes.py)."""
        c = np.clip(np.asarray(facing), 0.0, 1.0)
        return np.asarray(albedo * (self.diffuse * sky
                                    + self.coaxial * c ** self.coaxial_exponent))


@dataclass(frozen=True)
class Material:
    albedo: float
    texture_rms: float  # relative RMS of the machined texture (0: none)
    texture_tile: npt.NDArray[np.float32] | None


Shader = Callable[[Roi], Image]  # a new array over the ROI (the renderer works on it in place)
_KEPT_FIELDS = 64  # a blade, its bores and their rims, the table
_KEPT_FIELD_BYTES = 160 << 20  # and the oldest go first past this: a full-resolution
# pose's fields (the blade 60 MB, a Ø1.5 mm bore 30 MB) and little more, all a focus scan
# needs: a pose left is not found again (the axes' repeatability moves it)


class FieldCache:
    """A camera's last few surface fields that keep while the focal point moves along
    the line of sight: per-pixel geometry and shade computed from rays that start on a
    fixed plane (not at the focal point), so that only their depth relative to the focus
    changes in a focus scan, and the outlines that follow the view's projection alone
    (silhouettes, rims). A field is keyed by everything it follows from (the body's shape
    and material, the view's projection, the pixels it covers), so a move across the line
    of sight or a turn of the table makes it afresh. The least recently used go first,
    past `_KEPT_FIELDS` fields or `_KEPT_FIELD_BYTES`."""

    def __init__(self) -> None:
        self._held: OrderedDict[Hashable, tuple[tuple[npt.NDArray[Any], ...], int]] = (
            OrderedDict())

    def field(self, key: Hashable, make: Callable[[], tuple[npt.NDArray[Any], ...]]
              ) -> tuple[npt.NDArray[Any], ...]:
        """The field of `key` (read-only arrays), made by `make` when not held."""
        held = self._held.get(key)
        if held is None:
            arrays = make()
            for a in arrays:
                a.flags.writeable = False
            held = self._held[key] = (arrays, sum(a.nbytes for a in arrays))
            while len(self._held) > 1 and (
                    len(self._held) > _KEPT_FIELDS
                    or sum(n for _, n in self._held.values()) > _KEPT_FIELD_BYTES):
                self._held.popitem(last=False)
        self._held.move_to_end(key)
        return held[0]


@dataclass(frozen=True)
class Patch:
    """A convex piece of visible surface, in pixels, blurred as if at `depth_mm` (x)."""

    polygon: pg.Polygon
    depth_mm: float
    shade: Shader
    weight: Shader | None = None  # share of the surface's light in this patch (None: all)
    cutouts: tuple[pg.Polygon, ...] = ()  # convex pieces of it that are not surface (holes)
    # what shade and weight follow from, when nothing of them changes as the focal point
    # moves along the line of sight: the renderer may keep the patch's layer from one
    # capture to the next (render.LayerCache). None: made afresh each time.
    key: Hashable | None = None
    # coverage · (L − B) over an ROI inside the polygon's box, read-only, when the body
    # keeps it for every level alike (a bore's mouth, a drilled tube): the renderer then
    # only weights it, unless something hides the patch. None: the renderer makes it from
    # the polygon.
    unweighted: Shader | None = None
    # the opening the patch is seen through, and its depth x (mm), when it lies behind one
    # (a bore's wall and bottom, behind its mouth): the return cone through a pixel meets
    # the surface around the opening where it crosses it there, so the patch's blurred
    # light is kept to the share of each pixel's cone that passes the opening (the
    # opening's coverage blurred by its own defocus). The patch lies within the opening,
    # which bounds it where its coverage counts (when something hides it), so its polygon
    # may be a box round its pixels. None: seen in the open.
    aperture: tuple[pg.Polygon, float] | None = None


class Body(Protocol):
    @property
    def name(self) -> str: ...

    def silhouette(self, view: View, fields: FieldCache | None = None) -> pg.Polygon:
        """Its outline in pixels (convex); `fields` may keep it (it follows the view's
        projection, not its focus)."""
        ...

    def first_hit(self, view: View, point_px: Vec) -> float | None:
        """x (mm) where the ray through a pixel point first meets the body, or None."""
        ...

    def patches(self, view: View, blur: Blur, lighting: Lighting, visible: pg.Polygon,
                fields: FieldCache | None = None) -> list[Patch]:
        """The visible surface in patches; `visible` is the part of the body's silhouette
        within reach of the image (`within_reach`), which the renderer has already (a
        cylinder's silhouette costs a hull of its rims); `fields` keeps what does not
        change in a focus scan (None: all made afresh)."""
        ...


def within_reach(poly: pg.Polygon, view: View, blur: Blur) -> pg.Polygon:
    """The part of a polygon whose light can reach the sensor through the widest blur: the
    whole sensor's, also when only a window of it is rendered (View.sensor_box_px)."""
    reach = blur_radius_px(blur.max_sigma_mm / view.pixel_mm) + 2.0
    u_min, v_min, u_max, v_max = view.sensor_box_px
    return pg.clip_rect(poly, u_min - reach, v_min - reach, u_max + reach, v_max + reach)


def _roi_grid(roi: Roi) -> tuple[Vec, Vec]:
    u = np.arange(roi.u0, roi.u1, dtype=np.float64)
    v = np.arange(roi.v0, roi.v1, dtype=np.float64)
    return u[np.newaxis, :], v[:, np.newaxis]


def _textured(base: npt.ArrayLike, material: Material, roi: Roi,
              sample: Callable[[Image], Image]) -> Image:
    """base · (1 + rms·T), a new array, with T = sample(tile) the texture over the ROI."""
    base32 = np.asarray(base, dtype=np.float32)
    if material.texture_rms == 0.0 or material.texture_tile is None:
        return np.broadcast_to(base32, roi.shape).astype(np.float32)
    out = sample(material.texture_tile)
    out *= base32 * np.float32(material.texture_rms)
    out += base32
    return out


def _wrapped(s_mm: Vec) -> Image:
    """Texel coordinates of face coordinates, folded into one tile (remap needs < 2^15)."""
    x = (s_mm * (1.0 / TEXEL_MM)).astype(np.float32)
    x -= np.float32(TILE_TEXELS) * np.floor(x * np.float32(1.0 / TILE_TEXELS))
    return x


def _strip(poly: pg.Polygon, gradient: Vec, lo: float, hi: float) -> pg.Polygon:
    """The part of a convex polygon where lo ≤ gradient · (u, v, 1) ≤ hi (±inf: open)."""
    normal = (float(gradient[0]), float(gradient[1]))
    if hi < math.inf:
        poly = pg.clip_halfplane(poly, normal, hi - float(gradient[2]))
    if lo > -math.inf:
        poly = pg.clip_halfplane(poly, (-normal[0], -normal[1]), float(gradient[2]) - lo)
    return poly


Hat = Callable[[list[float], Vec], Shader]
"""A level's weight over an ROI, given its hat's knots (the level and its neighbours, mm
of defocus) and the hat's values there."""


def interpolated(defocus: Callable[[Roi], Vec], share: Shader | None = None) -> Hat:
    """The hat at `defocus(roi)`, the surface's defocus (mm) at the ROI's pixels, times
    `share(roi)` if given (the pixels that belong to this surface, 1, rather than to another
    surface of the same body, 0)."""
    def hat(xp: list[float], fp: Vec) -> Shader:
        def weight(roi: Roi) -> Image:
            d = np.broadcast_to(defocus(roi), roi.shape)
            w = np.interp(d.ravel(), xp, fp).astype(np.float32).reshape(roi.shape)
            if share is not None:
                w *= share(roi)
            return w
        return weight
    return hat


def traced(depth: Callable[[Roi], Image], focus: float, share: Shader | None = None) -> Hat:
    """The hat at the defocus `depth(roi) − focus` of a traced surface (float32 depths, mm),
    times `share(roi)` if given: `interpolated`, in the field's own float32, three times
    faster than np.interp (which works in float64) over a blade's million pixels.

    A level's hat is 1 at it and 0 at its neighbours (an end level's held beyond it), so it
    is the least of its pieces' lines, each zero at one knot, clipped to 0…1. The knot is
    taken off in two float32 parts, its nearest float32 and the rest: near the knot the
    first difference is exact, so the defocus keeps float64's precision where the hat is
    steep, and the weights are np.interp's to float32 rounding."""
    def hat(xp: list[float], fp: Vec) -> Shader:
        lines = []
        for x0, x1, f0, f1 in zip(xp[:-1], xp[1:], fp[:-1], fp[1:], strict=True):
            zero = (x1 if f0 else x0) + focus
            head = np.float32(zero)
            lines.append((head, np.float32(zero - float(head)), np.float32((f1 - f0) / (x1 - x0))))

        def weight(roi: Roi) -> Image:
            d = depth(roi)
            w: Image | None = None
            for head, rest, slope in lines:
                line = d - head  # a new array
                line -= rest
                line *= slope
                w = line if w is None else np.minimum(w, line, out=w)
            assert w is not None  # a hat has two knots at least
            np.clip(w, np.float32(0.0), np.float32(1.0), out=w)
            if share is not None:
                w *= share(roi)
            return w
        return weight
    return hat


def blended_patches(whole: pg.Polygon, levels: list[float], focus_x: float, shade: Shader,
                    hat: Hat, support: Callable[[float, float], list[pg.Polygon]],
                    share: Shader | None = None, key: Hashable | None = None,
                    unweighted: Shader | None = None,
                    aperture: tuple[pg.Polygon, float] | None = None) -> list[Patch]:
    """Patches of a surface whose defocus varies: one per blur level, with hat weights.

    Level i is blurred as at `levels[i]` and weighted by the hat that is 1 there and falls
    to 0 at its neighbours, so the weights add up to 1 everywhere on the surface and no
    seam shows between levels. `hat` gives a level's weight (`interpolated`: np.interp of
    the surface's defocus), `support(lo, hi)` the convex pieces of the surface whose
    defocus lies in lo..hi (more is harmless: the weight is 0 there), and `share(roi)`, if
    given, the weight of a single level (the pixels that belong to this surface). `key`, if
    given, is what `shade` and `share` follow from (`Patch.key`); the single level of a
    surface within one step of focus carries it (blended levels' weights move with the
    focus). `unweighted` and `aperture`, if given, are `Patch.unweighted` and
    `Patch.aperture` of every level.
    """
    if len(levels) == 1:
        return [Patch(whole, focus_x + levels[0], shade, share, key=key,
                      unweighted=unweighted, aperture=aperture)]
    out: list[Patch] = []
    for i, level in enumerate(levels):
        lo = levels[i - 1] if i > 0 else -math.inf
        hi = levels[i + 1] if i + 1 < len(levels) else math.inf
        # the hat over its own level and its neighbours only: np.interp gives the same
        # values as over every level (0 beyond them, its ends held), and searches fewer
        near = slice(max(i - 1, 0), i + 2)
        values = np.zeros(len(levels))
        values[i] = 1.0
        weight = hat(levels[near], values[near])
        out += [Patch(p, focus_x + level, shade, weight, unweighted=unweighted,
                      aperture=aperture)
                for p in support(lo, hi) if not pg.is_empty(p)]
    return out


@dataclass(frozen=True)
class Face:
    """A planar face: vertex indices (either winding), outward normal, texture frame."""

    indices: tuple[int, ...]
    normal: Vec
    origin: Vec  # texture frame: s1 along e1 (the marks), s2 along e2
    e1: Vec
    e2: Vec
    texture_offset_texels: tuple[float, float]


@dataclass(frozen=True)
class ConvexPolyhedron:
    name: str
    vertices: Vec  # (n, 3) machine frame, mm
    faces: tuple[Face, ...]
    material: Material

    def silhouette(self, view: View, fields: FieldCache | None = None) -> pg.Polygon:
        return pg.hull(view.to_px(self.vertices[:, 1], self.vertices[:, 2]))

    def first_hit(self, view: View, point_px: Vec) -> float | None:
        y, z = view.plane_affine() @ np.array([point_px[0], point_px[1], 1.0])
        enter, leave = -math.inf, math.inf
        for f in self.faces:
            n = f.normal
            rhs = float(n @ self.vertices[f.indices[0]]) - n[1] * y - n[2] * z
            if n[0] < -_FACING_EPS:
                enter = max(enter, rhs / n[0])
            elif n[0] > _FACING_EPS:
                leave = min(leave, rhs / n[0])
            elif rhs < 0.0:
                return None
        return enter if enter <= leave else None

    def line_span(self, points: npt.NDArray[np.floating[Any]], direction: Vec,
                  origin: Vec | None = None) -> tuple[npt.NDArray[np.floating[Any]],
                                                      npt.NDArray[np.floating[Any]]]:
        """(s_in, s_out): where the lines origin + p + s·direction enter and leave the
        solid (s_in > s_out where a line misses it); `points` (n, 3) in mm from `origin`
        (default 0), in their own precision (float32 for a hole's pixels)."""
        at = np.zeros(3) if origin is None else origin
        s_in = np.full(len(points), -np.inf, dtype=points.dtype)
        s_out = np.full(len(points), np.inf, dtype=points.dtype)
        for f in self.faces:
            n = f.normal
            a = float(n @ direction)
            c = float(n @ (self.vertices[f.indices[0]] - at))
            gap = c - (points[:, 0] * n[0] + points[:, 1] * n[1] + points[:, 2] * n[2])
            if a < -_FACING_EPS:
                np.maximum(s_in, gap / a, out=s_in)
            elif a > _FACING_EPS:
                np.minimum(s_out, gap / a, out=s_out)
            else:
                s_in[gap < 0.0] = np.inf
        return s_in, s_out

    def surface_part(self, points: Vec) -> tuple[Vec, npt.NDArray[np.intp], Vec]:
        """(signed distance mm, face index, its outward normal) of the face nearest each
        point (n, 3): exact inside and beside a face, negative inside."""
        normals = np.array([f.normal for f in self.faces])
        offsets = np.array([float(f.normal @ self.vertices[f.indices[0]]) for f in self.faces])
        signed = points @ normals.T - offsets[np.newaxis, :]
        part = np.argmax(signed, axis=1)
        return signed[np.arange(len(points)), part], part, normals[part]

    @property
    def shape_key(self) -> Hashable:
        """What its shape follows from (its vertices and faces)."""
        return ("polyhedron", self.vertices.tobytes(), tuple(f.indices for f in self.faces),
                np.array([f.normal for f in self.faces]).tobytes())

    def patches(self, view: View, blur: Blur, lighting: Lighting, visible: pg.Polygon,
                fields: FieldCache | None = None, cutouts: tuple[pg.Polygon, ...] = ()
                ) -> list[Patch]:
        """Each face turned to the camera, in strips by its depth; `cutouts` are the
        drilled body's to set on the patches (`Patch.cutouts`; a face's layer is kept
        with them, render.LayerCache)."""
        plane = view.plane_affine()  # (y, z) = plane · (u, v, 1)
        focus_x = view.focus_mm[0]
        out: list[Patch] = []
        for f in self.faces:
            n = f.normal
            if n[0] >= -_FACING_EPS:
                continue
            corners = self.vertices[list(f.indices)]
            poly = within_reach(pg.ccw(view.to_px(corners[:, 1], corners[:, 2])), view, blur)
            if pg.is_empty(poly):
                continue
            c = float(n @ corners[0])
            # x on the face is affine in (u, v): x = depth · (u, v, 1)
            depth = (np.array([0.0, 0.0, c]) - n[1] * plane[0] - n[2] * plane[1]) / n[0]
            out += self._face_patches(f, poly, depth, plane, focus_x, blur, lighting)
        return out

    def _face_patches(self, f: Face, poly: pg.Polygon, depth: Vec, plane: Vec, focus_x: float,
                      blur: Blur, lighting: Lighting) -> list[Patch]:
        defocus = poly @ depth[:2] + depth[2] - focus_x
        grazing = -f.normal[0] < _GRAZING
        levels = blur.levels(float(defocus.min()), float(defocus.max()),
                             stride=_GRAZING_STRIDE if grazing else 1)
        gradient = depth - np.array([0.0, 0.0, focus_x])  # defocus = gradient · (u, v, 1)
        rows3 = np.vstack([depth, plane])  # (x, y, z) = rows3 · (u, v, 1)
        s1 = f.e1 @ rows3 - np.array([0.0, 0.0, f.e1 @ f.origin])
        s2 = f.e2 @ rows3 - np.array([0.0, 0.0, f.e2 @ f.origin])
        texel = np.vstack([s1, s2]) / TEXEL_MM
        texel[:, 2] += np.array(f.texture_offset_texels)
        base = float(lighting.radiance(self.material.albedo, -f.normal[0]))
        material = self.material
        if grazing:
            material = Material(material.albedo, 0.0, None)
        # a pixel spanning ≲ 1.5 texels: the half grid holds the texture
        half_grid = bool(abs(texel[0, 0]) + abs(texel[0, 1]) <= _HALF_GRID_TEXELS)

        def shade(roi: Roi) -> Image:
            return _textured(base, material, roi,
                             lambda t: sample_plane(t, texel, roi, half_grid))

        key = ("plane", base, material.texture_rms, texel.tobytes(), half_grid)
        return blended_patches(poly, levels, focus_x, shade,
                               interpolated(_affine_defocus(gradient)),
                               lambda lo, hi: [_strip(poly, gradient, lo, hi)], key=key)


def _affine_defocus(gradient: Vec) -> Callable[[Roi], Vec]:
    """Defocus = gradient · (u, v, 1) over an ROI: a plane's."""
    def defocus(roi: Roi) -> Vec:
        u, v = _roi_grid(roi)
        out: Vec = gradient[0] * u + gradient[1] * v + gradient[2]
        return out
    return defocus


def _perpendicular_frame(axis: Vec) -> tuple[Vec, Vec]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    m1 = helper - (helper @ axis) * axis
    m1 /= np.linalg.norm(m1)
    return m1, np.cross(axis, m1)


@dataclass(frozen=True)
class Cylinder:
    """A right circular cylinder: base centre, unit axis, radius, height (mm)."""

    name: str
    base: Vec
    axis: Vec
    radius_mm: float
    height_mm: float
    reference: Vec  # unit, ⟂ axis: azimuth 0 of the texture (turns with the table)
    material: Material
    rim_samples: int = 360
    cavity_radius_mm: float = 0.0  # a hollow along the axis (a blade's), open at no end

    def silhouette(self, view: View, fields: FieldCache | None = None) -> pg.Polygon:
        """The hull of its rims (`rim_samples` points each, and the two where the side
        is edge-on), kept in `fields`."""
        if fields is None:
            return self._outline(view)
        key = ("silhouette", self.shape_key, self.rim_samples, view.projection_key)
        outline, = fields.field(key, lambda: (self._outline(view),))
        return outline

    def _outline(self, view: View) -> pg.Polygon:
        m1, m2 = _perpendicular_frame(self.axis)
        w = np.array([-self.axis[2], self.axis[1]])  # ⟂ the projected axis, in (y, z)
        tangent = math.atan2(float(w @ m2[1:]), float(w @ m1[1:]))
        phi = np.concatenate([np.linspace(0.0, 2 * np.pi, self.rim_samples, endpoint=False),
                              [tangent, tangent + np.pi]])
        ring = self.radius_mm * (np.cos(phi)[:, None] * m1 + np.sin(phi)[:, None] * m2)
        pts = np.vstack([self.base + ring, self.base + self.height_mm * self.axis + ring])
        return pg.hull(view.to_px(pts[:, 1], pts[:, 2]))

    @cached_property
    def _texture_frame(self) -> tuple[list[float], list[float]]:
        """The reference (azimuth 0) and axis × reference (90°), as floats: once, not at
        each of a surface's blocks of rays (np.cross's own cost is 16 µs)."""
        return ([float(q) for q in self.reference],
                [float(q) for q in np.cross(self.axis, self.reference)])

    def _hits(self, wy: Vec, wz: Vec, wx: float
              ) -> tuple[Vec, npt.NDArray[np.bool_], Vec, Vec, Vec]:
        """(t, on the cap, cos toward −X, s1 = r·azimuth, s2 = axial height) of the first
        hit along +X of the rays from (base x + wx, base y + wy, base z + wz): it lies at
        x = base x + wx + t; clamped to the rim where a ray misses.

        Works in the arrays' own precision (float32 for images: 10 nm over 100 mm).
        """
        a = [float(q) for q in self.axis]
        r = self.radius_mm
        wa = wx * a[0] + wy * a[1] + wz * a[2]
        sx, sy, sz = wx - wa * a[0], wy - wa * a[1], wz - wa * a[2]
        qx, qy, qz = 1.0 - a[0] * a[0], -a[0] * a[1], -a[0] * a[2]
        qa = qx * qx + qy * qy + qz * qz
        qb = 2.0 * (qx * sx + qy * sy + qz * sz)
        qc = sx * sx + sy * sy + sz * sz - r * r
        t_side = (-qb - np.sqrt(np.maximum(qb * qb - 4.0 * qa * qc, 0.0))) / (2.0 * qa)
        if abs(a[0]) > _FACING_EPS:
            # entering through the bottom cap (axis leaning away) or the top (leaning toward)
            t_cap = (self.height_mm - wa) / a[0] if a[0] < 0 else (0.0 - wa) / a[0]
        else:
            t_cap = np.full_like(t_side, -math.inf)
        cap = t_cap > t_side
        t = np.where(cap, t_cap, t_side)
        px, py, pz = wx + t, wy, wz
        axial = px * a[0] + py * a[1] + pz * a[2]
        rx, ry, rz = px - axial * a[0], py - axial * a[1], pz - axial * a[2]
        facing = np.where(cap, abs(a[0]), -rx / r)
        ref, side = self._texture_frame
        phi = np.arctan2(rx * side[0] + ry * side[1] + rz * side[2],
                         rx * ref[0] + ry * ref[1] + rz * ref[2])
        return t, cap, facing, r * phi, axial

    def first_hit(self, view: View, point_px: Vec) -> float | None:
        y, z = view.plane_affine() @ np.array([point_px[0], point_px[1], 1.0])
        c = self.base
        wx = view.focus_mm[0] - float(c[0])
        t, _, _, _, axial = self._hits(np.array([y - c[1]]), np.array([z - c[2]]), wx)
        if not (-1e-9 <= axial[0] <= self.height_mm + 1e-9):
            return None
        return float(view.focus_mm[0] + t[0])

    def line_span(self, points: npt.NDArray[np.floating[Any]], direction: Vec,
                  origin: Vec | None = None) -> tuple[npt.NDArray[np.floating[Any]],
                                                      npt.NDArray[np.floating[Any]]]:
        """(s_in, s_out): where the lines origin + p + s·direction enter and leave the
        solid, caps included (s_in > s_out where a line misses it); `points` (n, 3) in mm
        from `origin` (default 0), in their own precision."""
        a = self.axis
        shift = (np.zeros(3) if origin is None else origin) - self.base
        w = points + shift.astype(points.dtype)
        wa, da = w @ a.astype(points.dtype), float(direction @ a)
        w_perp = w - wa[:, np.newaxis] * a.astype(points.dtype)
        d_perp = (direction - da * a).astype(points.dtype)
        qa = float(d_perp @ d_perp)
        qb = 2.0 * (w_perp @ d_perp)
        qc = np.einsum("ij,ij->i", w_perp, w_perp) - points.dtype.type(self.radius_mm ** 2)
        if qa < _FACING_EPS:  # along the axis: inside the tube or not at all
            s_in = np.where(qc <= 0.0, -np.inf, np.inf).astype(points.dtype)
            s_out = np.full(len(points), np.inf, dtype=points.dtype)
        else:
            disc = qb * qb - 4.0 * qa * qc
            root = np.sqrt(np.maximum(disc, 0.0))
            s_in = np.where(disc >= 0.0, (-qb - root) / (2.0 * qa), np.inf)
            s_out = (-qb + root) / (2.0 * qa)
        if self.cavity_radius_mm > 0.0:  # the line leaves the wall where it meets the hollow
            qc_in = qc + points.dtype.type(self.radius_mm ** 2 - self.cavity_radius_mm ** 2)
            if qa < _FACING_EPS:
                s_in = np.where(qc_in < 0.0, np.inf, s_in)
            else:
                disc_in = qb * qb - 4.0 * qa * qc_in
                meets = (-qb - np.sqrt(np.maximum(disc_in, 0.0))) / (2.0 * qa)
                s_out = np.where((disc_in > 0.0) & (meets >= s_in), np.minimum(s_out, meets),
                                 s_out)
        if abs(da) > _FACING_EPS:
            lo, hi = (0.0 - wa) / da, (self.height_mm - wa) / da
            s_in = np.maximum(s_in, np.minimum(lo, hi))
            s_out = np.minimum(s_out, np.maximum(lo, hi))
        else:
            s_in = np.where((wa < 0.0) | (wa > self.height_mm), math.inf, s_in)
        return s_in, s_out

    def surface_part(self, points: Vec) -> tuple[Vec, npt.NDArray[np.intp], Vec]:
        """(signed distance mm, part: 0 side, 1 top cap, 2 bottom, 3 the hollow's wall, its
        outward normal) of the part of the surface nearest each point (n, 3), negative
        inside."""
        a = self.axis
        w = points - self.base
        wa = w @ a
        radial = w - wa[:, np.newaxis] * a
        rho = np.sqrt(np.einsum("ij,ij->i", radial, radial))
        signed = np.column_stack([rho - self.radius_mm, wa - self.height_mm, -wa,
                                  self.cavity_radius_mm - rho])
        part = np.argmax(signed, axis=1)
        out = radial / np.maximum(rho, 1e-300)[:, np.newaxis]
        normal = np.where((part == 0)[:, np.newaxis], out,
                          np.where((part == 1)[:, np.newaxis], a,
                                   np.where((part == 2)[:, np.newaxis], -a, -out)))
        return signed[np.arange(len(points)), part], part, normal

    @property
    def shape_key(self) -> Hashable:
        """What its shape follows from."""
        return ("cylinder", self.base.tobytes(), self.axis.tobytes(), self.radius_mm,
                self.height_mm, self.cavity_radius_mm)

    def patches(self, view: View, blur: Blur, lighting: Lighting, visible: pg.Polygon,
                fields: FieldCache | None = None, cutouts: tuple[pg.Polygon, ...] = ()
                ) -> list[Patch]:
        """The side, cut into strips along the projected axis by the depth of its front,
        and the cap that faces the camera (if the axis tilts), cut by its plane's depth.

        Every pixel is weighted by its own surface's depth (the exact first hit), so a
        tilted pin is sharp at a different x at each height; the strips' bounds allow for
        the rim's depth changing along the visible length. The surface's shade and depth
        are traced once over the visible box and kept in `fields` (a cache of this view's
        only when None): a focus scan only moves their defocus.

        With `cutouts` (a drilled tube's mouths, convex, on the patches as
        `Patch.cutouts`), the coverage of the visible surface less them, times (L − B), is
        kept over the box too (`Patch.unweighted`, what every level weights): cutting
        rims of 1000 vertices and more out of each level's coverage at each capture was a
        tenth of a focus scan's CPU on measure_holes' blade, and the levels' weights then
        add up to 1 on every pixel along their strips' edges too (a level's strip cut
        there a pixel's share a hat's small weight wants: up to 5e-4 short before).
        """
        if pg.is_empty(visible):
            return []
        fields = FieldCache() if fields is None else fields
        plane = view.plane_affine()
        focus_x = view.focus_mm[0]
        a, r = self.axis, self.radius_mm
        a_yz = float(np.hypot(a[1], a[2]))
        along_dir = a[1:] / a_yz  # the projected axis, unit, in (y, z)
        w = np.array([-along_dir[1], along_dir[0]])
        # signed distance across (rho) and along (hd) the projected axis from the base, mm,
        # both = grad · (u, v, 1)
        grad = w @ plane - np.array([0.0, 0.0, w @ self.base[1:]])
        along = along_dir @ plane - np.array([0.0, 0.0, along_dir @ self.base[1:]])
        # defocus of the axis (the rim, where the side is edge-on) where it projects on a pixel
        near_grad = (a[0] / a_yz) * along + np.array([0.0, 0.0, self.base[0] - focus_x])
        near_at = visible @ near_grad[:2] + near_grad[2]
        slack = 2.0 * r * a[0] ** 2  # the front's axial height differs from its pixel's
        near_lo, near_hi = float(near_at.min()) - slack, float(near_at.max()) + slack
        rho = visible @ grad[:2] + grad[2]
        rho_lo = 0.0 if rho.min() <= 0.0 <= rho.max() else float(np.abs(rho).min())
        rho_hi = float(np.abs(rho).max())
        levels = blur.levels(near_lo - math.sqrt(max(r * r - min(rho_lo, r) ** 2, 0.0)),
                             near_hi - math.sqrt(max(r * r - min(rho_hi, r) ** 2, 0.0)))
        box = bounding_roi(visible)  # every patch's ROI lies inside
        wx = focus_x - float(self.base[0])
        m = self.material
        key = (self.shape_key, self.reference.tobytes(), m.albedo, m.texture_rms,
               id(m.texture_tile), lighting, plane.tobytes(), box)  # the tile: the world's

        def surface(roi: Roi) -> tuple[Image, Image, Image]:
            """(shade, x of the surface from the base's mm, on the cap), kept over the
            visible box, cut to the ROI."""
            if not (box.u0 <= roi.u0 and box.v0 <= roi.v0 and roi.u1 <= box.u1
                    and roi.v1 <= box.v1):
                return self._surface(plane, lighting, roi)
            shade_, x_, cap_ = fields.field(key, lambda: self._surface(plane, lighting, box))
            cut = (slice(roi.v0 - box.v0, roi.v1 - box.v0),
                   slice(roi.u0 - box.u0, roi.u1 - box.u0))
            return shade_[cut], x_[cut], cap_[cut]

        def rho_of(defocus: float, near: float) -> float:
            """|rho| where the front, its rim at `near`, has a defocus."""
            if defocus <= near - r:
                return 0.0
            return math.sqrt(r * r - (near - defocus) ** 2) if defocus < near else math.inf

        def support(lo: float, hi: float) -> list[pg.Polygon]:
            a_, b_ = rho_of(lo, near_hi), rho_of(hi, near_lo)
            if a_ == 0.0:
                return [_strip(visible, grad, -b_, b_)]
            return [_strip(visible, grad, a_, b_), _strip(visible, grad, -b_, -a_)]

        def shade(roi: Roi) -> Image:
            return surface(roi)[0].copy()

        def depth(roi: Roi) -> Image:
            return surface(roi)[1]  # x of the surface from the base's

        def bare() -> tuple[Image]:
            """(L − B) · the coverage of the visible surface less the cut-outs, over the
            box (alone in a tuple, a field's form)."""
            cov = coverage(visible, box)
            for cut in cutouts:  # each over its own box, not the tube's (5 million pixels)
                inner = pg.intersect(cut, visible)
                if not pg.is_empty(inner):
                    own = bounding_roi(inner)
                    at = Roi(max(own.u0, box.u0), max(own.v0, box.v0), min(own.u1, box.u1),
                             min(own.v1, box.v1))
                    cov[at.v0 - box.v0:at.v1 - box.v0, at.u0 - box.u0:at.u1 - box.u0] -= \
                        coverage(inner, at)
            np.maximum(cov, np.float32(0.0), out=cov)
            out = surface(box)[0] - np.float32(lighting.backlight)
            out *= cov
            return (out,)

        def kept_bare(roi: Roi) -> Image:
            """`bare` over an ROI inside the box (every patch's is), read-only."""
            held, = fields.field((*key, "unweighted", visible.tobytes(),
                                  tuple(c.tobytes() for c in cutouts)), bare)
            return held[roi.v0 - box.v0:roi.v1 - box.v0, roi.u0 - box.u0:roi.u1 - box.u0]

        unweighted = kept_bare if cutouts else None
        cap_band = self._cap_band(visible, along, view.pixel_mm)
        if cap_band is None:
            return blended_patches(visible, levels, focus_x, shade, traced(depth, wx),
                                   support, unweighted=unweighted)
        band, cap_grad = cap_band
        # the cap's plane: x = cap_grad · (u, v, 1) + focus x
        cap_grad = cap_grad @ np.vstack([plane, [0.0, 0.0, 1.0]]) - np.array(
            [0.0, 0.0, focus_x])
        cap_defocus = band @ cap_grad[:2] + cap_grad[2]
        cap_levels = blur.levels(float(cap_defocus.min()), float(cap_defocus.max()))

        def on_side(roi: Roi) -> Image:
            return 1.0 - surface(roi)[2]

        def on_cap(roi: Roi) -> Image:
            return surface(roi)[2].copy()

        return (blended_patches(visible, levels, focus_x, shade,
                                traced(depth, wx, on_side), support, on_side,
                                unweighted=unweighted)
                + blended_patches(band, cap_levels, focus_x, shade,
                                  traced(depth, wx, on_cap),
                                  lambda lo, hi: [_strip(band, cap_grad, lo, hi)], on_cap,
                                  unweighted=unweighted))

    def _cap_band(self, sil: pg.Polygon, along: Vec, pixel_mm: float
                  ) -> tuple[pg.Polygon, Vec] | None:
        """The band of the silhouette where the cap facing the camera shows, and the cap's
        x as a function of the plane's (y, z, 1); None when no cap shows (axis ⟂ X).

        The cap, a disc of radius r tipped |a_x| from edge-on, spans ±r·|a_x| along the
        projected axis about its centre; one pixel more on each side keeps every pixel
        whose centre lies on the cap whole inside the band.
        """
        a, r = self.axis, self.radius_mm
        if abs(a[0]) <= _FACING_EPS:
            return None
        centre = self.base + (self.height_mm if a[0] < 0 else 0.0) * a
        mid = float(np.hypot(a[1], a[2])) * (self.height_mm if a[0] < 0 else 0.0)
        half = r * abs(float(a[0])) + pixel_mm
        band = _strip(sil, along, mid - half, mid + half)
        if pg.is_empty(band):
            return None
        # on the cap a · (p − centre) = 0: x = (a · centre − a_y·y − a_z·z) / a_x
        x_of_yz = np.array([-a[1], -a[2], float(a @ centre)]) / a[0]
        return band, x_of_yz

    def _surface(self, plane: Vec, lighting: Lighting, roi: Roi) -> tuple[Image, Image, Image]:
        """(shade, x of the first hit from the base's mm, 1 where the ray meets the cap) at
        the ROI's pixel centres: rays along +X from the base's x, so that nothing of it
        follows the focal point's x. Every pixel on its own, so traced in blocks of rows
        (`BLOCK_PX`)."""
        out = (np.empty(roi.shape, dtype=np.float32), np.empty(roi.shape, dtype=np.float32),
               np.empty(roi.shape, dtype=np.float32))
        step = max(1, BLOCK_PX // max(roi.shape[1], 1))
        for v0 in range(roi.v0, roi.v1, step):
            block = Roi(roi.u0, v0, roi.u1, min(v0 + step, roi.v1))
            rows = slice(v0 - roi.v0, block.v1 - roi.v0)
            for whole, part in zip(out, self._surface_block(plane, lighting, block),
                                   strict=True):
                whole[rows] = part
        return out

    def _surface_block(self, plane: Vec, lighting: Lighting, roi: Roi
                       ) -> tuple[Image, Image, Image]:
        """`_surface` over one ROI at once."""
        u, v = _roi_grid(roi)
        c = self.base
        # offsets from the base, formed in float64 along each axis, then float32 images
        wy = ((plane[0, 0] * u + (plane[0, 2] - c[1])).astype(np.float32)
              + (plane[0, 1] * v).astype(np.float32))
        wz = ((plane[1, 0] * u + (plane[1, 2] - c[2])).astype(np.float32)
              + (plane[1, 1] * v).astype(np.float32))
        t, cap, facing, s1, s2 = self._hits(wy, wz, 0.0)
        base = lighting.radiance(self.material.albedo, facing)

        def sample(tile: Image) -> Image:
            return np.asarray(cv2.remap(tile, _wrapped(s1), _wrapped(s2), cv2.INTER_LINEAR,
                                        borderMode=cv2.BORDER_WRAP))

        return (_textured(base, self.material, roi, sample),
                np.broadcast_to(t, roi.shape).astype(np.float32),
                np.broadcast_to(cap, roi.shape).astype(np.float32))
