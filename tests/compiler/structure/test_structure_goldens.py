"""Golden structure of every example in models/: index, states, dummy derivatives, the
state-selection groups with their initial choice, the state sets the runtime chooses in
(pairs, ranks, candidates, start choice), the BLT blocks (kind, size, unknowns,
tearing) and the initial conditions, as `StructuredDAE.pretty()` prints them.

`pytest --update-goldens` rewrites them; a change of choice (another state, another dummy
derivative, a block split, merged or torn differently) then shows up as a reviewable diff.
"""

from __future__ import annotations

from pathlib import Path

import pytest

from mphlang.compiler.flatten import flatten
from mphlang.compiler.structure.analyze import analyze
from mphlang.lang.parser import parse_file

ROOT = Path(__file__).resolve().parents[3]
MODELS = sorted(path for path in (ROOT / "models").rglob("*.mph")
                if parse_file(path).classes[0].restriction != "package")
"""The example models (a file holding a package of parts, models/vehicle/Car.mph, is not one)."""
GOLDENS = Path(__file__).resolve().parent / "goldens"


@pytest.mark.parametrize("path", MODELS, ids=[str(p.relative_to(ROOT / "models")) for p in MODELS])
def test_model_structure_matches_golden(request, path):
    text = analyze(flatten(parse_file(path), libs=[str(path.parent)])).pretty()  # siblings, as `mph` finds them
    golden = GOLDENS / str(path.relative_to(ROOT / "models")).replace("/", "__").replace(".mph", ".txt")
    if request.config.getoption("--update-goldens"):
        golden.write_text(text)
        return
    assert golden.exists(), f"missing golden {golden}: run pytest --update-goldens"
    assert text == golden.read_text(), f"structure differs from {golden} (pytest --update-goldens rewrites it)"


def test_the_goldens_show_the_decisions():
    """The cartesian pendulum's golden names its index, its two states, its dummy derivatives,
    its state-selection groups and its one state set (x, y, vx, vy and der(x), der(y), two of
    them states at the start); RLC's shows its twelve explicit blocks."""
    pendulum = (GOLDENS / "mechanical__CartesianPendulum.txt").read_text()
    assert "index: 3\n" in pendulum and "states (2): " in pendulum
    assert "state selection groups (2):" in pendulum and "    dummies: der(" in pendulum
    assert "state sets (1):\n  set 1: 6 pairs, dummies per level 3, 1, 2 states\n" in pendulum
    assert "    start states: y, vy\n" in pendulum
    rlc = (GOLDENS / "electrical__RLC.txt").read_text()
    assert "blocks (12: 12 explicit):" in rlc and "initialization: fixed l.i, c.v" in rlc
    assert "state sets: none\n" in rlc


def test_the_readme_excerpt_is_lines_of_the_golden():
    """README.md's excerpt of `mph check --format structure` is what the pendulum's golden says."""
    readme = (ROOT / "README.md").read_text()
    command = "$ mph check --format structure models/mechanical/CartesianPendulum.mph\n"
    excerpt = readme.split(command)[1].split("```")[0].splitlines()
    golden = (GOLDENS / "mechanical__CartesianPendulum.txt").read_text().splitlines()
    assert len(excerpt) >= 5 and all(line in golden for line in excerpt)
