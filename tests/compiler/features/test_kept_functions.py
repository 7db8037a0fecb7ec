"""User functions kept as generated code, end to end (MLS chapter 12).

Each model of models/KeptFunctions.mph is compiled once; its variables are closed forms of
x(t) = exp(-t), computed here with numpy. The Jacobian entries of kept calls come from
finite differences (or the `derivative` annotation) and the index-reduced constraint from
the annotation: both are checked against the exact derivative.
"""

from __future__ import annotations

import numpy as np
import pytest
from features_support import MODELS, at_end, simulate

import mphlang
from mphlang.runtime.functions import FunctionError, KeptFunction

TOL = 1e-6  # the models run at Tolerance = 1e-8


@pytest.fixture(scope="module")
def arrays():
    return simulate("KeptFunctions", "Arrays")


def test_loops_while_return_and_array_results_match_the_closed_form(arrays):
    x = np.exp(-arrays.t[-1])
    assert arrays["x"][-1] == pytest.approx(x, abs=TOL)
    assert arrays["p"][-1] == pytest.approx(1 + 2 * x + 3 * x * x, abs=TOL)
    assert at_end(arrays, "w", (3,)) == pytest.approx([2 * x, 8 * x, 18 * x], abs=TOL)
    assert at_end(arrays, "r", (2,)) == pytest.approx([x * np.cos(1), x * np.sin(1)], abs=TOL)


def test_multi_output_calls_in_equations_and_statements(arrays):
    x = np.exp(-arrays.t[-1])
    assert (arrays["lo"][-1], arrays["hi"][-1]) == pytest.approx((-x, 2 * x), abs=TOL)
    assert arrays["s"][-1] == pytest.approx(4 * x, abs=TOL)


def test_the_derivative_annotation_drives_index_reduction():
    result = simulate("KeptFunctions", "Constraint")
    t = result.t
    assert result["v"] == pytest.approx(-2 * np.exp(-2 * t), abs=1e-5)
    assert result["y"] == pytest.approx(result["x"] ** 2, abs=1e-9)  # the constraint holds exactly


def test_a_kept_function_gives_a_size_while_flattening_and_a_parameter_at_run_time():
    result = simulate("KeptFunctions", "Sizes")
    assert result["n"][-1] == 4 and result["g"][-1] == pytest.approx(4.5)
    assert at_end(result, "x", (4,)) == pytest.approx(np.exp(-4.5 * np.arange(1, 5)), abs=1e-7)


def test_the_model_text_shows_the_calls():
    flat = mphlang.load(MODELS / "KeptFunctions.mph", "KeptFunctions.Arrays").flat
    assert "KeptFunctions.horner" in flat.functions and "KeptFunctions.extremes" in flat.functions
    texts = {eq.equation_text() for eq in flat.equations}
    assert "hi = KeptFunctions.extremes(x, 2*x, -x)[2]" in texts


def _square_loop(x):
    return (x * x,)


def _square_derivative(x, dx):
    return (2 * x * dx,)


def test_partials_by_differences_and_by_the_derivative_function_agree():
    by_differences = KeptFunction("sq", _square_loop, [()], ["Real"], [()])
    derivative = KeptFunction("sq_der", _square_derivative, [(), ()], ["Real", "Real"], [()])
    exact = KeptFunction("sq", _square_loop, [()], ["Real"], [()], derivative=derivative)
    assert exact.partial(0, (0,), 1.5) == 3.0
    assert by_differences.partial(0, (0,), 1.5) == pytest.approx(3.0, rel=1e-8)
    assert by_differences.partial(0, (0, 0), 1.5) == pytest.approx(2.0, rel=1e-5)
    assert exact.partial(0, (0, 0), 1.5) == pytest.approx(2.0, rel=1e-6)  # differences of the exact first


def test_an_integer_input_has_no_derivative_and_a_failure_is_a_function_error():
    def body(v, n):
        if n > 2:
            raise IndexError("index 3 is out of bounds")
        return (v[n - 1],)
    kept = KeptFunction("pick", body, [(2,), ()], ["Real", "Integer"], [()])
    assert kept(0, 5.0, 7.0, 2.0) == 7.0
    assert kept.partial(0, (2,), 5.0, 7.0, 2.0) == 0.0
    with pytest.raises(FunctionError, match="pick"):
        kept(0, 5.0, 7.0, 3.0)


def test_a_multi_output_call_in_a_when_equation():
    from mphlang.compiler.flatten import flatten
    from mphlang.lang.parser import parse

    flat = flatten(parse("""model W
  function qr
    input Real a;
    input Real b;
    output Real q;
    output Real r;
  algorithm
    q := floor(a/b);
    r := a - q*b;
  end qr;
  discrete Real q, r;
equation
  when sample(0.25, 0.5) then
    (q, r) = qr(10*time, 3);
  end when;
end W;""", "<when>"))
    (_, actions), = flat.whens[0].branches
    assert [(a.target, str(a.value)) for a in actions] == [
        ("q", "floor((10/3)*time)"), ("r", "10*time - 3*floor((10/3)*time)")]
