"""`rotcal edge`: JSON out, overlay, exit 1 with a one-line message for every failure."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import cv2
import numpy as np
import pytest

from rotcal.cli import edge as command
from rotcal.vision.synthetic import edge_image


def main(argv: list[str]) -> int:
    """`rotcal edge ...` through its own parser (independent of the other subcommands)."""
    parser = argparse.ArgumentParser(prog="rotcal")
    command.add_parser(parser.add_subparsers(dest="command", required=True))
    args = parser.parse_args(argv)
    status: int = args.func(args)
    return status


def _write(tmp_path: Path, image: np.ndarray, name: str = "edge.png") -> Path:
    path = tmp_path / name
    assert cv2.imwrite(str(path), image)
    return path


def test_edge_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    image = edge_image((120, 160), offset_px=-8.25, angle_deg=1.5, blur_sigma_px=1.2,
                       orientation="horizontal", polarity="falling", dtype=np.uint16)
    path = _write(tmp_path, image)
    overlay = tmp_path / "out.png"
    status = main(["edge", str(path), "--orientation", "horizontal", "--overlay", str(overlay),
                   "--json"])
    assert status == 0
    result = json.loads(capsys.readouterr().out)
    assert result["offset_px"] == pytest.approx(-8.25, abs=0.05)
    assert result["angle_deg"] == pytest.approx(1.5, abs=0.05)
    assert result["polarity"] == "falling" and result["orientation"] == "horizontal"
    assert result["width_px"] == 160 and result["height_px"] == 120
    drawn = cv2.imread(str(overlay))
    assert drawn is not None and drawn.shape == (120, 160, 3)


def test_edge_text_and_region(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, edge_image((120, 160), offset_px=30.0, angle_deg=0.0,
                                       blur_sigma_px=1.0))
    assert main(["edge", str(path), "--region", "80,0,160,120", "--polarity", "rising"]) == 0
    out = capsys.readouterr().out
    assert out.startswith("vertical edge: offset +") and float(out.split()[3]) == pytest.approx(
        30.0, abs=0.05)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--region", "1,2,3"], "four integers"),
        (["--region", "10,0,5,120"], "u1 > u0"),
        (["--region", "0,0,500,120"], "outside"),
        (["--polarity", "falling"], "no falling edge"),
    ],
)
def test_edge_errors(tmp_path: Path, capsys: pytest.CaptureFixture[str], args: list[str],
                     message: str) -> None:
    path = _write(tmp_path, edge_image((120, 160), offset_px=0.0, angle_deg=0.0,
                                       blur_sigma_px=1.0))
    assert main(["edge", str(path), *args, "--json"]) == 1
    captured = capsys.readouterr()
    assert captured.out == ""
    assert captured.err.startswith("rotcal edge: error: ") and message in captured.err
    assert "Traceback" not in captured.err and captured.err.count("\n") == 1


def test_no_edge_and_missing_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = _write(tmp_path, np.full((60, 80), 90, np.uint8))
    assert main(["edge", str(path)]) == 1
    assert "no edge" in capsys.readouterr().err
    assert main(["edge", str(tmp_path / "absent.png")]) == 1
    assert "no image file" in capsys.readouterr().err
