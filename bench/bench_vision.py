"""Vision: sub-pixel edges, autofocus with the paper's optics, and time per full frame.

Ours beside a baseline in each section:
- edges: `measure_edge` against pixel-level Canny points + `cv2.fitLine` (Huber), over
  drawn cases (offset, angle within ±3°, blur σ 0.7–3 px, polarity, orientation, 8/16-bit),
  clean and with dust on 5 % of the lines;
- autofocus: `autofocus` (≤ 15 captures) against a full scan at a fixed 10 µm step plus
  argmax, with the paper's optics (k = 1.15 µm/px, depth of field 0.44 mm) in the synthetic
  focus model of rotcal/vision/synthetic.py, Gaussian and pillbox (geometric) defocus;
- speed: focus measure and edge fit per 2048 × 1536 frame on one core.
Every case is drawn from a fixed seed, so a run repeats exactly.
"""

from __future__ import annotations

import math
import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
import numpy.typing as npt

from bench.common import Row, Section
from rotcal.vision import autofocus, laplacian_measure, measure_edge, tenengrad_measure
from rotcal.vision.synthetic import (
    FocusScene,
    Noise,
    SyntheticFocusStage,
    add_dust,
    machined_texture,
    quantise,
    step_fraction,
)
from rotcal.vision.types import NoEdgeError, Orientation, VisionError

EDGE_CASES = 240
EDGE_STRIP = (1536, 128)  # a full sensor height of lines, 128 px across the edge
FOCUS_TRIALS = 50
FOCUS_RANGE_MM = (-1.0, 1.0)
FOCUS_ROI = (256, 256)  # the focus region, px
SCAN_STEP_MM = 0.010
SCAN_TRIALS = 12
FRAME = (1536, 2048)
TIMING_REPEATS = 30


@dataclass(frozen=True)
class EdgeCase:
    offset_px: float
    angle_deg: float
    blur_px: float
    rising: bool
    orientation: Orientation
    dtype: type


def _draw_cases(rng: np.random.Generator) -> list[EdgeCase]:
    orientations: tuple[Orientation, Orientation] = ("vertical", "horizontal")
    return [
        EdgeCase(
            offset_px=float(rng.uniform(-30.0, 30.0)),
            angle_deg=float(rng.uniform(-3.0, 3.0)),
            blur_px=float(rng.uniform(0.7, 3.0)),
            rising=bool(rng.integers(2)),
            orientation=orientations[int(rng.integers(2))],
            dtype=(np.uint8, np.uint16)[int(rng.integers(2))],
        )
        for _ in range(EDGE_CASES)
    ]


def _edge_image(case: EdgeCase, dust: bool, rng: np.random.Generator) -> npt.NDArray[Any]:
    """The case as a strip of EDGE_STRIP (lines × across), transposed for a horizontal edge."""
    lines, across = EDGE_STRIP
    frac = step_fraction(EDGE_STRIP, case.offset_px, case.angle_deg, case.blur_px)
    level = 0.2 + 0.5 * (frac if case.rising else 1.0 - frac)
    if dust:
        slope = math.tan(math.radians(case.angle_deg))
        along = np.arange(lines, dtype=np.float64)
        line_u = (across - 1) / 2 + case.offset_px + slope * (along - (lines - 1) / 2)
        level = add_dust(level, line_u, 0.05, rng)
    if case.orientation == "horizontal":
        level = level.T.copy()
    return quantise(level, Noise(), case.dtype, rng)


