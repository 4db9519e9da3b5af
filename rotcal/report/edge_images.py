"""Edge figures: each saved capture an edge was measured on, whole and zoomed on the edge,
with the fitted line and the points used drawn over the pixels.

The record keeps the edge's line (offset, angle) but not its points, so the edge is measured
again on the saved image; if that disagrees with the record (the program measured inside a
region), the recorded line is drawn alone and the figure says so.
"""

from __future__ import annotations

import base64
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from rotcal.report.figures import where
from rotcal.report.markup import as_float, definition_list, esc, num
from rotcal.report.run_data import EdgeShot, RunData, as_dict, frame_bit_depth
from rotcal.vision import EdgeMeasurement, Region, VisionError, measure_edge, read_grey
from rotcal.vision.images import integer_full_scale, stated_bits

OVERVIEW_WIDTH_PX = 360  # the whole image, shrunk to this width
ZOOM_PX = 40  # side of the zoomed crop, in image pixels
ZOOM_SHOWN_PX = 360  # its shown size
AGREE_PX = 0.05  # a re-measurement this close to the recorded offset is the same edge
BAND_PX = 40.0  # the re-measurement looks this far either side of the recorded line


@dataclass(frozen=True)
class EdgeLine:
    """A line in the conventions' form, for an image of `width` × `height` px whose offsets
    are measured from `centre` (u, v): the sensor's centre in the image's pixels, the image
    centre unless the image is a window (`sensor_centre`)."""

    orientation: str
    offset_px: float
    angle_deg: float
    width: int
    height: int
    centre: tuple[float, float]

    def at(self, along: float) -> float:
        """The line's u at row `along` (vertical edge) or its v at column `along`."""
        uc, vc = self.centre
        slope = math.tan(math.radians(self.angle_deg))
        if self.orientation == "vertical":
            return uc + self.offset_px + slope * (along - vc)
        return vc + self.offset_px + slope * (along - uc)

    def centre_point(self) -> tuple[float, float]:
        """Where the line crosses the centre row (vertical) or column (horizontal), (u, v)."""
        uc, vc = self.centre
        if self.orientation == "vertical":
            return self.at(vc), vc
        return uc, self.at(uc)

    def segment(self, u0: float, v0: float, u1: float, v1: float) -> tuple[float, ...]:
        """End points (ua, va, ub, vb) of the line across the box [u0, u1] × [v0, v1]."""
        if self.orientation == "vertical":
            return self.at(v0), v0, self.at(v1), v1
        return u0, self.at(u0), u1, self.at(u1)


def sensor_centre(capture: dict[str, Any] | None, width: int, height: int
                  ) -> tuple[float, float]:
    """The sensor's centre in the pixels of a saved image of `width` × `height` px: the
    image centre, unless its capture event records a window of a larger sensor."""
    window = as_dict((capture or {}).get("window"))
    sensor, u0, v0 = window.get("sensor"), as_float(window.get("u0")), as_float(window.get("v0"))
    if (isinstance(sensor, list) and len(sensor) == 2 and u0 is not None and v0 is not None
            and all(as_float(n) is not None for n in sensor)):
        columns, rows = (float(n) for n in sensor)
        return ((columns - 1) / 2.0 - u0, (rows - 1) / 2.0 - v0)
    return ((width - 1) / 2.0, (height - 1) / 2.0)


def _centre_words(capture: dict[str, Any] | None, width: int, height: int) -> str:
    """What the blue cross marks: where the edge's offset is measured from."""
    if sensor_centre(capture, width, height) == ((width - 1) / 2.0, (height - 1) / 2.0):
        return "the image centre"
    return "the sensor's centre, the offset's origin (the image is a window of the sensor)"


def png_data_uri(pixels: npt.NDArray[np.uint8]) -> str:
    """Exact pixels, for the zoom on an edge."""
    ok, encoded = cv2.imencode(".png", pixels, [cv2.IMWRITE_PNG_COMPRESSION, 6])
    if not ok:
        raise VisionError("cannot encode an image as PNG")
    return "data:image/png;base64," + base64.b64encode(encoded.tobytes()).decode("ascii")


def jpeg_data_uri(pixels: npt.NDArray[np.uint8]) -> str:
    """A shrunk preview of a whole capture: JPEG is a third the size of PNG for a textured
    surface, and no measurement is read off a preview."""
    ok, encoded = cv2.imencode(".jpg", pixels, [cv2.IMWRITE_JPEG_QUALITY, 88])
    if not ok:
        raise VisionError("cannot encode an image as JPEG")
    return "data:image/jpeg;base64," + base64.b64encode(encoded.tobytes()).decode("ascii")


