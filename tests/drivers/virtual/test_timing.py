"""A camera's frame time (issue 20): exposure, then the sensor's rows read out or the link's
transfer, whichever is longer; a window's readout follows its rows, its link time its
pixels."""

from __future__ import annotations

import math

from hypothesis import given
from hypothesis import strategies as st

from rotcal.drivers.virtual.scene import CameraSpec
from rotcal.drivers.virtual.timing import FrameTiming


def imx252() -> FrameTiming:
    camera = CameraSpec()
    return FrameTiming(camera.exposure_s, camera.row_time_s, camera.blank_rows,
                       camera.transfer_s, camera.height_px, camera.width_px)


def test_a_whole_frame_reads_out_at_the_imx252_s_frame_rate() -> None:
    """1536 rows + 46 of blanking at 5.98 µs: the 105.7 frames/s the IMX252 gives at 12
    bits over four lanes (docs/virtual-machine.md, "Frame time"), after the 5 ms exposure."""
    timing = imx252()
    assert math.isclose(1.0 / timing.readout_s(1536), 105.7, rel_tol=1e-3)
    assert math.isclose(timing.frame_s(1536, 2048), 0.005 + 1582 * 5.98e-6)


@given(st.integers(1, 1536), st.integers(1, 2048))
def test_a_window_s_readout_follows_its_rows_and_its_transfer_its_pixels(
        rows: int, columns: int) -> None:
    timing = imx252()
    readout, link = (rows + 46) * 5.98e-6, 0.008 * rows * columns / (1536 * 2048)
    assert math.isclose(timing.frame_s(rows, columns), 0.005 + max(readout, link))
    assert timing.frame_s(rows, columns) <= timing.frame_s(1536, 2048)


def test_a_short_window_is_fast_a_narrow_one_is_not() -> None:
    """A quarter of the rows reads in a little over a quarter of the time; a quarter of the
    columns, at every row, reads as slowly as the whole frame (the link is not the limit)."""
    timing = imx252()
    whole = timing.frame_s(1536, 2048) - 0.005
    assert math.isclose(timing.frame_s(384, 2048) - 0.005, (384 + 46) * 5.98e-6)
    assert (timing.frame_s(384, 2048) - 0.005) / whole < 0.3
    assert timing.frame_s(1536, 512) == timing.frame_s(1536, 2048)
