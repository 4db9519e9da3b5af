"""`rotcal edge IMAGE`: measure one straight edge in a recorded image."""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from rotcal.vision import Region, VisionError, draw_edge_overlay, measure_edge, read_grey


def parse_region(text: str) -> Region:
    """`u0,v0,u1,v1` (pixels, u1 and v1 exclusive) as a Region; ValueError if malformed."""
    parts = text.split(",")
    if len(parts) != 4:
        raise ValueError(f"--region {text!r}: four integers u0,v0,u1,v1 expected")
    try:
        u0, v0, u1, v1 = (int(p.strip()) for p in parts)
    except ValueError:
        raise ValueError(f"--region {text!r}: four integers u0,v0,u1,v1 expected") from None
    if not (u1 > u0 and v1 > v0):
        raise ValueError(f"--region {text!r}: needs u1 > u0 and v1 > v0")
    return Region(u0, v0, u1, v1)


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "edge",
        help="measure one straight edge in an image",
        description="Measure one straight edge in an 8/16-bit PNG or TIFF: its signed offset "
        "from the image centre (px, along +u for a vertical edge, +v for a horizontal one, "
        "on the centre row/column) and its angle (deg). Exit 0, or 1 with a message.",
    )
    p.add_argument("image", metavar="IMAGE", help="the image file")
    p.add_argument("--orientation", choices=("vertical", "horizontal"), default="vertical")
    p.add_argument("--polarity", choices=("rising", "falling"), default=None,
                   help="dark to bright (rising) or bright to dark along +u/+v; default: "
                   "the stronger")
    p.add_argument("--region", metavar="U0,V0,U1,V1", default=None,
                   help="look only in columns U0..U1-1, rows V0..V1-1")
    p.add_argument("--min-contrast", type=float, default=0.1, metavar="FRACTION",
                   help="smallest step accepted, as a fraction of full scale (default 0.1)")
    p.add_argument("--overlay", metavar="OUT.png", default=None,
                   help="write the image with the fitted line and the points used")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        region = parse_region(args.region) if args.region is not None else None
        image = read_grey(args.image)
        edge = measure_edge(image, args.orientation, region=region, polarity=args.polarity,
                            min_contrast=args.min_contrast)
        if args.overlay is not None:
            draw_edge_overlay(image, edge, args.overlay)
    except (VisionError, ValueError) as exc:
        print(f"rotcal edge: error: {exc}", file=sys.stderr)
        return 1
    height, width = image.shape
    result = {
        "image": args.image,
        "width_px": width,
        "height_px": height,
        "orientation": edge.orientation,
        "offset_px": edge.offset_px,
        "angle_deg": edge.angle_deg,
        "contrast": edge.contrast,
        "polarity": edge.polarity,
        "residual_px": edge.residual_px,
        "points_used": edge.points_used,
        "points_found": edge.points_found,
    }
    if args.json:
        print(json.dumps(result))
    else:
        print(f"{edge.orientation} edge: offset {edge.offset_px:+.4f} px, angle "
              f"{edge.angle_deg:+.4f} deg, {edge.polarity}, contrast {edge.contrast:.3f}, "
              f"residual {edge.residual_px:.3f} px, {edge.points_used}/{edge.points_found} "
              "points")
    return 0
