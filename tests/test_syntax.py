"""The parser: an AST for good text, one RotcalSyntaxError in plain words for anything else."""

from __future__ import annotations

import contextlib
import os
import stat
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from rotcal import ast, syntax
from rotcal.diagnostics import RotcalSyntaxError
from rotcal.primitives.seek import Seek
from rotcal.syntax import MAX_NESTING, parse, parse_expression
from rotcal.unparse import unparse
from tests.strategies import programs

EXAMPLE = """\
# the paper's step 2, more or less
program "demo"
param L = 20.0000 mm "block thickness along X, as measured"
rotate table to 0 deg
move X to 195 mm, Y by -2.5 mm
X1 = focus along X within ± 0.5 mm
lock X, Z
e = seek Y by 0.5 mm until edge vertical polarity rising within 30 mm
a = 1.15 um/px * e.offset   # eq. (1)
report X1, a
"""


def test_example_parses_with_spans() -> None:
    program = parse(EXAMPLE, "demo.mprog")
    kinds = [type(s).__name__ for s in program.statements]
    assert kinds == ["ProgramHeader", "Param", "Rotate", "Move", "Assign", "Lock", "Assign",
                     "Assign", "Report"]
    move = program.statements[3]
    assert isinstance(move, ast.Move)
    assert move.span == ast.Span(file="demo.mprog", line=5, column=1, end_line=5,
                                 end_column=31)
    assert [(t.axis, t.mode) for t in move.targets] == [("X", "to"), ("Y", "by")]
    seek = program.statements[6]
    assert isinstance(seek, ast.Assign) and isinstance(seek.value, Seek)
    assert seek.value.polarity == "rising"


def test_units_bind_to_their_number() -> None:
    e = parse_expression("2 mm / 4 px")
    assert e == ast.Binary(op="/", left=ast.Number(value=2, unit="mm"),
                           right=ast.Number(value=4, unit="px"))
    assert parse_expression("1.15 um/px") == ast.Number(value=1.15, unit="um/px")


def test_precedence() -> None:
    assert parse_expression("-2 ^ 2") == ast.Unary(
        op="-", operand=ast.Binary(op="^", left=ast.Number(value=2), right=ast.Number(value=2)))
    e = parse_expression("a + b * c > d and not e")
    assert isinstance(e, ast.Binary) and e.op == "and"
    assert isinstance(e.left, ast.Binary) and e.left.op == ">"


def test_report_items_carry_an_uncertainty_and_a_description() -> None:
    (report,) = parse('report X0 ± X0_um "the axis origin, X", Y0 "Y", Z0 +- 2 um\n',
                      "r.mprog").statements
    assert isinstance(report, ast.Report)
    assert report.names == ("X0", "Y0", "Z0")
    assert report.items == (
        ast.ReportItem(name="X0", uncertainty=ast.Name(id="X0_um"),
                       description="the axis origin, X"),
        ast.ReportItem(name="Y0", description="Y"),
        ast.ReportItem(name="Z0", uncertainty=ast.Number(value=2, unit="um")))
    assert (report.items[1].span.line, report.items[1].span.column) == (1, 41)


def test_a_check_takes_a_guard_band_and_guard_stays_a_name() -> None:
    within, between, named = parse("check L within 80 mm ± 10 um guard U\n"
                                   "check L between 79.99 mm and 80.01 mm guard 2 * u\n"
                                   "guard = 1 um\n").statements
    assert isinstance(within, ast.CheckWithin) and within.guard == ast.Name(id="U")
    assert isinstance(between, ast.CheckBetween) and between.guard == ast.Binary(
        op="*", left=ast.Number(value=2), right=ast.Name(id="u"))
    assert named == ast.Assign(name="guard", value=ast.Number(value=1, unit="um"))
    (simple,) = parse("check L within 80 mm ± 10 um\n").statements
    assert isinstance(simple, ast.CheckWithin) and simple.guard is None


def test_bom_crlf_and_comment_at_end_of_file() -> None:
    a = parse("\ufeffx = 1 mm\r\ny = x\r\n# last line, no newline")
    assert a == parse("x = 1 mm\ny = x\n")


def _error(text: str | bytes) -> str:
    with pytest.raises(RotcalSyntaxError) as info:
        parse(text, "t.mprog")
    return info.value.render()


def test_error_names_position_expected_words_and_caret() -> None:
    message = _error("move X 10 mm\n")
    assert message == ("t.mprog:1:8: error: unexpected number '10'; expected 'by' or 'to'\n"
                       "    move X 10 mm\n"
                       "           ^")


def test_error_never_shows_terminal_names() -> None:
    for text in ["x = (1 +\n", "repeat 3\n x = 1\n", "check a within 3 mm\n", "move\n"]:
        message = _error(text)
        for internal in ("_NL", "$END", "LPAR", "RPAR", "NAME", "NUMBER", "Token"):
            assert internal not in message, message


def test_unterminated_string() -> None:
    assert "unterminated string" in _error('assert true "oops\n')


def test_binary_input() -> None:
    assert "not UTF-8" in _error(b"x = 1\n\xff\xfe\x00")
    assert "unexpected character U+0000" in _error(b"\x00\x01\x02")


def test_deep_nesting_is_an_error_not_a_crash() -> None:
    assert parse("x = " + "(" * 10_000 + "1" + ")" * 10_000 + "\n")  # parentheses only group
    for text in ["x = " + "-" * 10_000 + "1\n", "x = " + "[" * 10_000 + "]" * 10_000 + "\n",
                 "x = " + "1 + " * 20_000 + "1\n",
                 "repeat 1\n" * (MAX_NESTING + 1) + "end\n" * (MAX_NESTING + 1)]:
        assert "nested too deeply" in _error(text)


