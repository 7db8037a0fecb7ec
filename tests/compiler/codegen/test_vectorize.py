"""Vectorised generated code (one numpy statement per shape group) against the scalar code and finite differences."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import symengine as se

import mphlang
from mphlang.compiler import vectorize
from mphlang.compiler.codegen import generate
from mphlang.compiler.pycode import Printer

LIBRARY = Path(__file__).resolve().parents[3] / "models" / "mechanical"

WAVES = """
model Waves "Decoupled nonlinear states: held relations, smooth branches, sin, abs, sqrt"
  parameter Integer n = 40;  // above vectorize.MIN_GROUP
  parameter Real w = 0.7;
  Real x[n](each start = 0.5, each fixed = true);
  Real z[n];
equation
  for i in 1:n loop
    der(x[i]) = -abs(x[i]) * sin(x[i] + w) + (if x[i] > 0.3 then 1.0 else -2.0);
    z[i] = noEvent(if x[i] > 0 then sqrt(x[i]) else x[i]^2) + cos(z[i]) * 0.1;
  end for;
end Waves;
"""


def _structured(tmp_path, name):
    if name == "chain":
        (tmp_path / "Chain50.mph").write_text("model Chain50 extends MassChain(N = 50); end Chain50;\n")
        return mphlang.load(tmp_path / "Chain50.mph", "Chain50", libs=[str(LIBRARY)]).structured
    (tmp_path / "Waves.mph").write_text(WAVES)
    return mphlang.load(tmp_path / "Waves.mph", "Waves").structured


@pytest.fixture(params=["chain", "waves"])
def both(request, tmp_path, monkeypatch):
    """(vectorised system, scalar system, vectorised source) of one model."""
    structured = _structured(tmp_path, request.param)
    vectorised = generate(structured)
    monkeypatch.setattr(vectorize, "MIN_GROUP", 10**9)
    scalar = generate(structured)
    return vectorised.system, scalar.system, vectorised.source


def _points(system, rng, count=4):
    for _ in range(count):
        p = system.p.copy()
        lo, hi = system.relations
        p[lo:hi] = rng.integers(0, 2, size=hi - lo)  # both values of every held relation
        yield rng.normal(size=system.n), rng.normal(size=system.n), p, np.zeros(len(system.input_names))


def test_vectorised_code_has_numpy_statements(both):
    _, _, source = both
    assert "_RESIDUAL_IX" in source or "_out[" in source
    body = source[source.index("def residual"):source.index("def jacobian")]
    assert body.count("\n") < 40  # a few statements, not one line per equation


def test_vectorised_residual_and_jacobian_equal_the_scalar_code(both):
    vectorised, scalar, _ = both
    for y, yp, p, u in _points(vectorised, np.random.default_rng(3)):
        np.testing.assert_allclose(vectorised.residual(0.3, y, yp, p, u), scalar.residual(0.3, y, yp, p, u),
                                   rtol=1e-13, atol=1e-13)
        for ours, theirs in zip(vectorised.jacobian(0.3, y, yp, p, u), scalar.jacobian(0.3, y, yp, p, u)):
            np.testing.assert_allclose(ours, theirs, rtol=1e-13, atol=1e-13)


def test_vectorised_jacobian_equals_finite_differences(both):
    system = both[0]
    rng = np.random.default_rng(4)
    for y, yp, p, u in _points(system, rng, count=2):
        y = np.where(np.abs(y) < 0.05, 0.5, y)  # away from the kinks of abs and the noEvent branch
        Jy, Jyp = system.jac_matrices(0.0, y, yp, p, u)
        h = 1e-6
        for _ in range(3):
            e = rng.normal(size=system.n)
            fd_y = (system.residual(0.0, y + h * e, yp, p, u) - system.residual(0.0, y - h * e, yp, p, u)) / (2 * h)
            fd_yp = (system.residual(0.0, y, yp + h * e, p, u) - system.residual(0.0, y, yp - h * e, p, u)) / (2 * h)
            np.testing.assert_allclose(Jy @ e, fd_y, rtol=1e-6, atol=1e-6)
            np.testing.assert_allclose(Jyp @ e, fd_yp, rtol=1e-6, atol=1e-6)


def test_generation_is_deterministic(tmp_path):
    structured = _structured(tmp_path, "chain")
    assert generate(structured).source == generate(structured).source


def test_instances_ordered_differently_by_symengine_share_one_shape():
    # symbol names decide symengine's term order; the shape must not depend on it
    names = {f"a{k}": f"y[{k}]" for k in range(40)} | {f"b{k}": f"p[{k}]" for k in range(40)}
    printer = Printer(names.__getitem__)
    exprs = [se.Symbol(f"a{k}") - se.Symbol(f"b{k}") * se.Symbol(f"a{k + 1}") for k in range(39)]
    groups, scalar = vectorize.group_by_shape(exprs, printer)
    assert scalar == [] and len(groups) == 1
    assert groups[0].positions == list(range(39))


def test_small_groups_and_model_functions_stay_scalar():
    names = {f"a{k}": f"y[{k}]" for k in range(20)}
    printer = Printer(names.__getitem__, calls={"f": "_f0"})
    f = se.Function("f")
    exprs = [f(se.Symbol(f"a{k}")) for k in range(10)] + [se.sin(se.Symbol(f"a{k}")) for k in range(10, 13)]
    groups, scalar = vectorize.group_by_shape(exprs, printer)
    assert groups == [] and scalar == list(range(13))


def test_held_relations_and_branches_are_vectorised(tmp_path):
    source = generate(_structured(tmp_path, "waves")).source
    residual = source[source.index("def residual"):source.index("def jacobian")]
    # the `if` reads its held relation from p; the noEvent branch compares y directly
    assert "np.where((_P[" in residual and "> 0.5)" in residual
    assert "np.sqrt(_Y[" in residual and "np.abs(_Y[" in residual and "np.sin(" in residual


INITIAL_ARRAY = """
model InitialArray "initial() in a for loop over 40 elements: one numpy statement reads it from p"
  parameter Integer n = 40;
  Real x[n](each start = 2, each fixed = true);
  Real y[n](each start = 0);
  Real z[n];
equation
  for i in 1:n loop
    der(x[i]) = -x[i];
    y[i] + 0.1 * sin(y[i]) = if initial() then 1 else x[i];
    der(z[i]) = 0;
  end for;
initial equation
  for i in 1:n loop
    z[i] = y[i];
  end for;
end InitialArray;
"""


def test_initial_in_a_shape_group_is_vectorised_and_held(tmp_path):
    (tmp_path / "InitialArray.mph").write_text(INITIAL_ARRAY)
    model = mphlang.load(tmp_path / "InitialArray.mph", "InitialArray")
    residual = model.system.source.split("def residual", 1)[1].split("def jacobian", 1)[0]
    assert "np.where((0.0 != (_P[" in residual  # one statement for the 40 equations, initial() from p
    r = model.simulate(stop=1)
    y1 = 0.920414720250276  # brentq: y + 0.1 sin y = 1, the value initial() gives the initial equation z = y
    np.testing.assert_allclose(r["z[7]"], y1, rtol=1e-9)
    np.testing.assert_allclose(r["y[7]"] + 0.1 * np.sin(r["y[7]"]), r["x[7]"], rtol=0, atol=1e-7)
