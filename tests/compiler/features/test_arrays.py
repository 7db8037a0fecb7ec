"""Array constructors, comprehensions, reductions and built-ins (MLS chapter 10), end to end.

One compile of models/ArrayBuiltins.mph; every array variable is compared with the same
quantity computed here by numpy from the closed form x[i](t) = exp(-i^2 t).
"""

from __future__ import annotations

import numpy as np
import pytest
from features_support import MODELS, at_end

import mphlang
from mphlang.compiler.flatten import flatten
from mphlang.lang.parser import parse

TOL = 1e-6  # the model runs at Tolerance = 1e-8; outputs are closed forms of the states


@pytest.fixture(scope="module")
def result():
    outcome = mphlang.load(MODELS / "ArrayBuiltins.mph").simulate()
    assert outcome.status == "success", outcome.message
    return outcome


def test_reductions_and_comprehensions_match_the_closed_form(result):
    v = np.arange(1, 5) ** 2.0
    x = np.exp(-v * result.t[-1])
    assert result["s"][-1] == pytest.approx(x.sum(), abs=TOL)
    assert result["p"][-1] == pytest.approx(4 * 9)
    assert result["mx"][-1] == pytest.approx((x * v).max(), abs=TOL)
    assert result["mn"][-1] == pytest.approx((x + np.arange(1, 5)).min(), abs=TOL)
    assert result["empty"][-1] == pytest.approx(0 + 1)
    assert at_end(result, "q", (4,)) == pytest.approx(2 * x, abs=TOL)
    assert at_end(result, "w", (4,)) == pytest.approx(x, abs=TOL)
    assert at_end(result, "c", (8,)) == pytest.approx(np.concatenate([x, v]), abs=TOL)


def test_matrix_built_ins_match_numpy(result):
    m = np.array([[0, -3, 2], [3, 0, -1], [-2, 1, 0]], float)  # skew({1, 2, 3})
    assert at_end(result, "d", (4, 4)) == pytest.approx(np.diag(np.arange(1, 5) ** 2.0))
    assert at_end(result, "o", (2, 3)) == pytest.approx(np.outer([1, 2], [3, 4, 5]))
    assert at_end(result, "y", (3,)) == pytest.approx(m @ [1, 0, 0])
    assert at_end(result, "t", (3, 3)) == pytest.approx(m.T)
    assert at_end(result, "sl", (2,)) == pytest.approx([4, 9])
    assert at_end(result, "col", (3,)) == pytest.approx(m[:, 0])
    assert at_end(result, "sub", (2, 3)) == pytest.approx(m[1:3, :])
    assert at_end(result, "mm", (3, 3)) == pytest.approx(2 * m @ m - 2 * m.T @ m)
    assert at_end(result, "vm", (3,)) == pytest.approx(np.array([1, 2, 3]) @ m)
    assert at_end(result, "toeplitz", (2, 3)) == pytest.approx(np.array([[i - j for i in (1, 2, 3)] for j in (1, 2)]))
    assert at_end(result, "lin", (5,)) == pytest.approx(np.linspace(0, 1, 5) + 1)
    assert at_end(result, "sym", (2, 2)) == pytest.approx(np.array([[1, 2], [2, 4]]))
    assert at_end(result, "arr", (2, 2)) == pytest.approx(np.array([[1, 2], [3, 4]]))


def test_fill_of_a_vector_logical_arrays_and_dimension_conversions(result):
    x = np.exp(-np.arange(1, 5) ** 2.0 * result.t[-1])
    assert at_end(result, "filled", (2, 4)) == pytest.approx(np.vstack([x, x]), abs=TOL)
    assert at_end(result, "fast", (4,)).tolist() == (x < 0.5).astype(float).tolist()
    assert not at_end(result, "both", (2, 4)).any()  # b and not b
    assert at_end(result, "mat", (2, 2)) == pytest.approx(np.array([[1, 2], [3, 4]]))
    assert at_end(result, "colv", (3, 1)) == pytest.approx(np.array([[1], [2], [3]]))
    assert at_end(result, "vec", (3,)) == pytest.approx([1, 2, 3])
    assert result["one"][-1] == pytest.approx(x[0], abs=TOL)


def _flat(text: str):
    return flatten(parse(text, "<arrays>"))


def test_a_multi_iterator_comprehension_nests_the_last_iterator_outermost():
    flat = _flat("""model T
  parameter Real a[2, 3] = {10*j + i for i in 1:3, j in 1:2};
end T;""")
    values = {name: float(v.binding) for name, v in flat.variables.items()}
    assert values["a[1,3]"] == 13 and values["a[2,1]"] == 21


def test_an_iterator_over_a_variable_vector_binds_its_elements():
    flat = _flat("""model T
  Real x[2] = {time, 2*time};
  Real y[2] = {3*e for e in x};
end T;""")
    texts = {eq.equation_text() for eq in flat.equations}
    assert "y[2] = 3*x[2]" in texts


def test_string_parameters_are_known_while_flattening():
    flat = _flat("""model T
  parameter String name = "pump";
  parameter String label = name + " 1";
  Real x = if label == "pump 1" then 1 else 2;
end T;""")
    assert flat.variables["label"].binding == "pump 1"
    assert any(eq.equation_text() == "x = 1" for eq in flat.equations)


def test_subscripted_package_constants():
    flat = flatten(parse("""package P
  constant Real K[3] = {1, 2, 3};
  constant Real M[2, 2] = [1, 2; 3, 4];
  model T
    Real y = K[2] + M[2, 1];
    Real z[2] = M[:, 2];
    Real w[2] = K[2:3];
  end T;
end P;""", "<arrays>"), "P.T")
    texts = {eq.equation_text() for eq in flat.equations}
    assert {"y = 5", "z[1] = 2", "z[2] = 4", "w[1] = 2", "w[2] = 3"} <= texts


def test_matrix_in_a_kept_function(tmp_path):
    path = tmp_path / "M.mph"
    path.write_text("""
model M
  function columnSum "the sum of matrix(v), summed in a loop so that it is kept"
    input Real v[:];
    output Real s = 0;
  protected
    Real m[size(v, 1), 1];
  algorithm
    m := matrix(v);
    for i in 1:size(v, 1) loop
      s := s + m[i, 1];
    end for;
  end columnSum;
  Real x(start = 1, fixed = true);
  Real s = columnSum({x, 2*x, 3*x});
equation
  der(x) = -x;
  annotation(experiment(StopTime = 1));
end M;
""")
    result = mphlang.load(path).simulate()
    assert result.status == "success", result.message
    assert result["s"][-1] == pytest.approx(6 * np.exp(-1), rel=1e-4)
