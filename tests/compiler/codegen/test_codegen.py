"""Generated code against direct evaluation of the equations and finite differences."""

from __future__ import annotations

import numpy as np
import pytest

from flat_models import cartesian_pendulum, series_rlc

from mphlang.compiler.codegen import generate
from mphlang.compiler.parameters import evaluate
from mphlang.compiler.structure.analyze import analyze

MODELS = {"rlc": series_rlc, "pendulum": cartesian_pendulum}


@pytest.fixture(params=sorted(MODELS))
def compiled(request):
    return generate(analyze(MODELS[request.param]()))


def _random_point(system, rng):
    n = system.n
    return rng.normal(size=n), rng.normal(size=n), system.p.copy(), np.zeros(len(system.input_names))


def _point_values(structured, system, y, yp, p) -> dict:
    """Symbol -> value at (y, y', p) in the layout of `structured`."""
    import symengine as se

    values = {symbol: y[i] for i, symbol in enumerate(structured.layout.y)}
    values.update({symbol: yp[i] for symbol, i in structured.layout.derivative_index.items()})
    values.update({se.Symbol(n): p[k] for k, n in enumerate(system.param_names)})
    return values


def _set_rows(system, y, yp) -> list[float]:
    """The rows of the state sets' current choice: y[der(w)] - y'[w] for each pair not a dummy."""
    rows = []
    for state_set, dummies in zip(system.state_sets, system.selection):
        rows += [y[d] - yp[w] for (w, d), dummy in zip(state_set.pairs, dummies) if not dummy]
    return rows


def test_residual_equals_direct_evaluation_of_the_equations(compiled):
    structured, system = compiled.generated, compiled.system
    rng = np.random.default_rng(1)
    for _ in range(5):
        y, yp, p, u = _random_point(system, rng)
        values = _point_values(structured, system, y, yp, p)
        direct = [evaluate(eq.residual, values) for eq in structured.equations] + _set_rows(system, y, yp)
        np.testing.assert_allclose(system.residual(0.0, y, yp, p, u), direct, rtol=1e-12, atol=1e-12)


def test_closed_form_algebraics_satisfy_the_full_system(compiled):
    """With the eliminated unknowns computed from their expressions (in BLT order), every equation
    of the structure stage's system either vanishes (it defined one of them) or equals a residual
    of the generated system, in order."""
    full, reduced, system = compiled.structured, compiled.generated, compiled.system
    assert len(full.equations) - len(reduced.equations) == len(reduced.explicit)
    # the RLC circuit's branch currents and voltages are closed-form; the pendulum's unknowns are
    # all in its state set or its rows, which stay as they are
    assert (len(reduced.explicit) > 0) == (full.flat.name != "Pendulum")
    rng = np.random.default_rng(3)
    y, yp, p, u = _random_point(system, rng)
    values = _point_values(reduced, system, y, yp, p)
    for solved in reduced.explicit:  # in BLT order: each value uses only what is known so far
        values[solved.symbol] = evaluate(solved.value, values)
    direct = np.array([evaluate(eq.residual, values) for eq in full.equations])
    vanishing = np.abs(direct) < 1e-12
    assert vanishing.sum() == len(reduced.explicit)
    np.testing.assert_allclose(np.concatenate([direct[~vanishing], _set_rows(system, y, yp)]),
                               system.residual(0.0, y, yp, p, u), rtol=1e-12, atol=1e-12)
    outputs = dict(zip(system.output_names, system.outputs(0.0, y, yp, p, u)))
    for solved in reduced.explicit:
        if solved.symbol.name in outputs:
            assert outputs[solved.symbol.name] == pytest.approx(values[solved.symbol], rel=1e-12, abs=1e-12)


def test_jacobians_equal_finite_differences(compiled):
    system = compiled.system
    rng = np.random.default_rng(2)
    y, yp, p, u = _random_point(system, rng)
    Jy, Jyp = (m.toarray() for m in system.jac_matrices(0.0, y, yp, p, u))
    h = 1e-7
    for j in range(system.n):
        e = np.zeros(system.n)
        e[j] = h
        fd_y = (system.residual(0.0, y + e, yp, p, u) - system.residual(0.0, y - e, yp, p, u)) / (2 * h)
        fd_yp = (system.residual(0.0, y, yp + e, p, u) - system.residual(0.0, y, yp - e, p, u)) / (2 * h)
        np.testing.assert_allclose(Jy[:, j], fd_y, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(Jyp[:, j], fd_yp, rtol=1e-6, atol=1e-6)


def test_parameter_change_needs_no_new_code():
    compiled = generate(analyze(series_rlc()))
    system = compiled.system
    p = system.p.copy()
    k = system.param_names.index("R")
    y, yp, u = np.ones(system.n), np.zeros(system.n), np.zeros(0)
    before = system.residual(0.0, y, yp, p, u)
    p[k] *= 2
    after = system.residual(0.0, y, yp, p, u)
    assert not np.allclose(before, after)


def test_generated_source_contains_no_model_names():
    compiled = generate(analyze(series_rlc()))
    body = compiled.source.split("METADATA", 1)[0]
    for name in ("l.i", "c.v", "r.v"):
        assert name not in body
