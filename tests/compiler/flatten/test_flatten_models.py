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
MODELS = sorted(path for path in (ROOT / "models").rglob("*.mph")
                if parse_file(path).classes[0].restriction != "package")
"""The example models (a file holding a package of parts, models/vehicle/Car.mph, is not one)."""
TOO_LARGE = {"vehicle/SemiActiveCar.mph", "vehicle/HydraulicCar.mph"}
"""The full cars flatten to 2 MB each (5900 parameters, mostly damper tables and road harmonics),
too much for a reviewable golden: their structure goldens are kept, and their parts' flat output
is in the goldens of DamperRig and DoubleWishbone."""
MODELS = [path for path in MODELS if str(path.relative_to(ROOT / "models")) not in TOO_LARGE]


@pytest.mark.parametrize("path", MODELS, ids=[str(p.relative_to(ROOT / "models")) for p in MODELS])
def test_model_flat_output_matches_golden(request, path):
    flat = flatten(parse_file(path), libs=[str(path.parent)])  # siblings, as `mph` finds them
    name = "models/" + str(path.relative_to(ROOT / "models")).replace("/", "__").replace(".mph", ".txt")
    check_golden(request, name, flat.pretty())