def to_8bit(image: npt.NDArray[Any], full_scale: float) -> npt.NDArray[np.uint8]:
    """Grey levels mapped linearly from 0…full scale to 0…255 (no stretch: what the camera
    saw)."""
    scaled = np.asarray(image, dtype=np.float32) * (255.0 / full_scale)
    return np.asarray(np.clip(np.rint(scaled), 0, 255), dtype=np.uint8)


def _line_svg(line: EdgeLine, box: tuple[float, float, float, float], css: str) -> str:
    ua, va, ub, vb = line.segment(*box)
    return (f"<line x1=\"{ua:.3f}\" y1=\"{va:.3f}\" x2=\"{ub:.3f}\" y2=\"{vb:.3f}\" "
            f"class=\"{css}\" vector-effect=\"non-scaling-stroke\"/>")


def _overlaid(uri: str, view: tuple[float, float, float, float], shown_w: int, shown_h: int,
              svg_body: str, alt: str, css: str) -> str:
    """An <img> with an SVG drawn over it in image-pixel coordinates; `view` is (x, y, w, h)
    of the image in those coordinates (pixel centres on integers, so edges at ±0.5)."""
    x, y, w, h = view
    return (f"<div class=\"overlay {css}\" style=\"width:{shown_w}px;height:{shown_h}px\">"
            f"<img src=\"{uri}\" width=\"{shown_w}\" height=\"{shown_h}\" alt=\"{esc(alt)}\">"
            f"<svg viewBox=\"{x:.2f} {y:.2f} {w:.2f} {h:.2f}\" preserveAspectRatio=\"none\" "
            f"width=\"{shown_w}\" height=\"{shown_h}\">{svg_body}</svg></div>")


def _band(recorded: EdgeLine) -> Region:
    """The pixels within BAND_PX of the recorded line, across the whole image."""
    ends = recorded.segment(0.0, 0.0, recorded.width - 1.0, recorded.height - 1.0)
    if recorded.orientation == "vertical":
        lo, hi, size = min(ends[0], ends[2]), max(ends[0], ends[2]), recorded.width
    else:
        lo, hi, size = min(ends[1], ends[3]), max(ends[1], ends[3]), recorded.height
    a = max(0, math.floor(lo - BAND_PX))
    b = min(size, math.ceil(hi + BAND_PX) + 1)
    if recorded.orientation == "vertical":
        return Region(a, 0, b, recorded.height)
    return Region(0, a, recorded.width, b)


def _remeasure(image: npt.NDArray[Any], event: dict[str, Any], recorded: EdgeLine,
               full_scale: float) -> tuple[EdgeMeasurement | None, str]:
    """The edge measured again in a band about the recorded line (the record keeps neither
    the points nor the region the program used), accepted only if it is the same line."""
    polarity = event.get("polarity") if event.get("polarity") in ("rising", "falling") else None
    try:
        found = measure_edge(image, recorded.orientation,  # type: ignore[arg-type]
                             region=_band(recorded), polarity=polarity,
                             full_scale_level=full_scale, centre=recorded.centre)
    except VisionError as exc:
        return None, ("measuring the saved image again about the recorded line found no "
                      f"edge ({esc(exc)}); the recorded line is drawn, without points")
    if abs(found.offset_px - recorded.offset_px) > AGREE_PX:
        return None, ("measuring the saved image again about the recorded line gives "
                      f"{num(found.offset_px, 'px')}, not the recorded offset; the recorded "
                      "line is drawn, without points")
    return found, (f"measured again within {BAND_PX:.0f} px of the recorded line: offset "
                   f"{num(found.offset_px, 'px')}, {found.points_used} points, drawn green")