def test_long_line() -> None:
    message = _error('x = "' + "a" * 10_000_000)
    assert "unterminated string" in message
    assert len(message) < 500  # the shown line is a window, not 10 MB


def test_huge_number() -> None:
    assert "too large" in _error("x = 1e999\n")


_ALPHABET = st.sampled_from([
    *'xyzXYZ019.,()[]+-*/^=<>!#"\\ \t\n\r±µ', "mm", "deg", "end", "move", "to", "by", "repeat",
    "if", "focus", "\x00", "\ufeff", "é"])


@given(st.lists(_ALPHABET, max_size=60).map("".join))
def test_fuzzed_text_raises_only_the_syntax_error(text: str) -> None:
    try:
        parse(text)
    except RotcalSyntaxError as exc:
        assert exc.render().count("\n") <= 2


@given(st.binary(max_size=200))
def test_fuzzed_bytes_raise_only_the_syntax_error(data: bytes) -> None:
    with contextlib.suppress(RotcalSyntaxError):
        parse(data)


@given(programs, st.data())
def test_mutated_programs_raise_only_the_syntax_error(program: ast.Program,
                                                      data: st.DataObject) -> None:
    text = unparse(program)
    if not text:
        return
    i = data.draw(st.integers(0, len(text) - 1))
    j = data.draw(st.integers(i, min(len(text), i + 5)))
    insert = data.draw(st.sampled_from(["", "(", ")", "\n", '"', "end", " mm", "±", ",", "."]))
    mutated = text[:i] + insert + text[j:]
    with contextlib.suppress(RotcalSyntaxError):
        parse(mutated)


def test_a_record_literal_holds_its_fields_in_order_with_their_spans() -> None:
    e = parse_expression('{name: "H1", diameter: d, position: (1 mm, 2 mm, 3 mm)}.diameter')
    assert isinstance(e, ast.Attribute) and e.name == "diameter"
    record = e.target
    assert isinstance(record, ast.RecordExpr)
    assert [f.name for f in record.fields] == ["name", "diameter", "position"]
    assert record.fields[0].value == ast.String(value="H1")
    assert record.fields[1].value == ast.Name(id="d")
    assert isinstance(record.fields[2].value, ast.VectorExpr)
    diameter = record.fields[1].span  # after the "value = " parse_expression puts first
    assert (diameter.line, diameter.column, diameter.end_column) == (1, 22, 33)
    assert record.repeated() is None


def test_a_record_literal_may_repeat_a_field_for_the_checker_to_refuse() -> None:
    record = parse_expression("{a: 1, b: 2, a: 3}")
    assert isinstance(record, ast.RecordExpr)
    repeated = record.repeated()
    assert repeated is not None and repeated.name == "a" and repeated.span.column == 22


@pytest.mark.parametrize(("text", "message"), [
    ("r = {}\n", "t.mprog:1:6: error: unexpected '}'; expected a name"),
    ("r = {a: 1,}\n", "t.mprog:1:11: error: unexpected '}'; expected a name"),
    ("r = {a 1}\n", "t.mprog:1:8: error: unexpected number '1'; expected ':'"),
    ("r = {1: 2}\n", "t.mprog:1:6: error: unexpected number '1'; expected a name"),
    ("r = {a: 1\n", "t.mprog:1:10: error: unexpected end of the line; expected ',' or '}'"),
])
def test_a_malformed_record_literal_is_a_syntax_error(text: str, message: str) -> None:
    assert _error(text).splitlines()[0] == message


def _parse_in_a_process(cache_home: Path, text: str) -> str:
    """The unparsed program a fresh `python` parses `text` to, its cache folder `cache_home`."""
    code = ("import sys; from rotcal.syntax import parse; from rotcal.unparse import unparse; "
            "sys.stdout.write(unparse(parse(sys.stdin.read())))")
    done = subprocess.run([sys.executable, "-c", code], input=text, capture_output=True,
                          text=True, check=True,
                          env={**os.environ, "XDG_CACHE_HOME": str(cache_home)})
    assert done.stderr == ""
    return done.stdout


def test_the_grammar_analysis_is_kept_between_processes_and_a_bad_copy_is_made_afresh(
        tmp_path: Path) -> None:
    """lark's analysis of the grammar is cached in the user's cache folder (start-up
    time; every other process of the tests reads it back); one finding it damaged analyses
    afresh and writes it again."""
    first = _parse_in_a_process(tmp_path, EXAMPLE)
    (kept,) = (tmp_path / "rotcal").glob("grammar-*.lark")
    assert stat.S_IMODE((tmp_path / "rotcal").stat().st_mode) == 0o700
    assert first == unparse(parse(EXAMPLE))
    kept.write_bytes(kept.read_bytes()[:200])  # cut short, as a write broken off would
    assert _parse_in_a_process(tmp_path, EXAMPLE) == first
    assert kept.stat().st_size > 200


def test_no_grammar_cache_where_its_folder_cannot_be_made(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "a file").write_text("", encoding="utf-8")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "a file"))
    assert syntax._grammar_cache("grammar") is False
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    named = {syntax._grammar_cache(text) for text in ("one grammar", "another")}
    assert len(named) == 2 and all(str(name).startswith(str(tmp_path / "rotcal")) for name in named)
