"""The SolveIR: built from the structure stage, printed by the Python back end, written as JSON.

Checked here: the blocks partition the rows and unknowns and come in a causal order; torn
blocks name tearing unknowns and causal inner assignments that cover the block; the JSON
round trip keeps every table and gives a system with the same residual and Jacobian values;
another schema version is refused; the state sets reach the IR in y indices.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

import mphlang
from mphlang.compiler import solveir
from mphlang.compiler.codegen import load_source, print_python

MODELS = Path(__file__).resolve().parents[2] / "models"
CASES = ["electrical/RLC.mph", "mechanical/CartesianPendulum.mph", "mechanical/FourBar.mph",
         "events/BouncingBall.mph", "events/SampledPI.mph", "hydraulic/SemiActiveDamper.mph"]


@pytest.fixture(scope="module", params=CASES)
def ir(request):
    return solveir.build(mphlang.load(MODELS / request.param).structured)


def _incidence(expr, ir) -> set:
    """("y" | "yp", index) of the unknowns an expression reads."""
    y_index = {u.name: i for i, u in enumerate(ir.unknowns)}
    yp_index = dict(ir.derivatives)
    found = set()
    for symbol in expr.free_symbols:
        name = symbol.name
        if name in yp_index:
            found.add(("yp", yp_index[name]))
        elif name.removesuffix("#y") in y_index:
            found.add(("y", y_index[name.removesuffix("#y")]))
    return found


def test_blocks_partition_the_system_in_causal_order(ir):
    rows = [row for block in ir.blocks for row in block.equations]
    unknowns = [u for block in ir.blocks for u in block.unknowns]
    n_set_rows = sum(len(s.pairs) - sum(len(level) for level in s.levels) for s in ir.state_sets)
    assert sorted(rows) == list(range(len(ir.equations)))
    assert len(set(unknowns)) == len(unknowns) == len(ir.equations)
    assert len(ir.unknowns) == len(ir.equations) + n_set_rows
    states = {("y", i) for i, u in enumerate(ir.unknowns) if u.differential}
    solved: set = set()
    for block in ir.blocks:
        mine = set(block.unknowns)
        for row in block.equations:  # a block reads states, its own unknowns and earlier blocks' only
            assert _incidence(ir.equations[row].residual, ir) <= states | solved | mine
        solved |= mine


def test_torn_blocks_are_covered_by_tearing_unknowns_and_causal_assignments(ir):
    for block in (b for b in ir.blocks if b.kind == "torn"):
        inner_rows = [row for row, _ in block.inner]
        assert sorted(inner_rows + list(block.residuals)) == sorted(block.equations)
        positions = sorted([p for _, p in block.inner] + list(block.tearing))
        assert positions == list(range(len(block.unknowns)))
        assert 0 < len(block.tearing) < len(block.unknowns)


def test_four_bar_has_torn_loops_and_a_state_set():
    ir = solveir.build(mphlang.load(MODELS / "mechanical/FourBar.mph").structured)
    assert any(b.kind == "torn" for b in ir.blocks)
    (state_set,) = ir.state_sets
    names = [ir.unknowns[w].name for w, _ in state_set.pairs]
    assert {"crank.body.phi", "coupler.body.phi", "rocker.body.phi", "crank.frame_b.x"} <= set(names)
    # jointA.phi (stateSelect = prefer) is an alias of crank.body.phi (avoid): the alias set takes
    # the stronger wish, so the crank angle and speed are the states at the start
    assert [u.name for u in ir.unknowns if u.differential] == ["crank.body.phi", "crank.body.w"]
    assert all(ir.unknowns[d].name == f"der({ir.unknowns[w].name})" for w, d in state_set.pairs)
    assert "state set 0" in ir.pretty()


def test_json_round_trip_keeps_the_tables_and_the_computed_system(ir):
    text = ir.to_json()
    assert json.loads(text)["schema_version"] == solveir.SCHEMA_VERSION
    back = solveir.from_json(text)
    # symengine may keep a substituted expression unflattened, which reading it back flattens:
    # after one round trip the IR is a fixed point
    assert solveir.from_json(back.to_json()) == back
    for name in ("unknowns", "derivatives", "parameters", "discrete", "inputs", "blocks", "state_sets",
                 "output_signals", "experiment", "structural"):
        assert [*_plain(getattr(back, name))] == [*_plain(getattr(ir, name))], name
    original, rebuilt = (load_source(print_python(x), x.model)["make_system"]() for x in (ir, back))
    rng = np.random.default_rng(4)
    # near the start values: a random point can leave the domain of the model's functions
    y = original.y0 * (1 + 1e-6 * rng.normal(size=original.n)) + 1e-9 * rng.normal(size=original.n)
    yp = 1e-2 * rng.normal(size=original.n)
    p, u = original.p.copy(), np.zeros(len(original.input_names))
    np.testing.assert_allclose(rebuilt.residual(0.3, y, yp, p, u), original.residual(0.3, y, yp, p, u),
                               rtol=1e-12, atol=1e-12)
    for a, b in zip(rebuilt.jacobian(0.3, y, yp, p, u), original.jacobian(0.3, y, yp, p, u)):
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rebuilt.outputs(0.3, y, yp, p, u), original.outputs(0.3, y, yp, p, u),
                               rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rebuilt.y0, original.y0, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(rebuilt.jac_p.values(0.3, y, yp, p, u), original.jac_p.values(0.3, y, yp, p, u),
                               rtol=1e-12, atol=1e-12)


def test_parameter_jacobian_equals_differences_of_the_residual(ir):
    """dF/dp printed from the IR's `parameter_jacobian` against central differences of F in p
    (step 1e-6 relative: F is smooth in p near the start point, so the difference is good to ~1e-8)."""
    system = load_source(print_python(ir), ir.model)["make_system"]()
    y, yp = system.y0.copy(), np.full(system.n, 0.01)
    p, u = system.p.copy(), np.zeros(len(system.input_names))
    exact = system.jac_p.pattern.matrix(np.asarray(system.jac_p.values(0.3, y, yp, p, u), float)).toarray()
    assert exact.shape == (system.n, len(p))
    for k in range(len(ir.parameters)):
        h = 1e-6 * (abs(p[k]) or 1.0)
        plus, minus = p.copy(), p.copy()
        plus[k] += h
        minus[k] -= h
        fd = (system.residual(0.3, y, yp, plus, u) - system.residual(0.3, y, yp, minus, u)) / (2 * h)
        scale = max(1.0, np.max(np.abs(fd)))
        assert np.max(np.abs(exact[:, k] - fd)) <= 1e-6 * scale, ir.parameters[k].name


def _plain(values):
    """Tables without their expressions (symengine's argument order is not canonical in text;
    the expressions are compared by the values of the functions printed from them)."""
    for value in values if isinstance(values, tuple) else [values]:
        yield json.dumps(_without_expressions(solveir._encode(value)), sort_keys=True)


def _without_expressions(data):
    if isinstance(data, dict):
        skip = solveir._EXPRESSIONS.get(data.get("type"), ())
        return {k: _without_expressions(v) for k, v in data.items() if k not in skip}
    if isinstance(data, list):
        return [_without_expressions(v) for v in data]
    return data


def test_another_schema_version_is_refused(ir):
    data = json.loads(ir.to_json())
    data["schema_version"] = solveir.SCHEMA_VERSION + 1
    with pytest.raises(ValueError, match="schema version"):
        solveir.from_json(json.dumps(data))


def test_deep_expressions_encode_without_recursion():
    import symengine as se

    x = se.Symbol("x")
    expr = x
    for k in range(3000):  # a nest far deeper than Python's recursion limit
        expr = se.sin(expr) + k
    back = solveir.decode_expression(solveir.encode_expression(expr))
    assert back == expr
