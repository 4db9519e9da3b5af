"""`rotcal sim scene`: print the complete commented example scene, or check scene files."""

from __future__ import annotations

import argparse
import sys
from typing import Any

from rotcal.drivers.virtual import EXAMPLE_SCENE, SceneError, load_scene


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "scene", help="the virtual machine's scene files",
        description="Print the complete, commented example scene (--example) or check "
                    "scene files (--check FILE...). Exit 0 when every file is valid, 1 if not.")
    group = p.add_mutually_exclusive_group(required=True)
    group.add_argument("--example", action="store_true",
                       help="print a complete scene, every key at its default, with comments")
    group.add_argument("--check", nargs="+", metavar="FILE", help="check scene files")
    p.set_defaults(func=handle)


def handle(args: argparse.Namespace) -> int:
    if args.example:
        sys.stdout.write(EXAMPLE_SCENE)
        return 0
    status = 0
    for path in args.check:
        try:
            scene = load_scene(path)
        except SceneError as exc:
            print(f"rotcal sim scene: error: {exc}", file=sys.stderr)
            status = 1
            continue
        kinds = ", ".join(f"{o.kind} {o.name!r}" for o in scene.objects) or "no artifacts"
        print(f"{path}: ok ({kinds})")
    return status