class Images:
    """The run's saved captures, each decoded once however many edges were measured on it
    (decoding a full-size 16-bit PNG, ~0.1 s, is most of a report's time), or not at all
    when the run that saved them hands their pixels over (`frames`, by name)."""

    def __init__(self, run: RunData,
                 frames: Mapping[str, npt.NDArray[Any]] | None = None) -> None:
        self.run = run
        self.decoded: dict[str, npt.NDArray[Any] | VisionError] = dict(frames or {})
        self.previews: dict[tuple[str, int], tuple[str, int, int]] = {}
        self.frame_bits = run.frame_bit_depths()

    def bit_depth(self, name: str, capture: dict[str, Any] | None = None) -> int | None:
        """The significant bits of the saved image `name`: the frame's, as its capture event
        records them (`capture`, or the event that saved it), else what the PNG states
        (sBIT), else the camera's in the machine description (an older record); None when
        nothing says, and its pixel type decides."""
        recorded = frame_bit_depth(capture)
        if recorded is None:
            recorded = self.frame_bits.get(name)
        if recorded is None:
            try:
                recorded = stated_bits(self.run.run_dir / name)
            except VisionError:
                recorded = None
        return recorded if recorded is not None else self.run.camera_bit_depth

    def full_scale(self, name: str, capture: dict[str, Any] | None = None) -> float:
        """The grey level of a saturated pixel in `name` (`bit_depth`, else its pixel type's
        top); raises VisionError when the image is missing or unreadable."""
        bits = self.bit_depth(name, capture)
        return 2.0**bits - 1 if bits is not None else integer_full_scale(self.get(name))

    def _read(self, name: str) -> npt.NDArray[Any] | VisionError:
        try:
            return read_grey(self.run.run_dir / name)
        except VisionError as exc:
            return exc

    def preview(self, name: str, width_px: int) -> tuple[str, int, int]:
        """A data URI of the whole image shrunk to `width_px`, its shown width and height;
        made once per image and width."""
        key = (name, width_px)
        if key not in self.previews:
            image = self.get(name)
            height, width = image.shape[:2]
            shown_h = max(1, round(height * width_px / width))
            small = cv2.resize(image, (width_px, shown_h), interpolation=cv2.INTER_AREA)
            self.previews[key] = (jpeg_data_uri(to_8bit(small, self.full_scale(name))),
                                  width_px, shown_h)
        return self.previews[key]

    def get(self, name: str) -> npt.NDArray[Any]:
        """The image; raises VisionError when it is missing or unreadable."""
        found = self.decoded.get(name)
        if found is None:
            found = self._read(name)
            self.decoded[name] = found
        if isinstance(found, VisionError):
            raise found
        return found


def edge_figure(run: RunData, shot: EdgeShot, index: int, images: Images) -> str:
    """One edge: whole image, zoom on the edge at the centre row/column, the numbers."""
    e = shot.event
    facts = _facts(shot)
    caption_head = f"<b>Edge {index}</b>, {where(e)}. "
    offset, angle = as_float(e.get("offset_px")), as_float(e.get("angle_deg"))
    orientation = str(e.get("orientation", "vertical"))
    if shot.image is None:
        note = "Measured on a focus or seek frame that was not saved, so there is no picture."
        return (f"<figure class=\"edge\"><div class=\"pair\"><div class=\"noimage\">no saved "
                f"image</div>{facts}</div><figcaption>{caption_head}{note}</figcaption></figure>")
    try:
        image = images.get(shot.image)
    except VisionError as exc:
        return (f"<figure class=\"edge\"><div class=\"pair\"><div class=\"noimage\">image "
                f"missing</div>{facts}</div><figcaption>{caption_head}{esc(exc)}</figcaption>"
                "</figure>")
    height, width = image.shape[:2]
    full_scale = images.full_scale(shot.image, shot.capture)
    if offset is None or angle is None or orientation not in ("vertical", "horizontal"):
        recorded = None
        found, note = None, "the record holds no line for this edge"
    else:
        recorded = EdgeLine(orientation, offset, angle, width, height,
                            sensor_centre(shot.capture, width, height))
        found, note = _remeasure(image, e, recorded, full_scale)
    preview, shown_w, shown_h = images.preview(shot.image, OVERVIEW_WIDTH_PX)
    whole_box = (-0.5, -0.5, width - 0.5, height - 0.5)
    body = ""
    u_c, v_c = (width - 1) / 2.0, (height - 1) / 2.0
    if recorded is not None:
        u_c, v_c = recorded.centre_point()
        body += _line_svg(recorded, whole_box, "fit")
    half = ZOOM_PX / 2
    zu0 = min(max(round(u_c - half), 0), max(width - ZOOM_PX, 0))
    zv0 = min(max(round(v_c - half), 0), max(height - ZOOM_PX, 0))
    zw, zh = min(ZOOM_PX, width), min(ZOOM_PX, height)
    body += (f"<rect x=\"{zu0 - 0.5}\" y=\"{zv0 - 0.5}\" width=\"{zw}\" height=\"{zh}\" "
             "class=\"zoombox\" vector-effect=\"non-scaling-stroke\"/>")
    cu, cv = sensor_centre(shot.capture, width, height)  # where offsets are measured from
    cross = (f"<path d=\"M{cu - 12:.1f} {cv:.1f}h24M{cu:.1f} {cv - 12:.1f}v24\" "
             "class=\"centre\" vector-effect=\"non-scaling-stroke\"/>")
    overview = _overlaid(preview, (whole_box[0], whole_box[1], width, height),
                         shown_w, shown_h, body + cross, f"{shot.image}, whole", "whole")

    crop = to_8bit(image[zv0:zv0 + zh, zu0:zu0 + zw], full_scale)
    zoom_box = (zu0 - 0.5, zv0 - 0.5, zu0 + zw - 0.5, zv0 + zh - 0.5)
    zbody = ""
    if found is not None:
        for u, v in found.points:
            if zoom_box[0] <= u <= zoom_box[2] and zoom_box[1] <= v <= zoom_box[3]:
                zbody += f"<circle cx=\"{u:.3f}\" cy=\"{v:.3f}\" r=\"0.28\" class=\"pt\"/>"
    if recorded is not None:
        zbody += _line_svg(recorded, zoom_box, "fit")
    zoom_h = max(1, round(ZOOM_SHOWN_PX * zh / zw))
    zoom = _overlaid(png_data_uri(np.ascontiguousarray(crop)),
                     (zoom_box[0], zoom_box[1], zw, zh), ZOOM_SHOWN_PX, zoom_h, zbody,
                     f"{shot.image}, {zw} × {zh} px around the edge", "zoom pixelated")
    zoom_place = (f"zoom: columns {zu0}–{zu0 + zw - 1}, rows {zv0}–{zv0 + zh - 1} of "
             f"{width} × {height} px; grey levels linear, 0 to {full_scale:.0f}"
             f"{_bits_words(images.bit_depth(shot.image, shot.capture))}")
    return (f"<figure class=\"edge\"><div class=\"pair\">{overview}{zoom}{facts}</div>"
            f"<figcaption>{caption_head}Left: the whole image (a JPEG preview); right: the "
            "yellow box enlarged, its pixels exact. "
            f"Red: the fitted line; blue cross: {_centre_words(shot.capture, width, height)}. "
            f"{note[0].upper()}{note[1:]}. "
            f"<span class=\"muted\">{esc(shot.image)}; {esc(zoom_place)}.</span></figcaption>"
            "</figure>")


