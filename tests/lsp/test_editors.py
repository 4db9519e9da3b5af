"""editors/: the TextMate grammar colours every word the language's grammar spells out."""

from __future__ import annotations

import json
import re
from pathlib import Path

from rotcal.formatting import keywords

EDITORS = Path(__file__).resolve().parents[2] / "editors"


def test_the_textmate_grammar_knows_every_keyword() -> None:
    grammar = json.loads((EDITORS / "mprog.tmLanguage.json").read_text(encoding="utf-8"))
    coloured: set[str] = set()
    for pattern in grammar["patterns"]:
        for alternatives in re.findall(r"\\b\(([A-Za-z|]+)\)\\b", pattern.get("match", "")):
            coloured |= set(alternatives.split("|"))
    assert keywords() - {"A", "B"} <= coloured
    package = json.loads((EDITORS / "vscode" / "package.json").read_text(encoding="utf-8"))
    assert package["contributes"]["configuration"]["properties"]["rotcal.command"][
        "default"] == ["rotcal", "lsp"]
