"""`rotcal lsp`: the language server over stdio (rotcal.lsp; needs the `lsp` extra)."""

from __future__ import annotations

import argparse
import sys
from typing import Any


def add_parser(subparsers: Any) -> None:
    p: argparse.ArgumentParser = subparsers.add_parser(
        "lsp", help="the language server, for editors (over stdio)",
        description="Serve the Language Server Protocol over stdin and stdout: diagnostics "
                    "as `rotcal check` words them, hover, completion, go to definition, "
                    "outline and formatting. An editor starts it; see docs/editors.md. "
                    "Needs pygls: pip install 'rotcal[lsp]'.")
    p.set_defaults(func=run_lsp)


def run_lsp(args: argparse.Namespace) -> int:
    try:
        from rotcal.lsp.server import serve  # pygls is imported only here
    except ModuleNotFoundError as exc:
        if exc.name not in ("pygls", "lsprotocol"):
            raise
        print("rotcal lsp: error: the language server needs pygls; install it with "
              "pip install 'rotcal[lsp]'", file=sys.stderr)
        return 1
    serve()
    return 0
