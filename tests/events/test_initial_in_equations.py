"""`initial()` in equations: true in the initialization problem, false from the initial event on.

The recorded point at t0 is the one after the initial event (the right limit), so there the
equations already use their `else` branches; the initial equations that read a variable defined
with `if initial()` show the value it had during the initialization.
"""

import csv

import numpy as np
import pytest
from event_support import FIXTURES, SOLVERS, fixture


@pytest.mark.parametrize("solver", SOLVERS)
def test_initial_selects_the_branch_of_the_initialization(solver):
    result = fixture("InitialInEquations.mph").simulate(solver=solver)
    assert result.status == "success", result.message
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["x"], 2 * np.exp(-t), rtol=1e-6)
    np.testing.assert_allclose(result["y"], result["x"], rtol=1e-12)  # else branch from t0 on
    np.testing.assert_allclose(result["z"], 1.0, rtol=1e-10)  # initial equation z = y saw y = 1
    np.testing.assert_allclose(result["w"], 3.0, rtol=1e-12)
    np.testing.assert_allclose(result["v"], 3 * t, atol=1e-7)  # der(v) = 3 after the initialization
    np.testing.assert_allclose(result["s"], 0.0, atol=1e-10)  # s = w + v with w = 0, v = 0 at init


@pytest.mark.parametrize("solver", SOLVERS)
def test_initial_in_state_and_implicit_equations(solver):
    result = fixture("InitialImplicit.mph").simulate(solver=solver)
    assert result.status == "success", result.message
    t = np.asarray(result.t)
    x, y = np.asarray(result["x"]), np.asarray(result["y"])
    np.testing.assert_allclose(x, 2 * np.exp(-t), rtol=1e-6)
    np.testing.assert_allclose(result["q"], 1.0, rtol=1e-10)  # der(x) = 0 during initialization
    np.testing.assert_allclose(result["m"], 2.0, rtol=1e-8)  # y + y^3 = 10 during initialization
    np.testing.assert_allclose(y + y ** 3, x, rtol=1e-8)  # y + y^3 = x from t0 on
    assert y[0] == pytest.approx(1.0, rel=1e-8)  # re-settled at the initial event: 1 + 1 = x(0)
    expected_r = np.where(t > 0.5 - 1e-9, 1.0, 0.0)  # the output at the event instant shows the value after it
    np.testing.assert_array_equal(result["r"], expected_r)


def test_initial_in_equations_through_the_cli(mph, tmp_path):
    out = tmp_path / "out.csv"
    run = mph("simulate", FIXTURES / "InitialInEquations.mph", "--stop", "1", "-o", out)
    assert run.returncode == 0, run.stderr
    with out.open() as handle:
        rows = list(csv.DictReader(handle))
    t = np.array([float(row["time"]) for row in rows])
    assert t[-1] == pytest.approx(1.0)
    np.testing.assert_allclose([float(row["z"]) for row in rows], 1.0, rtol=1e-10)
    np.testing.assert_allclose([float(row["y"]) for row in rows], 2 * np.exp(-t), rtol=1e-5)