def canny_fitline(image: npt.NDArray[Any], orientation: Orientation) -> tuple[float, float]:
    """Baseline: Canny edge pixels (integer positions) and a Huber `cv2.fitLine` through them;
    offset (px) and angle (deg) per the conventions."""
    grey8 = image if image.dtype == np.uint8 else (image // 257).astype(np.uint8)
    edges = cv2.Canny(grey8, 40, 100)
    v, u = np.nonzero(edges)
    if u.size < 2:
        raise VisionError("Canny found no edge")
    across, along = (u, v) if orientation == "vertical" else (v, u)
    points = np.column_stack([along, across]).astype(np.float32)
    d_along, d_across, p_along, p_across = cv2.fitLine(points, cv2.DIST_HUBER, 0, 0.01, 0.01)
    height, width = image.shape
    c_along, c_across = ((height - 1) / 2, (width - 1) / 2) if orientation == "vertical" else (
        (width - 1) / 2, (height - 1) / 2)
    slope = float(d_across[0] / d_along[0])
    offset = float(p_across[0]) + slope * (c_along - float(p_along[0])) - c_across
    return offset, math.degrees(math.atan(slope))


def _stats(errors: list[float]) -> tuple[float, float, float]:
    e = np.asarray(errors)
    return float(e.mean()), float(np.sqrt(np.mean(e**2))), float(np.max(np.abs(e)))


def _edge_errors(dust: bool) -> tuple[list[float], list[float], list[float], list[float], int]:
    rng = np.random.default_rng(2024 + dust)
    ours_off, ours_ang, base_off, base_ang = [], [], [], []
    failures = 0
    for case in _draw_cases(rng):
        image = _edge_image(case, dust, rng)
        edge = measure_edge(image, case.orientation)
        ours_off.append(edge.offset_px - case.offset_px)
        ours_ang.append(edge.angle_deg - case.angle_deg)
        try:
            offset, angle = canny_fitline(image, case.orientation)
        except VisionError:
            failures += 1
            continue
        base_off.append(offset - case.offset_px)
        base_ang.append(angle - case.angle_deg)
    return ours_off, ours_ang, base_off, base_ang, failures


def edge_section() -> Section:
    section = Section("Vision: sub-pixel straight edges")
    for dust in (False, True):
        ours_off, ours_ang, base_off, base_ang, failures = _edge_errors(dust)
        label = "dust on 5 % of lines" if dust else "clean"
        o_bias, o_rms, o_max = _stats(ours_off)
        b_bias, b_rms, b_max = _stats(base_off)
        if not dust:
            section.rows.append(Row(f"offset bias ({label})", o_bias, "px", b_bias,
                                    "|bias| < 0.01 px", abs(o_bias) < 0.01))
        target, met = ("RMS < 0.05 px", o_rms < 0.05) if dust else ("RMS < 0.02 px",
                                                                     o_rms < 0.02)
        section.rows.append(Row(f"offset RMS error ({label})", o_rms, "px", b_rms, target, met))
        section.rows.append(Row(f"offset max |error| ({label})", o_max, "px", b_max))
        section.rows.append(Row(f"angle RMS error ({label})", _stats(ours_ang)[1], "deg",
                                _stats(base_ang)[1]))
        if failures:
            section.notes.append(f"baseline found no edge in {failures} {label} cases")
    section.notes += [
        f"{EDGE_CASES} drawn cases per row set: offset ±30 px, angle ±3°, blur σ 0.7–3 px, "
        "both polarities, vertical and horizontal, 8- and 16-bit; levels 0.2 and 0.7 of full "
        "scale, shot noise (10 000 e⁻ full well) and read noise 0.2 % of full scale.",
        f"Images are strips of {EDGE_STRIP[0]} lines × {EDGE_STRIP[1]} px across the edge "
        "(a full sensor height of lines; a full frame measures the same lines), each "
        "exactly pixel-integrated (rotcal/vision/synthetic.py).",
        "Dust: dark Gaussian specks (0.6 px high, 1–3 px wide, up to 30 % of full scale) "
        "within ±6 px of the edge, centred on 5 % of the lines.",
        "Baseline: cv2.Canny(40, 100) on 8 bits, then cv2.fitLine(DIST_HUBER) through the "
        "edge pixels.",
    ]
    return section


def _autofocus_errors(psf: str, measure: str) -> tuple[list[float], list[int]]:
    rng = np.random.default_rng(7)
    lower, upper = FOCUS_RANGE_MM
    errors, captures = [], []
    for trial in range(FOCUS_TRIALS):
        focus = float(rng.uniform(lower + 0.4, upper - 0.4))
        scene = FocusScene(focus, shape=FOCUS_ROI, seed=trial, psf=psf)
        stage = SyntheticFocusStage(scene, lower, upper, rng=np.random.default_rng(1000 + trial))
        result = autofocus(stage, lower, upper, measure=measure)
        errors.append((result.best_position_mm - focus) * 1000.0)
        captures.append(result.captures)
    return errors, captures


def _scan_errors(psf: str) -> tuple[list[float], int]:
    rng = np.random.default_rng(8)
    lower, upper = FOCUS_RANGE_MM
    positions = np.arange(lower, upper + 1e-9, SCAN_STEP_MM)
    errors = []
    for trial in range(SCAN_TRIALS):
        focus = float(rng.uniform(lower + 0.4, upper - 0.4))
        scene = FocusScene(focus, shape=FOCUS_ROI, seed=trial, psf=psf)
        noise_rng = np.random.default_rng(2000 + trial)
        measures = [laplacian_measure(scene.image_at(float(x), noise_rng)) for x in positions]
        errors.append((float(positions[int(np.argmax(measures))]) - focus) * 1000.0)
    return errors, int(positions.size)


def focus_section() -> Section:
    section = Section("Vision: autofocus with the paper's optics (k = 1.15 µm/px, DOF 0.44 mm)")
    for psf in ("gaussian", "pillbox"):
        errors, captures = _autofocus_errors(psf, "laplacian")
        scan, scan_captures = _scan_errors(psf)
        e, s = np.asarray(errors), np.asarray(scan)
        section.rows += [
            Row(f"mean error, {psf} defocus", float(e.mean()), "µm", float(s.mean()),
                "|bias| < 1 µm", abs(float(e.mean())) < 1.0),
            Row(f"error SD (1σ), {psf} defocus", float(e.std(ddof=1)), "µm",
                float(s.std(ddof=1)), "< 1 µm", float(e.std(ddof=1)) < 1.0),
            Row(f"max |error|, {psf} defocus", float(np.max(np.abs(e))), "µm",
                float(np.max(np.abs(s)))),
            Row(f"captures per autofocus, {psf} defocus", float(max(captures)), "captures",
                float(scan_captures), "≤ 15", max(captures) <= 15),
        ]
    errors, _ = _autofocus_errors("gaussian", "tenengrad")
    t = np.asarray(errors)
    section.rows.append(Row("error SD (1σ), Tenengrad measure, gaussian defocus",
                            float(t.std(ddof=1)), "µm", None, "",
                            None, f"mean {t.mean():.3f} µm"))
    section.notes += [
        f"{FOCUS_TRIALS} autofocus runs per row (best focus drawn uniformly in "
        f"[{FOCUS_RANGE_MM[0] + 0.4}, {FOCUS_RANGE_MM[1] - 0.4}] mm, search range "
        f"{FOCUS_RANGE_MM[0]}..{FOCUS_RANGE_MM[1]} mm, a new texture and noise each); the "
        "SD is over positions and noise together, so it holds the model's bias at each "
        "sampling as well as the noise.",
        f"Baseline: a full scan at a {SCAN_STEP_MM * 1000:.0f} µm step with argmax of the same "
        f"measure, {SCAN_TRIALS} runs.",
        f"Scene: a {FOCUS_ROI[0]} × {FOCUS_ROI[1]} px focus region of a machined-face "
        "texture (4 % of full scale rms) at 45 % of full scale, 8-bit, shot noise (10 000 e⁻) "
        "and read noise 0.2 %; in-focus blur σ0 = 1.5 px, √2·σ0 at ±DOF/2.",
        "Gaussian defocus matches the family the peak model (F1) is derived from; the "
        "pillbox (geometric disc) does not, and shows the model's error on another shape.",
    ]
    return section


def _timed_ms(fn: Callable[[], object]) -> tuple[float, float]:
    """Median and best of TIMING_REPEATS calls, ms."""
    fn()
    times = []
    for _ in range(TIMING_REPEATS):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return float(np.median(times)) * 1000.0, float(np.min(times)) * 1000.0


def _timed_row(metric: str, fn: Callable[[], object], baseline: Callable[[], object] | None = None,
               limit_ms: float | None = None) -> Row:
    median, best = _timed_ms(fn)
    base = _timed_ms(baseline)[0] if baseline is not None else None
    target = f"< {limit_ms:g} ms" if limit_ms is not None else ""
    met = median < limit_ms if limit_ms is not None else None
    return Row(metric, median, "ms", base, target, met, f"best of {TIMING_REPEATS}: {best:.2f} ms")


def speed_section() -> Section:
    cv2.setNumThreads(1)
    rng = np.random.default_rng(9)
    scene = FocusScene(0.0, shape=FRAME)
    frame8 = scene.image_at(0.05, rng)
    frame16 = frame8.astype(np.uint16) * 257
    frac = step_fraction(FRAME, 12.3, 1.0, 1.5)
    edge8 = quantise(0.2 + 0.5 * frac, Noise(), np.uint8, rng)
    texture8 = quantise(0.45 + 0.03 * machined_texture(FRAME, rng), Noise(), np.uint8, rng)

    def no_edge() -> None:
        try:
            measure_edge(texture8, "vertical")
        except NoEdgeError:
            return
        raise AssertionError("an edge was reported on a face without one")

    def bare_laplacian() -> float:
        _, std = cv2.meanStdDev(cv2.Laplacian(frame8, cv2.CV_64F))
        return float(std[0, 0] ** 2)

    load_before = os.getloadavg()[0]
    section = Section("Vision: time per 2048 × 1536 frame, one core")
    section.rows += [
        _timed_row("focus measure (Laplacian of Gaussian), 8-bit",
                   lambda: laplacian_measure(frame8), bare_laplacian, 10.0),
        _timed_row("focus measure (Laplacian of Gaussian), 16-bit",
                   lambda: laplacian_measure(frame16)),
        _timed_row("focus measure (Tenengrad), 8-bit", lambda: tenengrad_measure(frame8)),
        _timed_row("edge fit, 8-bit", lambda: measure_edge(edge8, "vertical"),
                   lambda: canny_fitline(edge8, "vertical"), 20.0),
        _timed_row("no edge in view (textured face), 8-bit", no_edge),
    ]
    section.notes += [
        f"Median of {TIMING_REPEATS} calls (the best in each row's note), "
        "cv2.setNumThreads(1), whole frame (no region); 1-minute load average of the machine "
        f"{load_before:.1f} before, {os.getloadavg()[0]:.1f} after (2 cores; other work "
        "running in parallel slows every figure here).",
        "Baselines: bare cv2.Laplacian variance (no smoothing) for the focus measure; "
        "Canny + fitLine for the edge.",
    ]
    return section


def run() -> list[Section]:
    return [edge_section(), focus_section(), speed_section()]
