"""Kept functions, delays and formatted messages in the SolveIR: tables of data, written as JSON.

The function bodies reach the IR as checked statements (`lang.ast` nodes), the call signatures
and the delays as tables, an assert's `String(x)` message as its parts; the JSON round trip
keeps all of them, and the module printed from the IR read back computes the same residual,
Jacobian and outputs as the original (the same check as tests/compiler/test_solveir.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from features_support import MODELS

import mphlang
from mphlang.compiler import solveir
from mphlang.compiler.codegen import load_source, print_python

CASES = [("KeptFunctions", "KeptFunctions.Arrays"), ("KeptFunctions", "KeptFunctions.Constraint"),
         ("Builtins", "Builtins.Delays"), ("Builtins", "Builtins.Messages"), ("Algorithms", "Algorithms.WhileLoop")]


@pytest.fixture(scope="module", params=CASES, ids=[c[1] for c in CASES])
def ir(request):
    package, model = request.param
    return solveir.build(mphlang.load(MODELS / f"{package}.mph", model).structured)


def test_the_tables_hold_what_the_model_uses(ir):
    if ir.model.startswith(("KeptFunctions", "Algorithms")):
        assert ir.functions and ir.calls
        assert {c.function for c in ir.calls} <= {f.name for f in ir.functions}
    if ir.model == "Builtins.Delays":
        assert len(ir.delays) >= 1 and not ir.functions
    if ir.model == "Builtins.Messages":
        assert any(isinstance(part, solveir.Formatted) for a in ir.asserts for part in a.text)


def test_json_round_trip_keeps_functions_calls_delays_and_messages(ir):
    back = solveir.from_json(ir.to_json())
    assert back.functions == ir.functions  # the statements compare as syntax (spans excluded)
    assert [f.span for f in back.functions] == [f.span for f in ir.functions]
    assert back.calls == ir.calls
    assert len(back.delays) == len(ir.delays)
    assert [[str(p) if isinstance(p, str) else "f" for p in a.text] for a in back.asserts] == \
        [[str(p) if isinstance(p, str) else "f" for p in a.text] for a in ir.asserts]
    original, rebuilt = (load_source(print_python(x), x.model)["make_system"]() for x in (ir, back))
    rng = np.random.default_rng(7)
    y = original.y0 * (1 + 1e-6 * rng.normal(size=original.n)) + 0.1
    yp = 1e-2 * rng.normal(size=original.n)
    p, u = original.p.copy(), np.zeros(len(original.input_names))
    for name in ("residual", "outputs"):
        np.testing.assert_allclose(getattr(rebuilt, name)(0.3, y, yp, p, u), getattr(original, name)(0.3, y, yp, p, u),
                                   rtol=1e-12, atol=1e-12, err_msg=name)
    for a, b in zip(rebuilt.jacobian(0.3, y, yp, p, u), original.jacobian(0.3, y, yp, p, u)):
        np.testing.assert_allclose(a, b, rtol=1e-9, atol=1e-9)
