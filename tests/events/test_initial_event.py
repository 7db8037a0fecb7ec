"""`initial()` in `when` conditions: the branches act at the initial event, after initialization."""

import numpy as np
import pytest
from event_support import SOLVERS, fixture, last_value


@pytest.mark.parametrize("solver", SOLVERS)
def test_when_initial_assigns_and_reinitialises(solver):
    result = fixture("InitialEvent.mph").simulate(solver=solver)
    assert result.status == "success", result.message
    t = np.asarray(result.t)
    np.testing.assert_allclose(result["x"], 2 * np.exp(-t), rtol=1e-6)  # reinit(x, 2) at t = 0
    np.testing.assert_array_equal(result["xd"], 5.0)
    np.testing.assert_array_equal(result["x0"], 1.0)  # the value before the reinit
    np.testing.assert_array_equal(result["count"], 1.0)  # fired once, not again at later events
    np.testing.assert_array_equal(result["above"], 0.0)  # true from the start: no rising edge


@pytest.mark.parametrize("solver", SOLVERS)
def test_elsewhen_after_initial_branch(solver):
    result = fixture("InitialEvent.mph").simulate(solver=solver)
    assert last_value(result, "which", 0.0) == 1
    assert last_value(result, "which", np.log(2) - 0.01) == 1
    assert last_value(result, "which", np.log(2) + 0.01) == 2
    crossings = [t for t, cause in result.events if "x < 1" in cause]
    np.testing.assert_allclose(crossings, [np.log(2)], atol=1e-7)


def test_terminate_at_the_initial_event():
    result = fixture("InitialTerminate.mph").simulate()
    assert result.status == "terminated"
    assert "nothing to simulate" in result.message and result.t_reached == 0.0
    np.testing.assert_array_equal(result.t, [0.0])
    assert result["x"][0] == 1.0
