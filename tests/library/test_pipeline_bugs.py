"""The reproductions of tests/library/models/PipelineBugs.mph, asserting the correct results.

Each reproduced a pipeline bug that held library tests back (gated by
library_support.PIPELINE_BUGS until it was fixed); they now guard against its return.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from library_support import TEST_MODELS, SKIP_REASON, load, pipeline_available, series, simulate, times

pytestmark = pytest.mark.skipif(not pipeline_available(), reason=SKIP_REASON)

FILE = "PipelineBugs.mph"


def test_algebraic_variable_at_output_times():
    r = simulate(FILE, "PipelineBugs.AlgebraicInterpolation", stop=5)
    np.testing.assert_allclose(series(r, "y"), np.exp(times(r)), rtol=1e-6)


@pytest.mark.parametrize("solver", ["bdf", "radau"])
def test_algebraic_loop_at_output_times(solver):
    """y + 0.1 sin(y) = exp(t) stays an unknown of the DAE (no explicit solution); x = t is exactly
    linear, so the steps are long and the interpolant of y is far off inside them (1.6 % with BDF)."""
    r = load(str(TEST_MODELS / FILE), "PipelineBugs.AlgebraicLoop").simulate(stop=4, solver=solver)
    assert r.status == "success"
    exact = [brentq(lambda y, e: y + 0.1 * np.sin(y) - e, 0.0, 100.0, args=(np.exp(t),), xtol=1e-14)
             for t in times(r)]
    np.testing.assert_allclose(series(r, "y"), exact, rtol=1e-7)


def test_relation_flips_at_every_crossing():
    r = simulate(FILE, "PipelineBugs.RelationAtCrossing", stop=2)
    x, y = series(r, "x"), series(r, "y")
    assert np.array_equal(y > 0.5, x > 0.123)


@pytest.mark.parametrize("c", [0.0, -0.3])
def test_relation_from_its_threshold_at_the_start(c):
    """x starts on the threshold c = 0 (the indicator is exactly 0 there, and used to never cross)."""
    r = simulate(FILE, "PipelineBugs.RelationAtCrossing", stop=2, params={"c": c})
    x, y = series(r, "x"), series(r, "y")
    assert np.array_equal(y > 0.5, x > c)


def test_an_indicator_resting_on_zero_makes_no_events():
    r = simulate(FILE, "PipelineBugs.RelationAtRest", stop=10)
    assert r.status == "success" and not r.events
    assert np.all(series(r, "y") == 0)


@pytest.mark.parametrize("solver", ["bdf", "radau"])
@pytest.mark.parametrize(("c", "rtol"), [(-0.5, 1e-6), (0.2, 1e-6), (0.6, 1e-6), (0.7, 1e-4)])
def test_relation_of_an_algebraic_variable_flips_at_every_crossing(solver, c, rtol):
    """Located on the interpolated z the event point was on the new side, and back on the old one once
    z was recomputed there; the relation then kept its old value for half a period. (With rtol = 1e-4
    the event point must be consistent to far better than the tolerance.)"""
    model = load(str(TEST_MODELS / FILE), "PipelineBugs.RelationOfAlgebraic")
    r = model.simulate(stop=2, solver=solver, params={"c": c}, rtol=rtol)
    assert r.status == "success"
    z, y = series(r, "z"), series(r, "y")
    assert np.array_equal(y > 0.5, z > c)
    assert len(r.events) == 4


def test_reinitialization_with_tiny_derivative_coefficients():
    r = simulate(FILE, "PipelineBugs.StiffReinit", stop=1)
    np.testing.assert_allclose(series(r, "q"), 1e-11 * series(r, "dp"), rtol=1e-6)
