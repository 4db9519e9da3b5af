"""Render what the camera sees: the first surface along each pixel's ray, blurred by depth.

Image formation, per patch of visible surface (a convex polygon of one blur):
    I = B + Σ_patches G_σ(patch) * [ coverage · (L_patch − B) ]
with B the backlight, L the patch's shaded radiance, coverage the exact area fraction of
each pixel (coverage.py) and G_σ the lens's Gaussian blur at the patch's own distance from
the focal plane (optics.py). Writing each patch as (L − B) means a surface hides the
backlight with its own blur, so a silhouette's 50 % level stays on the geometric edge.
Occlusion: where two bodies' silhouettes overlap, the nearer one (tested by a ray at a point
of the overlap; bodies are convex and disjoint, so one test holds for the whole overlap) is
cut out of the farther one's patches. Only the part of each patch that can reach the sensor
through its blur is rasterised.

A patch's layer, coverage · (L − B), does not change as the focal point moves along the line
of sight when the patch says so (`Patch.key`: a face within one blur step of square to the
camera): a `LayerCache` keeps such layers, so a focus scan rasterises and shades a face once
and only blurs it at each capture.

A window of the sensor is rendered alone, but its bodies are asked for their patches in
the whole sensor's view and the patches moved onto the window (`_sensor_view`), so that
what the bodies keep (`FieldCache`) serves every window of a pose. A sparse layer (a
bore's blur level: a crescent along its rim) is blurred in boxes round its light.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from collections.abc import Callable, Hashable
from dataclasses import replace

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.drivers.virtual import polygons as pg
from rotcal.drivers.virtual.bodies import Body, FieldCache, Lighting, Patch, Shader, within_reach
from rotcal.drivers.virtual.coverage import Roi, bounding_roi, coverage
from rotcal.drivers.virtual.optics import Blur, View, blur_radius_px, gaussian_kernel

_MIN_OVERLAP_PX2 = 1e-6  # overlaps smaller than this hide nothing a pixel could show
_COARSE_SIGMA_PX = 4.0  # blurs wider than 2× this run on a coarser grid
_CACHED_LAYERS = 4  # a face seen square, and the few others beside it
_NARROW_PX = 16  # a layer this narrow is spread across by a matrix product (`_spread`)


class LayerCache:
    """The layers of a camera's last few patches that keep from capture to capture.

    A layer is asked for over an ROI that changes with the blur's reach (the patch is
    clipped at it), but its pixels do not: coverage is exact per pixel and the clip lies
    beyond every pixel the blur reads, and a plane face's texture reads the same in every
    ROI (texture.sample_plane). So a held layer is cut to any ROI inside it. The first time
    a patch is asked, the ROI asked is rasterised; the next time beyond it, the whole
    patch within reach of the widest blur, so that every later ROI lies inside.
    """

    def __init__(self) -> None:
        self._held: OrderedDict[Hashable, tuple[Roi, npt.NDArray[np.float32]]] = OrderedDict()
        self.fields = FieldCache()  # the bodies' traced surfaces (curved faces, bores)

    def layer(self, key: Hashable, roi: Roi, whole: Roi,
              make: Callable[[Roi], npt.NDArray[np.float32]]) -> npt.NDArray[np.float32]:
        """The layer over `roi` (read-only), made by `make` over an ROI when not held."""
        held = self._held.get(key)
        if held is None or not _holds(held[0], roi):
            block = roi if held is None else _union_roi([roi, whole])
            values = make(block)
            values.flags.writeable = False
            held = self._held[key] = (block, values)
            while len(self._held) > _CACHED_LAYERS:
                self._held.popitem(last=False)
        self._held.move_to_end(key)
        at, values = held
        return _cut(values, at, roi)  # inside what is held: a view, never padded


def _holds(outer: Roi, inner: Roi) -> bool:
    return (outer.u0 <= inner.u0 and outer.v0 <= inner.v0 and inner.u1 <= outer.u1
            and inner.v1 <= outer.v1)


def _occluders(bodies: list[Body], sils: list[pg.Polygon], seen: list[pg.Polygon], view: View
               ) -> list[list[pg.Polygon]]:
    """For each body, the silhouettes of the bodies in front of it.

    Only overlaps the sensor can see count: they are sought between the silhouettes' parts
    within reach of the image (`seen`: every patch lies there), far smaller polygons than
    a whole pin or the table seen from the side.
    """
    front: list[list[pg.Polygon]] = [[] for _ in bodies]
    for i in range(len(bodies)):
        for j in range(i + 1, len(bodies)):
            if pg.is_empty(seen[i]) or pg.is_empty(seen[j]):
                continue
            overlap = pg.intersect(seen[i], seen[j])
            if abs(pg.signed_area(overlap)) < _MIN_OVERLAP_PX2:
                continue
            point = pg.centroid(overlap)
            xi, xj = bodies[i].first_hit(view, point), bodies[j].first_hit(view, point)
            if xi is None or xj is None:
                continue
            if xi <= xj:
                front[j].append(sils[i])
            else:
                front[i].append(sils[j])
    return front


def render(bodies: list[Body], view: View, blur: Blur, lighting: Lighting,
           layers: LayerCache | None = None) -> npt.NDArray[np.float32]:
    """Radiance image (rows, columns), as fractions of full well, noise-free; `layers`
    keeps the layers that keep from one render of the same camera to the next."""
    h, w = view.height_px, view.width_px
    image: npt.NDArray[np.float32] | None = None  # made by the first patch's blur, if it can
    fields = None if layers is None else layers.fields
    sensor = _sensor_view(view)
    sils = [b.silhouette(sensor, fields) for b in bodies]
    seen = [within_reach(s, sensor, blur) for s in sils]
    front = [[_moved_polygon(p, view.window) for p in hiding]
             for hiding in _occluders(bodies, sils, seen, sensor)]
    for body, sil, visible, hiding in zip(bodies, sils, seen, front, strict=True):
        if pg.is_empty(sil):
            continue
        apertures: dict[Hashable, _Aperture] = {}
        for whole_patch in body.patches(sensor, blur, lighting, visible, fields):
            patch = _on_window(whole_patch, view.window)
            sigma_px = blur.sigma_mm(patch.depth_mm - view.focus_mm[0]) / view.pixel_mm
            reach = blur_radius_px(sigma_px) + 1.0
            poly = pg.clip_rect(patch.polygon, -reach, -reach, w - 1 + reach, h - 1 + reach)
            if pg.is_empty(poly):
                continue
            pieces = [p for p in pg.subtract_all(poly, hiding) if not pg.is_empty(p)]
            if hiding and patch.aperture is not None:  # their coverage counts: the
                # opening bounds a patch seen through it (its polygon may be a box)
                pieces = [q for q in (pg.intersect(p, patch.aperture[0]) for p in pieces)
                          if not pg.is_empty(q)]
            if not pieces:
                continue
            roi = _union_roi([bounding_roi(p) for p in pieces])
            if layers is None or patch.key is None:
                layer = _layer(patch, pieces, roi, lighting.backlight, bool(hiding))
            else:
                layer = _kept_layer(layers, patch, hiding, roi, lighting.backlight)
            clip = None if patch.aperture is None else _aperture(apertures, patch.aperture,
                                                                  view, blur, fields)
            image = _add_blurred(image, (h, w), lighting.backlight, layer, roi, sigma_px,
                                 clip)
    return np.full((h, w), lighting.backlight, dtype=np.float32) if image is None else image


def _sensor_view(view: View) -> View:
    """The view of the whole sensor that `view` is a window of (`view` itself when it is
    the whole sensor's): the bodies' patches are made in it, so that what a body keeps
    (bodies.FieldCache: a blade's traced surface, its bores) serves every window of a
    pose alike, and a window's pixels are the whole frame's, computed alike."""
    rows, columns = view.sensor_px or (view.height_px, view.width_px)
    if view.window == (0, 0) and (view.height_px, view.width_px) == (rows, columns):
        return view
    return replace(view, width_px=columns, height_px=rows, window=(0, 0),
                   sensor_px=(rows, columns))


def _moved_polygon(poly: pg.Polygon, window: tuple[int, int]) -> pg.Polygon:
    """A polygon in the sensor's pixels in those of a window whose first pixel is the
    sensor's `window` (u0, v0)."""
    return poly if window == (0, 0) else poly - np.array(window, dtype=np.float64)


def _on_window(patch: Patch, window: tuple[int, int]) -> Patch:
    """A patch of the sensor's view (`_sensor_view`) in a window's pixels: its polygons
    moved by the window's first pixel (u0, v0), its shaders asked over the sensor's ROI."""
    if window == (0, 0):
        return patch
    du, dv = window

    def moved(shader: Shader) -> Shader:
        return lambda roi: shader(Roi(roi.u0 + du, roi.v0 + dv, roi.u1 + du, roi.v1 + dv))

    return Patch(_moved_polygon(patch.polygon, window), patch.depth_mm, moved(patch.shade),
                 None if patch.weight is None else moved(patch.weight),
                 tuple(_moved_polygon(c, window) for c in patch.cutouts), patch.key,
                 None if patch.unweighted is None else moved(patch.unweighted),
                 None if patch.aperture is None else (
                     _moved_polygon(patch.aperture[0], window), patch.aperture[1]))


_Aperture = tuple[Roi, npt.NDArray[np.float32]]


def _aperture(made: dict[Hashable, _Aperture], aperture: tuple[pg.Polygon, float],
              view: View, blur: Blur, fields: FieldCache | None = None) -> _Aperture:
    """The share of each pixel's return cone that passes an opening (`Patch.aperture`):
    its coverage blurred by its own defocus, over its box widened by that blur's reach
    (zero beyond) within the image (a window shows a part of a mouth: a strip through a
    Ø1.2 mm one, half its box); made once per opening in `made`, its coverage kept in
    `fields` (a focus scan changes only its blur)."""
    poly, x_mm = aperture
    key = (poly.tobytes(), x_mm)
    if key not in made:
        sigma_px = blur.sigma_mm(x_mm - view.focus_mm[0]) / view.pixel_mm
        r = blur_radius_px(sigma_px) + 1
        box = bounding_roi(poly)
        roi = Roi(max(box.u0 - r, 0), max(box.v0 - r, 0), min(box.u1 + r, view.width_px),
                  min(box.v1 + r, view.height_px))
        if roi.u1 <= roi.u0 or roi.v1 <= roi.v0:
            made[key] = (Roi(0, 0, 0, 0), np.zeros((0, 0), dtype=np.float32))  # none
        else:  # the coverage within the blur's reach of the ROI: all that reaches it
            reach = Roi(roi.u0 - r, roi.v0 - r, roi.u1 + r, roi.v1 + r)
            made[key] = (roi, _blurred(_opening(poly, reach, view, blur, fields),
                                       sigma_px)[r:-r, r:-r])
    return made[key]


def _opening(poly: pg.Polygon, reach: Roi, view: View, blur: Blur,
             fields: FieldCache | None) -> npt.NDArray[np.float32]:
    """An opening's coverage over `reach`, cut from its coverage over its box within the
    widest blur's reach of the image, kept in `fields` (None: made over `reach`)."""
    if fields is None:
        return coverage(poly, reach)
    r = blur_radius_px(blur.max_sigma_mm / view.pixel_mm) + 1
    box = bounding_roi(poly)
    over = Roi(max(box.u0, -r), max(box.v0, -r), min(box.u1, view.width_px + r),
               min(box.v1, view.height_px + r))
    held, = fields.field(("opening", poly.tobytes(), over), lambda: (coverage(poly, over),))
    return _cut(held, over, reach)


def _share_over(clip: _Aperture, window: Roi) -> npt.NDArray[np.float32]:
    """An opening's share over `window`: zero where its ROI does not reach."""
    roi, share = clip
    if roi.u1 <= window.u0 or window.u1 <= roi.u0 or roi.v1 <= window.v0 or window.v1 <= roi.v0:
        return np.zeros(window.shape, dtype=np.float32)
    return _cut(share, roi, window)


def _kept_layer(layers: LayerCache, patch: Patch, hiding: list[pg.Polygon], roi: Roi,
                backlight: float) -> npt.NDArray[np.float32]:
    """The patch's layer over the ROI, from `layers` or made for it from the patch's
    whole polygon (within reach of the widest blur) less what hides it, cut to the ROI made:
    inside the blur's input window the same pixels as from the polygon clipped at this
    blur's reach (`render`), which differs only beyond it."""
    whole = [p for p in pg.subtract_all(patch.polygon, hiding) if not pg.is_empty(p)]
    key = (patch.key, patch.polygon.tobytes(), tuple(h.tobytes() for h in hiding),
           tuple(c.tobytes() for c in patch.cutouts), backlight)

    def make(at: Roi) -> npt.NDArray[np.float32]:
        inside = [q for q in (pg.clip_rect(p, at.u0 - 0.5, at.v0 - 0.5, at.u1 - 0.5,
                                           at.v1 - 0.5) for p in whole) if not pg.is_empty(q)]
        if not inside:
            return np.zeros(at.shape, dtype=np.float32)
        return _layer(patch, inside, at, backlight, bool(hiding))

    return layers.layer(key, roi, _union_roi([bounding_roi(p) for p in whole]), make)


def _layer(patch: Patch, pieces: list[pg.Polygon], roi: Roi, backlight: float, hidden: bool
           ) -> npt.NDArray[np.float32]:
    """coverage · weight · (L − B) of the patch's pieces over the ROI; the patch's own
    coverage · (L − B) when it has one and nothing hides it (the pieces are its polygon,
    clipped beyond every pixel a blur reads)."""
    if patch.unweighted is not None and not hidden:
        bare = patch.unweighted(roi)  # read-only: the weight, a fresh array, takes it
        if patch.weight is None:
            return bare
        weighted = patch.weight(roi)
        weighted *= bare
        return weighted
    cov = coverage(pieces[0], roi)
    for p in pieces[1:]:
        cov += coverage(p, roi)
    if patch.cutouts:
        _cut_out(cov, pieces, patch.cutouts, roi)
    layer = patch.shade(roi)  # a fresh array: worked on in place
    layer -= np.float32(backlight)
    layer *= cov
    if patch.weight is not None:
        layer *= patch.weight(roi)
    return layer


def _cut_out(cov: npt.NDArray[np.float32], pieces: list[pg.Polygon],
             cutouts: tuple[pg.Polygon, ...], roi: Roi) -> None:
    """Take the cut-outs (a hole's mouth: no surface there) off the pieces' coverage.

    Pieces and cut-outs are convex, so each overlap is an exact convex polygon and the
    coverage left is exactly the area of piece − cut-out in each pixel.
    """
    for cut in cutouts:
        for p in pieces:
            inner = pg.intersect(cut, p)
            if not pg.is_empty(inner):
                cov -= coverage(inner, roi)
    np.maximum(cov, np.float32(0.0), out=cov)


def _union_roi(rois: list[Roi]) -> Roi:
    return Roi(min(r.u0 for r in rois), min(r.v0 for r in rois),
               max(r.u1 for r in rois), max(r.v1 for r in rois))


def _blurred(src: npt.NDArray[np.float32], sigma_px: float, offset: float = 0.0
             ) -> npt.NDArray[np.float32]:
    """`src` blurred by a Gaussian of `sigma_px`, zeros beyond its border, same size, plus
    `offset` (added by the filter as it writes, not in a pass of its own).

    Wide blurs (far from focus) are done on a coarser grid: average f×f blocks, blur by the
    remaining width, interpolate back. This keeps the flux, and the extra spread of the
    block average (f²/12) and of the linear interpolation (f²/6) is taken off the blur.
    """
    f = int(sigma_px // _COARSE_SIGMA_PX)
    if f < 2:
        kernel = gaussian_kernel(sigma_px)
        return np.asarray(cv2.sepFilter2D(src, cv2.CV_32F, kernel, kernel, delta=offset,
                                          borderType=cv2.BORDER_CONSTANT))
    h, w = src.shape
    hc, wc = -(-h // f), -(-w // f)
    grid = cv2.copyMakeBorder(src, 0, hc * f - h, 0, wc * f - w, cv2.BORDER_CONSTANT,
                              value=0.0)
    coarse = cv2.resize(grid, (wc, hc), interpolation=cv2.INTER_AREA)
    kernel = gaussian_kernel(math.sqrt(sigma_px ** 2 - f * f / 4.0) / f)
    coarse = cv2.sepFilter2D(coarse, cv2.CV_32F, kernel, kernel, delta=offset,
                             borderType=cv2.BORDER_CONSTANT)  # interpolation keeps it
    fine = cv2.resize(coarse, (wc * f, hc * f), interpolation=cv2.INTER_LINEAR)
    return np.asarray(fine[:h, :w])


def _add_blurred(image: npt.NDArray[np.float32] | None, shape: tuple[int, int],
                 backlight: float, layer: npt.NDArray[np.float32], roi: Roi, sigma_px: float,
                 clip: _Aperture | None = None) -> npt.NDArray[np.float32] | None:
    """The image (`shape`; None: the backlight, not yet made) with `layer` (laid on `roi`)
    blurred and added where it falls on it, times `clip` (an opening's share, zero beyond
    its ROI) if given.

    Only the image pixels the blur can reach are computed (the output window: the ROI
    widened by the blur radius r, within the image). A layer whose blur reaches the whole
    image, when it is the first, makes the image, the backlight added by the filter.
    """
    r = blur_radius_px(sigma_px)
    h, w = shape
    window = Roi(max(0, roi.u0 - r), max(0, roi.v0 - r), min(w, roi.u1 + r), min(h, roi.v1 + r))
    if window.u1 <= window.u0 or window.v1 <= window.v0:
        return image
    whole = image is None and window == Roi(0, 0, w, h) and clip is None
    if min(layer.shape) <= _NARROW_PX:
        blurred = _spread(layer, roi, window, sigma_px)
        if whole:
            blurred += np.float32(backlight)
    else:
        boxes = None if whole or sigma_px >= 2 * _COARSE_SIGMA_PX else _sparse_boxes(layer, r)
        if boxes is not None:
            if image is None:
                image = np.full(shape, backlight, dtype=np.float32)
            _add_boxes(image, layer, roi, boxes, sigma_px, clip)
            return image
        # the layer cut (or padded with zeros) to the output window widened by r
        src = _cut(layer, roi, Roi(window.u0 - r, window.v0 - r, window.u1 + r,
                                   window.v1 + r))
        blurred = _blurred(src, sigma_px, backlight if whole else 0.0)[r:-r, r:-r]
    if clip is not None:
        blurred = blurred * _share_over(clip, window)
    if whole:
        return blurred  # a view of the filter's output, not a copy
    if image is None:
        image = np.full(shape, backlight, dtype=np.float32)
    image[window.v0:window.v1, window.u0:window.u1] += blurred
    return image


_CELL_PX = 16  # a sparse layer's light is found in cells of this many pixels square
_DENSE = 0.5  # a layer with light in more than this share of its cells is blurred whole
_BOX_OVERHEAD = 200_000  # a box's own cost (a filter's call), as pixels × taps
_MAX_BOXES = 64


def _sparse_boxes(src: npt.NDArray[np.float32], r: int
                  ) -> list[tuple[int, int, int, int]] | None:
    """Boxes (v0, v1, u0, u1 of `src`, each its cells' span) that hold all of a sparse
    layer's light and cost less to blur one by one (each widened by the blur's radius r)
    than the whole, or None when the layer is dense or one box is as cheap.

    A bore's blur levels are thin crescents along its rim (the wall seen at each depth)
    across a box the mouth's size: at full resolution a Ø1.2 mm bore's 17 levels hold
    10 000 of its box's 800 000 pixels. The light is found in cells of `_CELL_PX`, and the
    occupied cells' box is halved along its longer side while the halves, each shrunk to
    its own occupied cells, cost less (pixels × taps, and `_BOX_OVERHEAD` a box)."""
    h, w = src.shape
    if h * w < 4 * _CELL_PX ** 2 or np.count_nonzero(src[::_CELL_PX, ::_CELL_PX]) > (
            _DENSE * math.ceil(h / _CELL_PX) * math.ceil(w / _CELL_PX)):
        return None  # small, or light in most of a sample of its pixels: dense
    cells = _lit_cells(src)
    if cells.mean() > _DENSE:
        return None
    taps = 2 * r + 1

    def shrunk(v0: int, v1: int, u0: int, u1: int) -> tuple[int, int, int, int] | None:
        block = cells[v0:v1, u0:u1]
        across, down = np.flatnonzero(block.any(axis=0)), np.flatnonzero(block.any(axis=1))
        if across.size == 0:
            return None
        return v0 + int(down[0]), v0 + int(down[-1]) + 1, u0 + int(across[0]), \
            u0 + int(across[-1]) + 1

    def cost(box: tuple[int, int, int, int]) -> float:
        v0, v1, u0, u1 = box
        return ((v1 - v0) * _CELL_PX + 2 * r) * ((u1 - u0) * _CELL_PX + 2 * r) * taps \
            + _BOX_OVERHEAD

    first = shrunk(0, cells.shape[0], 0, cells.shape[1])
    if first is None:
        return []
    todo: list[tuple[int, int, int, int]] = [first]
    done: list[tuple[int, int, int, int]] = []
    while todo:
        box = todo.pop()
        v0, v1, u0, u1 = box
        if len(done) + len(todo) + 2 > _MAX_BOXES or max(v1 - v0, u1 - u0) < 2:
            done.append(box)
            continue
        if v1 - v0 >= u1 - u0:
            m = (v0 + v1) // 2
            halves = [shrunk(v0, m, u0, u1), shrunk(m, v1, u0, u1)]
        else:
            m = (u0 + u1) // 2
            halves = [shrunk(v0, v1, u0, m), shrunk(v0, v1, m, u1)]
        kept = [b for b in halves if b is not None]
        if sum(cost(b) for b in kept) < cost(box):
            todo += kept
        else:
            done.append(box)
    if done == [(0, cells.shape[0], 0, cells.shape[1])]:
        return None  # the whole layer
    return [(v0 * _CELL_PX, min(v1 * _CELL_PX, h), u0 * _CELL_PX, min(u1 * _CELL_PX, w))
            for v0, v1, u0, u1 in done]


def _lit_cells(src: npt.NDArray[np.float32]) -> npt.NDArray[np.bool_]:
    """Which cells of `_CELL_PX` square (the last row and column of cells short) hold
    light: |value| > 0 anywhere in them."""
    c = _CELL_PX
    lit = src != 0.0
    h, w = lit.shape
    whole_h, whole_w = h // c, w // c
    rows = np.empty((-(-h // c), w), dtype=np.bool_)
    rows[:whole_h] = lit[:whole_h * c].reshape(whole_h, c, w).any(axis=1)
    if whole_h < rows.shape[0]:
        rows[whole_h] = lit[whole_h * c:].any(axis=0)
    cells = np.empty((rows.shape[0], -(-w // c)), dtype=np.bool_)
    cells[:, :whole_w] = rows[:, :whole_w * c].reshape(-1, whole_w, c).any(axis=2)
    if whole_w < cells.shape[1]:
        cells[:, whole_w] = rows[:, whole_w * c:].any(axis=1)
    return cells


def _add_boxes(image: npt.NDArray[np.float32], layer: npt.NDArray[np.float32], roi: Roi,
               boxes: list[tuple[int, int, int, int]], sigma_px: float,
               clip: _Aperture | None) -> None:
    """Add to the image a sparse layer (laid on `roi`) blurred below the coarse grid's
    widths, times `clip` if given, when all its light lies in the boxes (v0, v1, u0, u1
    of the layer: `_sparse_boxes`): each box blurred alone, zeros beyond it, and added
    where its blur falls on the image (the same sums as the whole layer's, in another
    order); nothing is done over the rest of the layer's window."""
    kernel = gaussian_kernel(sigma_px)
    r = (len(kernel) - 1) // 2
    h, w = image.shape
    for v0, v1, u0, u1 in boxes:
        part = cv2.copyMakeBorder(layer[v0:v1, u0:u1], r, r, r, r, cv2.BORDER_CONSTANT,
                                  value=0.0)
        spread = cv2.sepFilter2D(part, cv2.CV_32F, kernel, kernel,
                                 borderType=cv2.BORDER_CONSTANT)
        at = Roi(roi.u0 + u0 - r, roi.v0 + v0 - r, roi.u0 + u1 + r, roi.v0 + v1 + r)
        to = Roi(max(at.u0, 0), max(at.v0, 0), min(at.u1, w), min(at.v1, h))
        if to.u1 <= to.u0 or to.v1 <= to.v0:
            continue
        piece = spread[to.v0 - at.v0:to.v1 - at.v0, to.u0 - at.u0:to.u1 - at.u0]
        if clip is not None:
            piece = piece * _share_over(clip, to)
        image[to.v0:to.v1, to.u0:to.u1] += piece


def _cut(layer: npt.NDArray[np.float32], roi: Roi, to: Roi) -> npt.NDArray[np.float32]:
    """The layer (laid on `roi`) over the ROI `to`: cut where it reaches beyond, padded
    with zeros where it falls short (cv2 takes the cut as a view)."""
    src = layer[max(0, to.v0 - roi.v0):layer.shape[0] - max(0, roi.v1 - to.v1),
                max(0, to.u0 - roi.u0):layer.shape[1] - max(0, roi.u1 - to.u1)]
    pads = (max(0, roi.v0 - to.v0), max(0, to.v1 - roi.v1),
            max(0, roi.u0 - to.u0), max(0, to.u1 - roi.u1))
    if any(pads):
        src = np.asarray(cv2.copyMakeBorder(src, *pads, cv2.BORDER_CONSTANT, value=0.0),
                         dtype=np.float32)
    return src


def _spread(layer: npt.NDArray[np.float32], roi: Roi, window: Roi, sigma_px: float
            ) -> npt.NDArray[np.float32]:
    """A layer at most `_NARROW_PX` across (a face seen edge-on: a strip a few pixels
    wide and the image long) blurred over the output window: along its length by the
    filter, across by a product with the kernel's matrix, the same truncated Gaussian at
    any width (no coarser grid), rather than padded to the window's width and filtered.
    """
    kernel = gaussian_kernel(sigma_px)
    r = (len(kernel) - 1) // 2
    one = np.ones(1, dtype=np.float32)

    def across(out0: int, out1: int, in0: int, n: int) -> npt.NDArray[np.float32]:
        """(output, input) pixels: the kernel's weight of each input on each output."""
        d = np.arange(out0, out1)[:, None] - np.arange(in0, in0 + n)[None, :]
        weights: npt.NDArray[np.float32] = np.where(np.abs(d) <= r,
                                                    kernel[np.clip(d + r, 0, 2 * r)], 0.0)
        return weights.astype(np.float32)

    rows, cols = layer.shape
    if cols <= rows:  # a column strip: blurred down, then spread along the rows
        src = _cut(layer, roi, Roi(roi.u0, window.v0 - r, roi.u1, window.v1 + r))
        down = cv2.sepFilter2D(src, cv2.CV_32F, one, kernel, borderType=cv2.BORDER_CONSTANT)
        spread = np.asarray(down[r:-r], dtype=np.float32) @ across(
            window.u0, window.u1, roi.u0, cols).T
    else:  # a row strip: blurred along, then spread down the columns
        src = _cut(layer, roi, Roi(window.u0 - r, roi.v0, window.u1 + r, roi.v1))
        along = cv2.sepFilter2D(src, cv2.CV_32F, kernel, one, borderType=cv2.BORDER_CONSTANT)
        spread = across(window.v0, window.v1, roi.v0, rows) @ np.asarray(along[:, r:-r],
                                                                          dtype=np.float32)
    out: npt.NDArray[np.float32] = spread.astype(np.float32, copy=False)
    return out
