"""Negative cases of the language features through the whole compiler (flatten, structure, code
generation): each file in errors/ marks its offending lines with `// expect-error CODE`."""

from __future__ import annotations

import expect_errors
import pytest
from features_support import ERRORS

import mphlang

FILES = sorted(ERRORS.glob("*.mph"))


def _compile(path):
    return mphlang.load(path).compiled


@pytest.mark.parametrize("path", FILES, ids=[p.stem for p in FILES])
def test_expected_errors_are_reported(path):
    expected = expect_errors.expected_errors(path, r"E[NIFSC]\d{3}")
    assert expected, f"{path.name} marks no expected error"
    reported, rendered = expect_errors.located_errors(_compile, path)
    assert reported == expected, rendered
