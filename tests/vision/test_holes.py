"""Holes' rims on supersampled, blurred, noisy 12-bit synthetic holes: round and inclined,
dark bores and backlit holes, burrs and dust, and the errors when there is no hole."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

import rotcal.vision.holes as holes
from rotcal.vision import Hole, NoHoleError, Region, VisionError, find_hole
from rotcal.vision.synthetic import (
    Burr,
    Noise,
    Speck,
    hole_coverage,
    hole_image,
    machined_texture,
    quantise,
)

TWELVE_BIT = 4095.0


def _angle_error(found_deg: float, true_deg: float) -> float:
    """The difference of two axis directions (deg), folded into [−90, 90)."""
    return (found_deg - true_deg + 90.0) % 180.0 - 90.0


def _drawn_round_hole(rng: np.random.Generator) -> tuple[np.ndarray, tuple[float, float], float]:
    """A round hole as the benchmark draws them: Ø 20–100 px, blur σ 0.7–3 px (at most what
    the bore's width allows), either polarity, off the image's centre by up to 3 px."""
    diameter = float(rng.uniform(20.0, 100.0))
    blur = float(rng.uniform(0.7, min(3.0, (diameter - 9.0) / 6.0)))
    size = int(diameter * 1.3 + 30)
    centre = (size / 2 + float(rng.uniform(-3, 3)), size / 2 + float(rng.uniform(-3, 3)))
    image = hole_image((size, size), centre_uv=centre, diameter_px=diameter,
                       blur_sigma_px=blur, polarity=("dark", "bright")[int(rng.integers(2))],
                       rng=rng)
    return image, centre, diameter


def test_centre_and_diameter_rms_over_drawn_round_holes_meet_the_targets() -> None:
    """The issue's targets, as RMS over 40 drawn holes (bench_holes measures 240 at two noise
    levels: centre 0.017 px per axis, diameter 0.022 px RMS; 0.009 and 0.012 px at this
    test's noise): centre within 0.02 px, diameter within 0.05 px."""
    rng = np.random.default_rng(19)
    centre_errors, diameter_errors = [], []
    for _ in range(40):
        image, (u, v), diameter = _drawn_round_hole(rng)
        hole = find_hole(image, full_scale_level=TWELVE_BIT)
        assert hole.shape == "circle"
        centre_errors += [hole.centre_u_px - u, hole.centre_v_px - v]
        diameter_errors.append(hole.diameter_px - diameter)
    assert math.sqrt(np.mean(np.square(centre_errors))) < 0.02
    assert math.sqrt(np.mean(np.square(diameter_errors))) < 0.05


@given(diameter=st.floats(20.0, 90.0), blur_fraction=st.floats(0.0, 1.0),
       du=st.floats(-5.0, 5.0), dv=st.floats(-5.0, 5.0),
       polarity=st.sampled_from(["dark", "bright"]), seed=st.integers(0, 2**16))
def test_a_round_hole_is_a_circle_at_its_centre_with_its_diameter(
        diameter: float, blur_fraction: float, du: float, dv: float, polarity: str,
        seed: int) -> None:
    blur = 0.7 + blur_fraction * (min(3.0, (diameter - 9.0) / 6.0) - 0.7)
    size = int(diameter * 1.3 + 30)
    centre = (size / 2 + du, size / 2 + dv)
    image = hole_image((size, size), centre_uv=centre, diameter_px=diameter,
                       blur_sigma_px=blur, polarity=polarity,  # type: ignore[arg-type]
                       rng=np.random.default_rng(seed))
    hole = find_hole(image, full_scale_level=TWELVE_BIT)
    assert hole.polarity == polarity
    if hole.shape == "circle":
        assert hole.major_px == hole.minor_px == hole.diameter_px
        assert hole.orientation_deg == 0.0 and hole.tilt_deg == 0.0
    else:  # rare (1 of 240 in bench_holes), and then nearly round
        assert hole.major_px - hole.minor_px < 0.15
    # single holes: 3 to 5 times the RMS the benchmark measures
    assert hole.centre_u_px == pytest.approx(centre[0], abs=0.06)
    assert hole.centre_v_px == pytest.approx(centre[1], abs=0.06)
    assert hole.diameter_px == pytest.approx(diameter, abs=0.1)
    assert hole.offset_u_px == pytest.approx(centre[0] - (size - 1) / 2, abs=0.06)
    assert hole.contrast == pytest.approx(0.58 if polarity == "dark" else 0.84, abs=0.03)
    assert hole.blur_px == pytest.approx(math.hypot(blur, 0.4), abs=0.35)
    assert hole.roundness_rms_px < 0.2 and hole.roundness_pv_px < 1.5
    assert hole.points_used >= 0.75 * hole.rays
    assert len(hole.points) == hole.points_used
    assert len(hole.rejected) == hole.points_found - hole.points_used


@given(diameter=st.floats(40.0, 90.0), tilt=st.floats(20.0, 55.0),
       orientation=st.floats(-90.0, 90.0), blur=st.floats(0.7, 2.5),
       polarity=st.sampled_from(["dark", "bright"]), seed=st.integers(0, 2**16))
def test_an_inclined_hole_is_an_ellipse_with_its_axes_and_orientation(
        diameter: float, tilt: float, orientation: float, blur: float, polarity: str,
        seed: int) -> None:
    """Bounds from bench_holes (inclined 20–55°, two noise levels): major 0.04 px, minor
    0.03 px RMS — here 3 times those, per hole. How well the orientation
    is known depends on how unequal the axes are: it is bounded as its displacement at the
    rim, Δφ·(a − b)."""
    size = int(diameter * 1.3 + 30)
    centre = (size / 2 + 1.3, size / 2 - 0.6)
    image = hole_image((size, size), centre_uv=centre, diameter_px=diameter,
                       blur_sigma_px=blur, tilt_deg=tilt, orientation_deg=orientation,
                       polarity=polarity,  # type: ignore[arg-type]
                       rng=np.random.default_rng(seed))
    hole = find_hole(image, full_scale_level=TWELVE_BIT)
    assert hole.shape == "ellipse"
    assert hole.centre_u_px == pytest.approx(centre[0], abs=0.06)
    assert hole.centre_v_px == pytest.approx(centre[1], abs=0.06)
    assert hole.major_px == pytest.approx(diameter, abs=0.12)
    assert hole.diameter_px == hole.major_px
    assert hole.minor_px == pytest.approx(diameter * math.cos(math.radians(tilt)), abs=0.1)
    # the orientation as the displacement it makes at the rim: within 0.04 px
    semi_difference = (hole.major_px - hole.minor_px) / 2
    assert abs(math.radians(_angle_error(hole.orientation_deg, orientation))) * (
        semi_difference) < 0.04
    assert -90.0 < hole.orientation_deg <= 90.0
    # the tilt is the axes' ratio's: 0.1 px on Ø 40 px is 0.4° at 20°, less when steeper
    assert math.cos(math.radians(hole.tilt_deg)) == pytest.approx(hole.minor_px / hole.major_px)
    assert hole.tilt_deg == pytest.approx(tilt, abs=0.6)


def test_a_noise_free_hole_is_exact_and_the_blur_bias_of_an_ellipse_is_corrected() -> None:
    """Without noise a circle comes out within 0.002 px whatever the blur: (H1) is exact
    for it. An ellipse's blur bias (−0.32 px on the major axis, 40 × 28 px, σ 2.5 px) is
    corrected to within 0.05 px."""
    clean = Noise(full_well_e=None, read_noise=0.0)
    for blur in (0.8, 2.5):
        image = hole_image((100, 100), centre_uv=(49.3, 50.8), diameter_px=40.0,
                           blur_sigma_px=blur, noise=clean, dtype=np.float64, bits=None)
        hole = find_hole(image, full_scale_level=1.0)
        assert (hole.centre_u_px, hole.centre_v_px) == pytest.approx((49.3, 50.8), abs=2e-3)
        assert hole.diameter_px == pytest.approx(40.0, abs=3e-3)
        assert hole.roundness_rms_px < 0.01
    image = hole_image((100, 100), centre_uv=(49.3, 50.8), diameter_px=40.0, blur_sigma_px=2.5,
                       tilt_deg=45.0, orientation_deg=30.0, noise=clean, dtype=np.float64,
                       bits=None)
    hole = find_hole(image, full_scale_level=1.0)
    assert hole.major_px == pytest.approx(40.0, abs=0.05)
    assert hole.minor_px == pytest.approx(40.0 * math.cos(math.radians(45.0)), abs=0.02)
    assert hole.orientation_deg == pytest.approx(30.0, abs=0.02)


def test_burrs_and_dust_on_the_rim_are_rejected() -> None:
    """Two burrs (discs of the face 3 px across reaching into the bore) and four dust specks
    just inside and outside the rim: their rays' points are rejected, the rest kept."""
    centre, diameter = (70.4, 69.2), 80.0
    burrs = (Burr(40.0, 3.0), Burr(200.0, 2.5))
    r = diameter / 2
    specks = tuple(
        Speck(centre[0] + (r + dr) * math.cos(math.radians(a)),
              centre[1] + (r + dr) * math.sin(math.radians(a)), 1.5, level)
        for a, dr, level in ((100.0, 3.5, 0.12), (290.0, 4.0, 0.12), (150.0, -3.5, 0.7),
                             (330.0, -4.0, 0.7)))
    clean = find_hole(hole_image((140, 140), centre_uv=centre, diameter_px=diameter,
                                 blur_sigma_px=1.2), full_scale_level=TWELVE_BIT)
    hole = find_hole(hole_image((140, 140), centre_uv=centre, diameter_px=diameter,
                                blur_sigma_px=1.2, burrs=burrs, specks=specks),
                     full_scale_level=TWELVE_BIT)
    assert hole.shape == "circle"
    assert (hole.centre_u_px, hole.centre_v_px) == pytest.approx(centre, abs=0.03)
    assert hole.diameter_px == pytest.approx(diameter, abs=0.05)
    assert len(hole.rejected) > len(clean.rejected) + 20
    defects = [b.angle_deg for b in burrs] + [100.0, 290.0, 150.0, 330.0]

    def off_defects(u: float, v: float) -> bool:
        angle = math.degrees(math.atan2(v - centre[1], u - centre[0]))
        return min(abs((angle - a + 180.0) % 360.0 - 180.0) for a in defects) > 8.0

    # the rejects lie by the defects, bar as many as the clean hole has
    assert sum(off_defects(u, v) for u, v in hole.rejected) <= len(clean.rejected) + 3
    assert hole.roundness_rms_px < 0.1  # of the points used


def test_the_start_and_the_region_pick_one_of_two_holes() -> None:
    shape = (120, 240)
    cover = hole_coverage(shape, (60.0, 60.0), (25.0, 25.0)) + hole_coverage(
        shape, (180.3, 59.6), (20.0, 20.0))
    level = np.asarray(cv2.GaussianBlur(0.7 - 0.58 * cover, (0, 0), 1.5,
                                        borderType=cv2.BORDER_REFLECT), dtype=np.float64)
    image = quantise(level, Noise(), np.uint16, np.random.default_rng(4), 12)
    largest = find_hole(image, full_scale_level=TWELVE_BIT)
    assert largest.diameter_px == pytest.approx(50.0, abs=0.1)
    by_start = find_hole(image, start=(175.0, 63.0), full_scale_level=TWELVE_BIT)
    by_region = find_hole(image, region=Region(125, 0, 240, 120), full_scale_level=TWELVE_BIT)
    for hole in (by_start, by_region):
        assert (hole.centre_u_px, hole.centre_v_px) == pytest.approx((180.3, 59.6), abs=0.05)
        assert hole.diameter_px == pytest.approx(40.0, abs=0.1)
        assert hole.offset_u_px == pytest.approx(180.3 - 119.5, abs=0.05)


def test_a_hole_cut_by_the_border_is_measured_from_a_start_inside_it() -> None:
    """Three fifths in view: no blob clear of the border, so a start is needed; with it the
    rays that stay in view find the rim."""
    image = hole_image((120, 120), centre_uv=(110.0, 60.0), diameter_px=50.0, blur_sigma_px=1.5)
    with pytest.raises(NoHoleError, match="no blob of 20 px or more stands clear of the"):
        find_hole(image, full_scale_level=TWELVE_BIT)
    hole = find_hole(image, start=(108.0, 61.0), full_scale_level=TWELVE_BIT)
    assert (hole.centre_u_px, hole.centre_v_px) == pytest.approx((110.0, 60.0), abs=0.05)
    assert hole.diameter_px == pytest.approx(50.0, abs=0.1)
    assert hole.points_found < 0.7 * hole.rays


def test_8_bit_float_and_auto_full_scale_give_the_same_hole() -> None:
    image = hole_image((110, 110), centre_uv=(54.6, 55.1), diameter_px=60.0, blur_sigma_px=1.3)
    twelve = find_hole(image, full_scale_level=TWELVE_BIT)
    eight = find_hole((image // 16).astype(np.uint8))
    floating = find_hole(image.astype(np.float32) / np.float32(TWELVE_BIT))
    for other in (eight, floating):
        assert other.centre_u_px == pytest.approx(twelve.centre_u_px, abs=0.02)
        assert other.diameter_px == pytest.approx(twelve.diameter_px, abs=0.03)
    assert twelve.contrast == pytest.approx(0.58, abs=0.02)
    assert eight.contrast == pytest.approx(0.58, abs=0.02)


def _message(call: object) -> str:
    with pytest.raises(VisionError) as raised:
        call()  # type: ignore[operator]
    return str(raised.value)


def test_no_hole_in_view_says_what_was_missing() -> None:
    rng = np.random.default_rng(8)
    flat = quantise(np.full((100, 100), 0.5), Noise(), np.uint16, rng, 12)
    assert "no hole in view: the image's grey levels span" in _message(
        lambda: find_hole(flat, full_scale_level=TWELVE_BIT))
    assert "full scale 4095, 12-bit" in _message(lambda: find_hole(flat, full_scale_level=4095))
    face = quantise(0.45 + 0.03 * machined_texture((150, 150), rng), Noise(), np.uint16, rng, 12)
    message = _message(lambda: find_hole(face, full_scale_level=TWELVE_BIT))
    assert message.startswith("no rim found on ") and "of 360 rays: is the hole in view?" in message
    assert "grey levels at the median, 204.8 needed; full scale 4095, 12-bit" in message
    half = np.full((100, 100), 0.7)
    half[:, :50] = 0.1
    edge = quantise(half, Noise(), np.uint16, rng, 12)
    assert "no blob of 20 px or more" in _message(lambda: find_hole(edge, full_scale_level=4095))
    hole = hole_image((120, 120), centre_uv=(60.0, 60.0), diameter_px=50.0, blur_sigma_px=1.5)
    assert "no bright hole in view" in _message(
        lambda: find_hole(hole, polarity="bright", full_scale_level=TWELVE_BIT))
    assert "no rim found on" in _message(
        lambda: find_hole(hole, start=(5.0, 5.0), full_scale_level=TWELVE_BIT))
    faint = hole_image((120, 120), centre_uv=(60.0, 60.0), diameter_px=50.0, blur_sigma_px=1.5,
                       levels=(0.5, 0.54))
    assert "under the 204.8 a rim needs" in _message(
        lambda: find_hole(faint, full_scale_level=TWELVE_BIT))
    small = hole_image((60, 60), centre_uv=(30.0, 30.0), diameter_px=12.0, blur_sigma_px=1.5)
    assert "the hole is too small for its blur: 12" in _message(
        lambda: find_hole(small, full_scale_level=TWELVE_BIT))


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"polarity": "grey"}, "polarity 'grey': dark or bright expected"),
    ({"rays": 8}, "8 rays: at least 12 needed"),
    ({"expected_diameter_px": -3.0}, "expected diameter -3.0 px: must be positive"),
    ({"start": (130.0, 10.0)}, "start (130, 10) px lies outside the image"),
    ({"region": Region(0, 0, 500, 50)}, "outside the 120 x 120 image"),
])
def test_bad_arguments_are_refused(kwargs: dict[str, object], message: str) -> None:
    image = hole_image((120, 120), centre_uv=(60.0, 60.0), diameter_px=50.0, blur_sigma_px=1.5)
    assert message in _message(lambda: find_hole(image, **kwargs))  # type: ignore[arg-type]
    assert "hole" in _message(lambda: find_hole(np.zeros((0, 4))))


