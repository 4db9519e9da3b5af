"""rotcal.lsp.words: every statement's short doc has its section in docs/language.md, and
every unit the language knows has its name."""

from __future__ import annotations

import re
from pathlib import Path

from rotcal.lsp import words
from rotcal.units import UNIT_NAMES

LANGUAGE = Path(__file__).resolve().parents[2] / "docs" / "language.md"


def test_each_statement_has_its_section_in_the_language_reference() -> None:
    headings = [line for line in LANGUAGE.read_text(encoding="utf-8").splitlines()
                if line.startswith("### ")]
    for word in words.STATEMENTS:
        assert any(re.search(rf"`{word}\b", h) for h in headings), word


def test_each_unit_has_a_name() -> None:
    assert set(words.UNITS) == set(UNIT_NAMES)
