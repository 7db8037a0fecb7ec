"""Error fixtures: every `tests/lang/errors/*.mph` must fail with exactly the errors it announces.

A fixture marks each expected diagnostic with a comment on the line where it must be reported:
`// expect-error EPnnn col=C`, C being the 1-based column where the caret starts (the offending
token; for a missing `;`, the column just after the token that needs it). The runner checks
the set of (line, code, column) reported equals the set announced, so it also checks that the
parser goes on after an error and reports the independent ones together; and that the rendered
message quotes the line with a caret under that column.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from mphlang.lang import ast
from mphlang.lang.diagnostics import CompileError
from mphlang.lang.parser import parse_file

ERRORS = Path(__file__).with_name("errors")
EXPECT = re.compile(r"//\s*expect-error\s+(E[A-Z]\d{3})\s+col=(\d+)")
FIXTURES = sorted(ERRORS.glob("*.mph"))


def expectations(path: Path) -> set[tuple[int, str, int]]:
    """(line, code, column) announced by the fixture's comments (read even from a broken file)."""
    text = path.read_bytes().decode("utf-8", errors="replace")
    return {(number, m.group(1), int(m.group(2)))
            for number, line in enumerate(text.splitlines(), 1) for m in EXPECT.finditer(line)}


def reported(path: Path) -> list:
    """The parser's errors for `path`; for a file that parses, the EP014 errors its classes carry.

    A construct outside the subset does not refuse the file: the class holding it carries the
    error (`ClassDef.unsupported`), reported when a model uses that class.
    """
    try:
        module = parse_file(path)
    except CompileError as err:
        return err.diagnostics
    return [d for cls in module.classes for d in _carried(cls)]


def _carried(cls) -> list:
    nested = [e for e in getattr(cls.body, "elements", ()) if isinstance(e, ast.ClassDef)]
    return list(cls.unsupported) + [d for inner in nested for d in _carried(inner)]


@pytest.mark.parametrize("path", FIXTURES, ids=[p.stem for p in FIXTURES])
def test_error_fixture(path):
    expected = expectations(path)
    assert expected, f"{path.name} announces no error"
    diagnostics = reported(path)
    reported_set = {(d.span.line, d.code, d.span.col) for d in diagnostics}
    assert reported_set == expected, "\n\n".join(d.render() for d in diagnostics)
    for diagnostic in diagnostics:
        _check_rendering(diagnostic, path)


def _check_rendering(diagnostic, path: Path) -> None:
    """`file:line:col: error[EPnnn]: message`, the quoted line, and a caret under the column."""
    header, quoted, caret_line = diagnostic.render().splitlines()[:3]
    assert header.startswith(f"{path}:{diagnostic.span.line}:{diagnostic.span.col}: error[{diagnostic.code}]: ")
    gutter = quoted.index("| ") + 2
    assert caret_line.index("^") - gutter == diagnostic.span.col - 1
    assert not diagnostic.message.endswith(".") and "Token(" not in diagnostic.message


def test_fixtures_cover_every_required_kind():
    codes = {code for path in FIXTURES for _, code, _ in expectations(path)}
    assert {f"EP{n:03}" for n in range(1, 15)} <= codes


def test_each_unsupported_construct_is_named():
    messages = " ".join(d.message for d in reported(ERRORS / "unsupported_constructs.mph"))
    for word in ("operator", "external"):
        assert f"`{word}` is not supported by mphlang" in messages or f"{word} (" in messages, word


@pytest.mark.parametrize("fixture, note_line, note_text", [
    ("keyword_in_equation", 3, "declarations go before the `equation` section"),
    ("keyword_as_name", None, "reserved word"),
    ("unclosed_parenthesis", 4, "`(` opened here"),
    ("unexpected_eof", 1, "starts here"),
])
def test_notes_point_at_the_related_place(fixture, note_line, note_text):
    with pytest.raises(CompileError) as info:
        parse_file(ERRORS / f"{fixture}.mph")
    (note,) = info.value.diagnostics[0].notes
    assert note_text in note.message
    assert (note.span.line if note.span else None) == note_line


def test_message_names_both_end_names():
    with pytest.raises(CompileError) as info:
        parse_file(ERRORS / "end_name_mismatch.mph")
    message = info.value.diagnostics[0].message
    assert "`end Innr;`" in message and "`Inner`" in message
