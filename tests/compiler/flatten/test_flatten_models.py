"""Golden flat output of every example in models/ against the bundled library.

`pytest --update-goldens` rewrites them; a library or flattening change then
shows up as a reviewable diff of the flat equations.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from flatten_helpers import check_golden

from mphlang.compiler.flatten import flatten
from mphlang.lang.parser import parse_file

ROOT = Path(__file__).resolve().parents[3]
MODELS = sorted((ROOT / "models").rglob("*.mph"))


@pytest.mark.parametrize("path", MODELS, ids=[str(p.relative_to(ROOT / "models")) for p in MODELS])
def test_model_flat_output_matches_golden(request, path):
    flat = flatten(parse_file(path), libs=[str(path.parent)])  # siblings, as `mph` finds them
    name = "models/" + str(path.relative_to(ROOT / "models")).replace("/", "__").replace(".mph", ".txt")
    check_golden(request, name, flat.pretty())
