"""Code generation of `homotopy(actual, simplified)`: the simplified functions, only when needed."""

from __future__ import annotations

import numpy as np
import symengine as se
from flat_models import series_rlc

from mphlang.compiler import symbolic
from mphlang.compiler.codegen import MAKE_SYSTEM, generate
from mphlang.compiler.flatten import flatten
from mphlang.compiler.structure.analyze import analyze
from mphlang.lang.parser import parse

NESTED = """
model Nested
  parameter Real k = 2;
  Real x(start = 1);
  Real z(start = 0);
equation
  0 = homotopy(actual = x^3 + homotopy(x, 2*x) - 10, simplified = homotopy(k*x, x) - 4);
  der(z) = homotopy(sin(x), x) - z;
end Nested;
"""


def test_homotopy_simplified_replaces_every_call_nested_too():
    x, y = se.symbols("x y")
    h = symbolic.function("homotopy")
    expr = x + 2 * h(se.exp(x), h(y, x * y)) + h(h(x, y), 3)
    assert symbolic.has_homotopy(expr)
    simplified = symbolic.homotopy_simplified(expr)
    assert not symbolic.has_homotopy(simplified)
    assert se.expand(simplified - (x + 2 * x * y + 3)) == 0


def test_model_without_homotopy_generates_no_simplified_functions():
    compiled = generate(analyze(series_rlc()))
    assert "simplified_residual = simplified_jacobian = None" in compiled.source
    generated = compiled.source.replace(MAKE_SYSTEM, "")
    assert "def simplified_" not in generated and "SIMPLIFIED_" not in generated
    assert compiled.system.simplified is None


def test_simplified_residual_and_jacobian_are_the_simplified_equations():
    compiled = generate(analyze(flatten(parse(NESTED, "Nested.mph"), "Nested")))
    system, simplified = compiled.system, compiled.system.simplified
    assert simplified is not None and simplified.names == system.names
    rng = np.random.default_rng(3)
    index = {name: i for i, name in enumerate(system.names)}
    for _ in range(3):
        y, yp = rng.normal(size=system.n), rng.normal(size=system.n)
        x, z = y[index["x"]], y[index["z"]]
        actual = sorted(np.abs(system.residual(0.0, y, yp, system.p, np.zeros(0))))
        expected = sorted(np.abs([x**3 + x - 10, yp[index["z"]] - (np.sin(x) - z)]))
        np.testing.assert_allclose(actual, expected, rtol=1e-12)
        values = sorted(np.abs(simplified.residual(0.0, y, yp, system.p, np.zeros(0))))
        np.testing.assert_allclose(values, sorted(np.abs([x - 4, yp[index["z"]] - (x - z)])), rtol=1e-12)
        # the simplified Jacobian against central differences of the simplified residual
        jy = simplified.jac_y_pattern.matrix(simplified.jacobian(0.0, y, yp, system.p, np.zeros(0))[0]).toarray()
        for j in range(system.n):
            e = np.zeros(system.n)
            e[j] = 1e-7
            fd = (simplified.residual(0.0, y + e, yp, system.p, np.zeros(0))
                  - simplified.residual(0.0, y - e, yp, system.p, np.zeros(0))) / 2e-7
            np.testing.assert_allclose(jy[:, j], fd, rtol=1e-6, atol=1e-7)
