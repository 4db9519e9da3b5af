"""The run record's saved images: lossless files with their bits, and the pixels kept for
the run's report."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import pytest

from rotcal import record
from rotcal.pngbits import read_significant_bits
from rotcal.record import RunRecord
from rotcal.vision import read_grey


def test_a_saved_image_is_kept_in_memory_as_its_file_holds_it(tmp_path: Path) -> None:
    run = RunRecord(tmp_path / "run", {})
    pixels = np.random.default_rng(3).integers(0, 4096, (30, 40), dtype=np.uint16)
    name = run.save_image(pixels, 12)
    assert read_significant_bits(tmp_path / "run" / name) == 12
    kept = run.frames[name]
    assert np.array_equal(kept, read_grey(tmp_path / "run" / name))
    assert kept.dtype == np.uint16
    pixels[0, 0] += 1  # the caller's array changes later: what was saved does not
    assert np.array_equal(kept, read_grey(tmp_path / "run" / name))


def test_images_beyond_the_memory_bound_are_left_to_their_files(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    frame = np.zeros((10, 10), dtype=np.uint16)  # 200 bytes
    monkeypatch.setattr(record, "KEPT_FRAMES_BYTES", 500)
    run = RunRecord(tmp_path / "run", {})
    names = [run.save_image(frame, 16) for _ in range(4)]
    assert list(run.frames) == names[:2]
    assert all((tmp_path / "run" / name).is_file() for name in names)


@pytest.mark.parametrize("dtype", [np.uint8, np.uint16])
def test_a_saved_image_is_stored_not_deflated(tmp_path: Path,
                                              dtype: type[np.unsignedinteger[Any]]) -> None:
    """Deflating a noisy frame took 90 ms for a third less file (record.SAVED_PNG): the
    file holds every pixel byte and little more, and reads back as it was."""
    # all zeros: what deflate would shrink to almost nothing
    pixels: npt.NDArray[np.unsignedinteger[Any]] = np.zeros((64, 80), dtype=dtype)
    run = RunRecord(tmp_path / "run", {})
    name = run.save_image(pixels, 8 if dtype == np.uint8 else 12)
    size = (tmp_path / "run" / name).stat().st_size
    assert pixels.nbytes + 64 <= size < pixels.nbytes + 64 + 200  # + a filter byte a row
    assert np.array_equal(read_grey(tmp_path / "run" / name), pixels)