def test_the_hole_is_a_frozen_result() -> None:
    hole = find_hole(hole_image((100, 100), centre_uv=(50.0, 50.0), diameter_px=40.0,
                                blur_sigma_px=1.0), expected_diameter_px=40.0,
                     full_scale_level=TWELVE_BIT)
    assert isinstance(hole, Hole)
    with pytest.raises(AttributeError):
        hole.diameter_px = 1.0  # type: ignore[misc]


def test_a_hole_in_a_window_is_offset_from_the_whole_image_s_centre() -> None:
    """Given the whole image's centre in a window's pixels (issue 20), the offsets are the
    whole image's; positions stay in the window's own pixels."""
    image = hole_image((160, 200), centre_uv=(110.3, 70.6), diameter_px=50.0,
                       blur_sigma_px=1.0, polarity="dark", rng=np.random.default_rng(5))
    whole = find_hole(image, full_scale_level=TWELVE_BIT)
    part = find_hole(image[20:140, 40:190], full_scale_level=TWELVE_BIT,
                     centre=((200 - 1) / 2 - 40, (160 - 1) / 2 - 20))
    assert part.offset_u_px == pytest.approx(whole.offset_u_px, abs=1e-6)
    assert part.offset_v_px == pytest.approx(whole.offset_v_px, abs=1e-6)
    assert part.centre_u_px == pytest.approx(whole.centre_u_px - 40, abs=1e-6)
    assert part.diameter_px == pytest.approx(whole.diameter_px, abs=1e-6)


