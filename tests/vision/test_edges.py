"""Sub-pixel edges on exactly pixel-integrated, blurred, noisy synthetic steps."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal.vision import NoEdgeError, Region, VisionError, measure_edge
from rotcal.vision.synthetic import (
    Noise,
    add_dust,
    edge_image,
    machined_texture,
    quantise,
    step_fraction,
)

SHAPE = (240, 320)  # rows, columns: a decimated sensor keeps the tests quick


@given(
    offset_px=st.floats(-60.0, 60.0),
    angle_deg=st.floats(-3.0, 3.0),
    blur_px=st.floats(0.7, 3.0),
    polarity=st.sampled_from(["rising", "falling"]),
    orientation=st.sampled_from(["vertical", "horizontal"]),
    dtype=st.sampled_from([np.uint8, np.uint16]),
    seed=st.integers(0, 2**16),
)
def test_edge_offset_and_angle_to_a_fiftieth_of_a_pixel(
    offset_px: float, angle_deg: float, blur_px: float, polarity: str, orientation: str,
    dtype: type, seed: int,
) -> None:
    image = edge_image(SHAPE, offset_px=offset_px, angle_deg=angle_deg, blur_sigma_px=blur_px,
                       orientation=orientation, polarity=polarity,  # type: ignore[arg-type]
                       dtype=dtype, rng=np.random.default_rng(seed))
    edge = measure_edge(image, orientation)  # type: ignore[arg-type]
    assert edge.offset_px == pytest.approx(offset_px, abs=0.03)
    assert edge.angle_deg == pytest.approx(angle_deg, abs=0.03)
    assert edge.polarity == polarity
    assert edge.contrast == pytest.approx(0.5, abs=0.02)
    assert edge.orientation == orientation
    assert edge.points_used >= 0.9 * SHAPE[0 if orientation == "vertical" else 1]
    assert edge.residual_px < 0.3
    assert len(edge.points) == edge.points_used


def test_noise_free_edge_is_exact() -> None:
    image = edge_image(SHAPE, offset_px=7.37, angle_deg=1.7, blur_sigma_px=1.1,
                       noise=Noise(None, 0.0), dtype=np.float64)
    edge = measure_edge(image, "vertical")
    assert edge.offset_px == pytest.approx(7.37, abs=2e-4)
    assert edge.angle_deg == pytest.approx(1.7, abs=2e-4)
    assert edge.residual_px < 1e-3


def test_points_lie_on_the_reported_line_in_image_coordinates() -> None:
    image = edge_image(SHAPE, offset_px=-12.5, angle_deg=-2.0, blur_sigma_px=1.0,
                       orientation="horizontal")
    edge = measure_edge(image, "horizontal")
    uc, vc = (SHAPE[1] - 1) / 2, (SHAPE[0] - 1) / 2
    slope = math.tan(math.radians(edge.angle_deg))
    for u, v in edge.points[::10]:
        assert v == pytest.approx(vc + edge.offset_px + slope * (u - uc), abs=0.5)


def test_horizontal_is_the_transpose_of_vertical() -> None:
    image = edge_image(SHAPE, offset_px=20.25, angle_deg=2.5, blur_sigma_px=1.5,
                       polarity="falling")
    vertical = measure_edge(image, "vertical")
    horizontal = measure_edge(np.ascontiguousarray(image.T), "horizontal")
    assert horizontal.offset_px == pytest.approx(vertical.offset_px, abs=1e-9)
    assert horizontal.angle_deg == pytest.approx(vertical.angle_deg, abs=1e-9)
    assert horizontal.polarity == vertical.polarity == "falling"


@given(seed=st.integers(0, 2**16), blur_px=st.floats(0.7, 3.0))
def test_dust_on_five_percent_of_rows_is_rejected(seed: int, blur_px: float) -> None:
    rng = np.random.default_rng(seed)
    offset, angle = rng.uniform(-40, 40), rng.uniform(-3, 3)
    level = 0.2 + 0.5 * step_fraction(SHAPE, offset, angle, blur_px)
    rows = np.arange(SHAPE[0])
    slope = math.tan(math.radians(angle))
    line_u = np.asarray((SHAPE[1] - 1) / 2 + offset + slope * (rows - (SHAPE[0] - 1) / 2),
                        dtype=np.float64)
    image = quantise(add_dust(level, line_u, 0.05, rng), Noise(), np.uint8, rng)
    edge = measure_edge(image, "vertical")
    assert edge.offset_px == pytest.approx(offset, abs=0.06)
    assert edge.angle_deg == pytest.approx(angle, abs=0.05)
    assert edge.points_used < edge.points_found  # the spoiled rows were left out


@given(seed=st.integers(0, 2**16), amplitude=st.floats(0.005, 0.04),
       orientation=st.sampled_from(["vertical", "horizontal"]))
def test_faint_machined_texture_without_an_edge_is_no_edge(
    seed: int, amplitude: float, orientation: str
) -> None:
    rng = np.random.default_rng(seed)
    face = 0.45 + amplitude * machined_texture(SHAPE, rng)
    image = quantise(face, Noise(), np.uint8, rng)
    with pytest.raises(NoEdgeError):
        measure_edge(image, orientation)  # type: ignore[arg-type]


def test_uniform_image_is_no_edge() -> None:
    with pytest.raises(NoEdgeError, match="no edge"):
        measure_edge(np.full(SHAPE, 120, np.uint8), "vertical")


def test_edge_below_the_minimum_contrast_is_no_edge() -> None:
    image = edge_image(SHAPE, offset_px=0.0, angle_deg=0.0, blur_sigma_px=1.0,
                       dark=0.40, bright=0.46)
    with pytest.raises(NoEdgeError):
        measure_edge(image, "vertical")
    edge = measure_edge(image, "vertical", min_contrast=0.03)
    assert edge.offset_px == pytest.approx(0.0, abs=0.1)


def _mono12(dark: float, bright: float) -> np.ndarray:
    """An edge as a Mono12 camera gives it: 12-bit levels in 16-bit words."""
    image = edge_image(SHAPE, offset_px=3.0, angle_deg=0.0, blur_sigma_px=1.0, dark=dark,
                       bright=bright, dtype=np.uint16)
    return np.asarray(np.rint(image / 65535.0 * 4095.0), np.uint16)


def test_a_mono12_edge_is_measured_against_the_full_scale_given() -> None:
    image = _mono12(0.2, 0.7)
    with pytest.raises(NoEdgeError, match=r"no edge in view: no step reaches half the "
                       r"minimum contrast \(3277 grey levels; full scale 65535, 16-bit\)"):
        measure_edge(image, "vertical")  # the pixel type's full scale: 2048 is 3 % of it
    edge = measure_edge(image, "vertical", full_scale_level=4095)
    assert edge.offset_px == pytest.approx(3.0, abs=0.05)
    assert edge.contrast == pytest.approx(0.5, abs=0.01)


def test_a_contrast_message_names_the_full_scale_it_took() -> None:
    with pytest.raises(NoEdgeError, match=r"the strongest straight step \(8\.\d% of full "
                       r"scale 4095, 12-bit\) is under the minimum contrast \(10%\)"):
        measure_edge(_mono12(0.40, 0.48), "vertical", full_scale_level=4095)


def test_wrong_polarity_is_no_edge() -> None:
    image = edge_image(SHAPE, offset_px=5.0, angle_deg=0.0, blur_sigma_px=1.0)
    with pytest.raises(NoEdgeError, match="falling"):
        measure_edge(image, "vertical", polarity="falling")


def test_edge_across_the_other_way_is_not_seen() -> None:
    image = edge_image(SHAPE, offset_px=5.0, angle_deg=0.0, blur_sigma_px=1.0,
                       orientation="horizontal")
    with pytest.raises(NoEdgeError):
        measure_edge(image, "vertical")


def _corner(rng: np.random.Generator) -> np.ndarray:
    """A bright face left of u = uc + 10 and below v = 80, on a dark background."""
    rows, cols = SHAPE
    left = 1.0 - step_fraction(SHAPE, 10.0, 1.0, 1.2)
    below = step_fraction((cols, rows), 80 - (rows - 1) / 2, 0.0, 1.2).T
    return quantise(0.1 + 0.6 * left * below, Noise(), np.uint8, rng)


def test_edge_over_part_of_the_rows_is_measured_on_those() -> None:
    image = _corner(np.random.default_rng(3))
    vertical = measure_edge(image, "vertical")
    assert vertical.offset_px == pytest.approx(10.0, abs=0.05)
    assert vertical.angle_deg == pytest.approx(1.0, abs=0.05)
    assert vertical.polarity == "falling"
    assert 140 <= vertical.points_used <= 160  # rows 80..239, less a few at the corner
    horizontal = measure_edge(image, "horizontal")
    assert horizontal.offset_px == pytest.approx(80 - (SHAPE[0] - 1) / 2, abs=0.05)
    assert horizontal.polarity == "rising"


def test_too_few_rows_is_no_edge() -> None:
    image = _corner(np.random.default_rng(4))
    with pytest.raises(NoEdgeError):
        measure_edge(image, "vertical", min_points=200)


def _bar() -> np.ndarray:
    """A bright bar between u = uc − 40 and uc + 40: a rising and a falling edge."""
    rising = step_fraction(SHAPE, -40.0, 0.0, 1.0)
    falling = step_fraction(SHAPE, 40.0, 0.0, 1.0)
    return quantise(0.2 + 0.5 * (rising - falling), Noise(), np.uint8, np.random.default_rng(5))


def test_two_competing_edges_are_an_error_unless_told_which() -> None:
    image = _bar()
    with pytest.raises(VisionError, match="competing"):
        measure_edge(image, "vertical")
    assert measure_edge(image, "vertical", polarity="rising").offset_px == pytest.approx(
        -40.0, abs=0.05)
    assert measure_edge(image, "vertical", polarity="falling").offset_px == pytest.approx(
        40.0, abs=0.05)
    cols = SHAPE[1]
    right = Region(cols // 2, 0, cols, SHAPE[0])
    assert measure_edge(image, "vertical", region=right).offset_px == pytest.approx(
        40.0, abs=0.05)


def test_two_edges_of_one_polarity_compete() -> None:
    steps = step_fraction(SHAPE, -40.0, 0.0, 1.0) + step_fraction(SHAPE, 40.0, 0.0, 1.0)
    image = quantise(0.1 + 0.3 * steps, Noise(), np.uint8, np.random.default_rng(6))
    with pytest.raises(VisionError, match="competing"):
        measure_edge(image, "vertical", polarity="rising")


def test_region_offsets_stay_relative_to_the_image_centre() -> None:
    image = edge_image(SHAPE, offset_px=-30.4, angle_deg=2.0, blur_sigma_px=1.0)
    whole = measure_edge(image, "vertical")
    part = measure_edge(image, "vertical", region=Region(100, 20, 200, 230))
    assert part.offset_px == pytest.approx(whole.offset_px, abs=0.05)
    assert part.angle_deg == pytest.approx(whole.angle_deg, abs=0.1)
    assert all(100 <= u < 200 and 20 <= v < 230 for u, v in part.points)


def test_region_of_a_horizontal_edge() -> None:
    image = edge_image(SHAPE, offset_px=15.6, angle_deg=-1.5, blur_sigma_px=2.0,
                       orientation="horizontal")
    part = measure_edge(image, "horizontal", region=Region(30, 100, 250, 200))
    assert part.offset_px == pytest.approx(15.6, abs=0.05)
    assert part.angle_deg == pytest.approx(-1.5, abs=0.1)
    assert all(30 <= u < 250 and 100 <= v < 200 for u, v in part.points)


def test_edge_outside_the_region_is_no_edge() -> None:
    image = edge_image(SHAPE, offset_px=-100.0, angle_deg=0.0, blur_sigma_px=1.0)
    with pytest.raises(NoEdgeError):
        measure_edge(image, "vertical", region=Region(200, 0, 320, 240))


def test_edge_at_the_border_is_no_edge() -> None:
    image = edge_image(SHAPE, offset_px=(SHAPE[1] - 1) / 2 - 3.0, angle_deg=0.0,
                       blur_sigma_px=1.0)
    with pytest.raises(NoEdgeError):
        measure_edge(image, "vertical")


def test_float_image_contrast_is_a_fraction_of_its_maximum() -> None:
    image = edge_image(SHAPE, offset_px=3.0, angle_deg=0.0, blur_sigma_px=1.0,
                       dtype=np.float32, dark=0.2, bright=0.6)
    edge = measure_edge(image, "vertical")
    assert edge.contrast == pytest.approx(0.4 / float(image.max()), abs=0.02)
    assert edge.offset_px == pytest.approx(3.0, abs=0.05)


def test_twelve_bit_full_scale_is_an_option() -> None:
    image = edge_image(SHAPE, offset_px=0.0, angle_deg=0.0, blur_sigma_px=1.0,
                       dtype=np.float64, dark=0.1, bright=0.6)
    twelve_bit = np.rint(image * 4095).astype(np.uint16)
    edge = measure_edge(twelve_bit, "vertical", full_scale_level=4095)
    assert edge.contrast == pytest.approx(0.5, abs=0.02)
    with pytest.raises(NoEdgeError):  # as a fraction of 65535 the step is under 10 %
        measure_edge(twelve_bit, "vertical")


@pytest.mark.parametrize(
    ("image", "kwargs", "message"),
    [
        (np.zeros((10, 10, 3), np.uint8), {}, "2-D"),
        (np.zeros((0, 10), np.uint8), {}, "2-D"),
        (np.zeros((50, 50), np.uint8), {"region": Region(0, 0, 60, 10)}, "region"),
        (np.zeros((50, 50), np.uint8), {"region": Region(0, 0, 10, 50)}, "narrow"),
        (np.zeros((50, 50), np.uint8), {"orientation": "diagonal"}, "orientation"),
        (np.full((50, 50), np.nan), {}, "NaN"),
    ],
)
def test_bad_input_is_a_vision_error(image: np.ndarray, kwargs: dict[str, object],
                                     message: str) -> None:
    orientation = kwargs.pop("orientation", "vertical")
    with pytest.raises(VisionError, match=message):
        measure_edge(image, orientation, **kwargs)  # type: ignore[arg-type]


@given(orientation=st.sampled_from(["vertical", "horizontal"]), angle_deg=st.floats(-3.0, 3.0),
       u0=st.integers(0, 120), v0=st.integers(0, 90), seed=st.integers(0, 2**16))
def test_an_edge_in_a_window_is_measured_from_the_whole_image_s_centre(
        orientation: str, angle_deg: float, u0: int, v0: int, seed: int) -> None:
    """A window of the image (issue 20), given the whole image's centre in its own pixels,
    gives the whole image's offset and angle: the same line, to float rounding."""
    image = edge_image(SHAPE, offset_px=4.3, angle_deg=angle_deg, blur_sigma_px=1.2,
                       orientation=orientation,  # type: ignore[arg-type]
                       dtype=np.uint16, rng=np.random.default_rng(seed))
    whole = measure_edge(image, orientation)  # type: ignore[arg-type]
    rows, columns = SHAPE
    part = image[v0:v0 + 150, u0:u0 + 200]
    centre = ((columns - 1) / 2 - u0, (rows - 1) / 2 - v0)
    found = measure_edge(part, orientation, centre=centre)  # type: ignore[arg-type]
    line = measure_edge(image, orientation,  # type: ignore[arg-type]
                        region=Region(u0, v0, u0 + 200, v0 + 150))
    assert found.offset_px == pytest.approx(line.offset_px, abs=1e-9)
    assert found.angle_deg == pytest.approx(line.angle_deg, abs=1e-9)
    assert found.offset_px == pytest.approx(whole.offset_px, abs=0.05)
