"""rotcal.formatting: one layout, the same program, the same comments, idempotent."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from rotcal import ast
from rotcal.diagnostics import RotcalSyntaxError
from rotcal.formatting import format_text
from rotcal.syntax import parse
from rotcal.unparse import unparse
from tests.strategies import programs

_MARK = re.compile(r"#c(\d+)")


@st.composite
def commented(draw: st.DrawFn) -> tuple[ast.Program, str, list[str]]:
    """A generated program as text, re-indented at random, with blank lines and comments
    (own lines and trailing) at random places; and its comments in order."""
    program = draw(programs)
    text = unparse(program)
    assume("#" not in text)  # a string holding '#' would read as a marker below
    out: list[str] = []
    comments: list[str] = []
    for line in text.splitlines():
        if draw(st.booleans()):
            comments.append(f"#c{len(comments)}")
            out.append(" " * draw(st.integers(0, 9)) + comments[-1] + " own line")
        if draw(st.integers(0, 4)) == 0:
            out.append(" " * draw(st.integers(0, 3)))
        line = " " * draw(st.integers(0, 9)) + line.strip()
        if draw(st.booleans()):
            comments.append(f"#c{len(comments)}")
            line += " " * draw(st.integers(0, 40)) + comments[-1] + " trailing"
        out.append(line + " " * draw(st.integers(0, 2)))
    return program, "\n".join(out) + "\n", comments


@given(commented())
def test_same_program_same_comments_and_idempotent(
        case: tuple[ast.Program, str, list[str]]) -> None:
    program, text, comments = case
    formatted = format_text(text)
    assert parse(formatted) == program, formatted
    assert _MARK.findall(formatted) == [c[2:] for c in comments], formatted
    assert format_text(formatted) == formatted


def test_layout() -> None:
    messy = ("procedure  f( a,b )\n"
             "  x=a+ -b*f2( 1mm ,2 )[0]   # two spaces after the code\n"
             "\n\n\n"
             "      # inside, before end\n"
             "  if x>0 mm\n"
             "   return {p:1,q:[1, 2]}.p\n"
             "  else\n"
             "     return -x\n"
             "  end\n"
             "end\n"
             "check x within 1 mm +- 2 um\n"
             "y = f(1 mm, \\\n"
             "2)\n")
    assert format_text(messy) == (
        "procedure f(a, b)\n"
        "    x = a + -b * f2(1 mm, 2)[0]  # two spaces after the code\n"
        "\n"
        "    # inside, before end\n"
        "    if x > 0 mm\n"
        "        return {p: 1, q: [1, 2]}.p\n"
        "    else\n"
        "        return -x\n"
        "    end\n"
        "end\n"
        "check x within 1 mm +- 2 um\n"
        "y = f(1 mm, \\\n"
        "    2)\n")


def test_a_keyword_used_as_a_name_is_a_value() -> None:
    """`along` and `mean` are words of the language, here a variable and a function."""
    assert format_text("y = along -H\nz = mean (ks)\n") == "y = along - H\nz = mean(ks)\n"


def test_hung_comments_and_continuation_alignment_are_kept() -> None:
    text = ("seen = hole   # where the rim is: the band goes\n"
            "              # through its centre\n"
            "r = region(1 px, \\\n"
            "           2 px)\n")
    assert format_text(text) == text


def test_crlf_bom_and_trailing_blank_lines() -> None:
    assert format_text("\ufeff\r\nx = 1\r\n\r\n\r\n") == "x = 1\n"


def test_a_syntax_error_is_the_parsers_own() -> None:
    with pytest.raises(RotcalSyntaxError) as caught:
        format_text("x = 1 +\n", "bad.mprog")
    assert caught.value.render().startswith("bad.mprog:1:8: error: unexpected end of the line")


def test_shipped_programs_format_to_themselves_once_formatted() -> None:
    root = Path(__file__).resolve().parents[1] / "programs"
    for path in sorted(root.rglob("*.mprog")):
        formatted = format_text(path.read_bytes(), str(path))  # checks the same AST
        assert format_text(formatted, str(path)) == formatted, path
