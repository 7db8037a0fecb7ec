"""Output points are consistent: y' and algebraics solved from F = 0 with the states held
(runtime/projection.py), so relations between them hold to round-off even with long steps."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import mphlang

CASES = Path(__file__).resolve().parents[1] / "compiler" / "models" / "ExplicitCases.mph"
SOLVERS = ["bdf", "radau"]


def _load(name):
    return mphlang.load(str(CASES), f"ExplicitCases.{name}")


@pytest.mark.parametrize("solver", SOLVERS)
def test_derivative_outputs_satisfy_the_equations_at_every_output_time(solver):
    model = _load("Accelerated")
    assert model.system.consistent_linear  # F is linear in (x', v') with a constant matrix
    r = model.simulate(stop=5, solver=solver, rtol=1e-4, points=501)  # long steps, many output points
    np.testing.assert_allclose(r["a"], -4 * r["x"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(r["x"], np.cos(2 * r.t), rtol=0, atol=5e-3)


@pytest.mark.parametrize("solver", SOLVERS)
def test_an_implicit_algebraic_is_solved_at_output_times(solver):
    model = _load("Nonlinear")
    assert not model.system.consistent_linear
    r = model.simulate(stop=3, solver=solver, rtol=1e-4, points=301)
    # Newton stops at updates of 1e-3 of the error weights (rtol*|z| + atol ~ 1e-4): the relation
    # holds to ~1e-7 and better, where the interpolated z is off by ~1e-5
    np.testing.assert_allclose(r["z"] + 0.1 * np.sin(r["z"]), r["x"], rtol=0, atol=1e-7)