@pytest.mark.parametrize(("turn_deg", "diameter_mm", "depth_mm"),
                         [(15.0, 0.4, 1.2), (20.0, 1.0, 2.0)])
def test_a_blind_holes_rim_is_the_mouth_not_its_lit_bottom(
        turn_deg: float, diameter_mm: float, depth_mm: float) -> None:
    """A blind hole drilled along the view into a face turned from it (rendered at 4×):
    its flat bottom, square to the coaxial light, is about as bright as the face, and its
    blurred light, clipped by the mouth, falls towards the rim and leaves a dark trough
    just inside it. The rim found is the mouth's edge, not the bottom's, and its diameter
    is not pushed out by the trough: on e8d4513's code the Ø1 mm hole's rim was not found
    ("no round rim"); with the trough's level as the level inside, +0.79 % and +0.43 %;
    with the bottom's fall carried across the rim, −0.17 % and −0.12 %."""
    from tests.drivers.virtual.scenes import machine, scene_text
    from tests.drivers.virtual.test_holes import PX_MM, inclined, look_at_hole
    from tests.drivers.virtual.test_holes import hole as scene_hole

    part = ('[[objects]]\nkind = "cuboid"\nname = "plate"\ntexture_rms = 0.03\n'
            f"size = [5.0, 20.0, 10.0]\nyaw_deg = {-turn_deg}\n"
            + scene_hole(diameter=diameter_mm, entry="[-2.5, 0.0, 5.0]",
                         direction=inclined(turn_deg), depth=f"{depth_mm}"))
    pixels = look_at_hole(machine(scene_text(part)), "h")  # 4×: 4.6 µm pixels
    rows, cols = pixels.shape
    true_d = diameter_mm / PX_MM
    assert pixels[rows // 2, cols // 2] > 0.95 * np.median(pixels[:, :20])  # a lit bottom
    found = find_hole(pixels, start=((cols - 1) / 2, (rows - 1) / 2),
                      expected_diameter_px=true_d, full_scale_level=TWELVE_BIT)
    assert found.polarity == "dark"
    assert found.centre_u_px == pytest.approx((cols - 1) / 2, abs=0.1)
    assert found.centre_v_px == pytest.approx((rows - 1) / 2, abs=0.1)
    assert found.diameter_px == pytest.approx(true_d, rel=0.005)


def test_a_blind_hole_on_a_face_shaded_across_its_level_is_found_by_both_steps() -> None:
    """A blind hole Ø1.27 mm, 1.59 mm deep, its drill along the view on a Ø9 mm tube whose
    face there is turned 30° from it (a drawn scene's, rendered at 2×): the lit bottom
    (2923 DN) is about as bright as the face on one side of the rim (2460–2990 DN) and far
    brighter than the face turning away on the other (950–1380 DN). The step is "dark" on
    one side and "bright" on the other, neither on half the rays: before, "no rim found
    on 238 of 360 rays". Both together, ray by ray, find it. The sides of the rim lie
    ±0.37 mm out of focus, which pulls them ±3 px (the centre 3.2 px off)."""
    from tests.drivers.virtual.scenes import machine, scene_text
    from tests.drivers.virtual.test_holes import PX_MM, look_at_hole
    from tests.drivers.virtual.test_holes import hole as scene_hole

    radius_mm, turn = 4.494, math.radians(30.0)
    entry = f"[{-radius_mm * math.cos(turn)!r}, {-radius_mm * math.sin(turn)!r}, 20.0]"
    part = ('[[objects]]\nkind = "cylinder"\nname = "tube"\ntexture_rms = 0.03\n'
            "size = [8.988, 40.0]\ncavity = 5.521\n"
            + scene_hole(diameter=1.27, entry=entry, direction="[1.0, 0.0, 0.0]",
                         depth="1.59"))
    pixels = look_at_hole(machine(scene_text(part), decimation=2), "h")
    rows, cols = pixels.shape
    true_d = 1.27 / (PX_MM / 2)  # 2×: 2.3 µm pixels
    found = find_hole(pixels, start=((cols - 1) / 2, (rows - 1) / 2),
                      expected_diameter_px=true_d, full_scale_level=TWELVE_BIT)
    assert found.points_used >= 0.5 * found.rays
    assert found.centre_u_px == pytest.approx((cols - 1) / 2, abs=4.0)
    assert found.centre_v_px == pytest.approx((rows - 1) / 2, abs=0.5)
    assert found.diameter_px == pytest.approx(true_d, rel=0.005)


def test_the_search_s_fast_samples_agree_with_the_exact_ones_pixel_centres_at_integers() -> None:
    """The rim is searched on profiles read by OpenCV's remap and located on exact
    bilinear samples: on a plane I = 3u + 5v both read pixel (u, v)'s centre at integer
    (u, v); off the grid remap is off by at most 8 · 1/64 grey levels (OpenCV 4 rounds
    positions to 1/32 px), the exact sampler by float32 rounding only; NaN outside the
    patch, as beyond remap's 32767 px (where the exact sampler reads)."""
    rows, cols = 60, 80
    v_grid, u_grid = np.mgrid[0:rows, 0:cols]
    plane = (3.0 * u_grid + 5.0 * v_grid).astype(np.float32)
    rays = holes._Rays(40.3, 29.7, np.arange(36, dtype=np.float64) * (2 * math.pi / 36))
    radii = np.arange(0.0, 60.0, 0.37)
    u = 40.3 + radii[None, :] * np.cos(rays.theta)[:, None]
    v = 29.7 + radii[None, :] * np.sin(rays.theta)[:, None]
    truth = np.where((u >= 0) & (u <= cols - 1) & (v >= 0) & (v <= rows - 1),
                     3.0 * u + 5.0 * v, np.nan)
    exact, fast = rays.sample(plane, radii), rays.glance(plane, radii)
    assert np.array_equal(np.isnan(exact), np.isnan(truth))
    assert np.array_equal(np.isnan(fast), np.isnan(truth))
    assert np.nanmax(np.abs(exact - truth)) < 1e-4
    assert np.nanmax(np.abs(fast - truth)) <= 8 / 64 + 1e-3
    on_grid = holes._Rays(10.0, 20.0, np.array([0.0, math.pi / 2]))
    assert on_grid.glance(plane, np.array([0.0, 3.0])).tolist() == [[130.0, 139.0],
                                                                     [130.0, 145.0]]
    wide = np.zeros((2, holes.REMAP_LIMIT + 1), dtype=np.float32)
    wide[1, :] = 1.0
    along = holes._Rays(0.0, 0.5, np.array([0.0]))
    assert along.glance(wide, np.array([0.0, 32767.0])).tolist() == [[0.5, 0.5]]  # exact