def _bits_words(bits: int | None) -> str:
    return f" ({bits}-bit)" if bits is not None else " (the pixel type's full scale)"


def _facts(shot: EdgeShot) -> str:
    """The recorded measurement and where the camera stood, as a definition list."""
    e = shot.event
    items = [("edge", f"{esc(e.get('orientation', '?'))}, {esc(e.get('polarity', '?'))}"),
             ("offset", num(e.get("offset_px"), "px")), ("angle", num(e.get("angle_deg"), "deg"))]
    contrast = as_float(e.get("contrast"))
    if contrast is not None:
        items.append(("contrast", f"{num(100 * contrast, '%')} of full scale"))
    items.append(("residual", f"{num(e.get('residual_px'), 'px')} RMS"))
    items.append(("points", f"{esc(e.get('points_used', '?'))} used of "
                            f"{esc(e.get('points_found', '?'))} found"))
    capture = shot.capture or {}
    for axis, reading in as_dict(capture.get("readings_mm")).items():
        items.append((f"camera {axis}", num(reading, "mm")))
    if as_float(capture.get("table_deg")) is not None:
        items.append(("table", num(capture.get("table_deg"), "deg")))
    return definition_list(items)


def edge_figures(run: RunData, images: Images) -> list[str]:
    return [edge_figure(run, shot, i, images)
            for i, shot in enumerate(run.edge_shots(), start=1)]


def saved_images(run: RunData) -> list[str]:
    """Every PNG in the run's images/ folder, as a name relative to the run directory."""
    folder = run.run_dir / "images"
    return sorted(f"images/{p.name}" for p in folder.glob("*.png")) if folder.is_dir() else []



THUMB_WIDTH_PX = 240
MAX_THUMBS = 48


def other_images(run: RunData, images: Images) -> str:
    """Thumbnails of the saved captures no edge figure shows, with where each was taken."""
    shown = {shot.image for shot in run.edge_shots()}
    captures = {e["image"]: e for e in run.events("capture") if isinstance(e.get("image"), str)}
    rest = [f for f in saved_images(run) if f not in shown]
    figures = []
    for name in rest[:MAX_THUMBS]:
        try:
            uri, shown_w, shown_h = images.preview(name, THUMB_WIDTH_PX)
        except VisionError:
            continue
        capture = captures.get(name, {})
        readings = ", ".join(f"{esc(k)} {num(v, 'mm')}"
                             for k, v in as_dict(capture.get("readings_mm")).items())
        if as_float(capture.get("table_deg")) is not None:
            readings += f", table {num(capture.get('table_deg'), 'deg')}"
        line = f"{where(capture)}; " if "line" in capture else ""
        figures.append(f"<figure><img src=\"{uri}\" width=\"{shown_w}\" "
                       f"height=\"{shown_h}\" alt=\"{esc(name)}\"><figcaption><code>{esc(name)}"
                       f"</code><br>{line}{readings}</figcaption></figure>")
    if not figures:
        return ""
    more = (f"<p class=\"muted\">{len(rest) - MAX_THUMBS} more not shown.</p>"
            if len(rest) > MAX_THUMBS else "")
    return (f"<h3>Other saved captures</h3><div class=\"figures thumbs\">{''.join(figures)}"
            f"</div>{more}")
