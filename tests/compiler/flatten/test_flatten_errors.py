"""Negative cases: each file in errors/ marks its offending lines with `// expect-error CODE`.

The runner flattens the file against the fixture library and requires the
set of (code, line) of the reported errors in that file to equal the marked
set, jlox style. Every error code of the flattening stage has a file.
"""

from __future__ import annotations

import re
from pathlib import Path

import expect_errors
import pytest
from flatten_helpers import ERRORS, LIB

from mphlang.compiler import flatten as flatten_module
from mphlang.compiler.flatten import flatten
from mphlang.lang.parser import parse_file

FILES = sorted(ERRORS.glob("*.mph"))


def expected_errors(path: Path) -> set[tuple[str, int]]:
    """(code, line) of every `// expect-error EN/EI/EFnnn` marker in `path`."""
    return expect_errors.expected_errors(path, r"E[NIF]\d{3}")


def reported_errors(path: Path) -> tuple[set[tuple[str, int]], str]:
    """(code, line) of the errors located in `path`, and the rendered diagnostics."""
    return expect_errors.located_errors(lambda p: flatten(parse_file(p), libs=[str(LIB)]), path)


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_expected_errors_are_reported(path):
    expected = expected_errors(path)
    assert expected, f"{path.name} marks no expected error"
    reported, rendered = reported_errors(path)
    assert reported == expected, rendered


def test_every_error_code_has_a_fixture():
    documented = set(re.findall(r"\| (E[NIF]\d{3}) \|", flatten_module.__doc__))
    covered = {code for path in FILES for code, _ in expected_errors(path)}
    # EN004/EN005 are errors in library files (test_libraries.py writes such libraries); EI014 needs a
    # nesting of inlined calls too large for a fixture (tests/robust/test_deep_expressions.py builds one)
    assert documented - covered <= {"EF101", "EI014", "EN004", "EN005"}, f"codes without a fixture: {sorted(documented - covered)}"


def test_unknown_name_suggests_the_closest_library_name():
    _, rendered = reported_errors(ERRORS / "unknown_names.mph")
    assert "did you mean `Electrical.Resistor`" in rendered
