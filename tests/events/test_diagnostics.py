"""Runs that stop early: chattering, terminate(), failed asserts; each keeps the results so far."""

import numpy as np
import pytest
from event_support import SOLVERS, fixture


@pytest.mark.parametrize("solver", SOLVERS)
def test_chattering_ends_with_the_diagnosis(solver):
    result = fixture("Chattering.mph").simulate(solver=solver)
    assert result.status == "failed"
    message = result.message
    assert message.startswith("error[ER010]: chattering or Zeno behaviour at t=1")
    assert "0 < x" in message and "Chattering.mph:7:3" in message  # the relation and its source line
    assert "hint: add hysteresis" in message and "noEvent" in message
    # x reaches the switching surface at t = 1 and is stopped right there, not after a long grind
    assert 1.0 <= result.t_reached < 1.001
    t, x = np.asarray(result.t), np.asarray(result["x"])
    np.testing.assert_allclose(x[t <= 1.0], 1.0 - t[t <= 1.0], atol=1e-6)
    assert result.stats["events"] >= 49


@pytest.mark.parametrize("solver", SOLVERS)
def test_terminate_ends_cleanly_with_its_message(solver):
    result = fixture("Terminate.mph").simulate(solver=solver)
    assert result.status == "terminated"
    assert result.message == "terminate at t=2: tank level below 0.5"
    assert result.t_reached == pytest.approx(2.0, rel=1e-12)
    t, level = np.asarray(result.t), np.asarray(result["level"])
    assert t[-1] <= result.t_reached and len(t) > 10
    np.testing.assert_allclose(level, 1 - 0.25 * t, atol=1e-9)
    assert len(result.events) == 1 and result.events[0][0] == pytest.approx(2.0, rel=1e-12)
    assert result.events[0][1].startswith("level < 0.5 became true at ")
    assert result.events[0][1].endswith("Terminate.mph:8:3")


@pytest.mark.parametrize("solver", SOLVERS)
def test_failed_assert_stops_with_message_time_and_source_line(solver):
    result = fixture("AssertFail.mph").simulate(solver=solver)
    assert result.status == "failed"
    prefix = "error[ER003]: assertion failed at t="
    assert result.message.startswith(prefix)
    assert ": x exceeds its limit 4 (" in result.message and result.message.endswith("AssertFail.mph:6:3)")
    reported = float(result.message[len(prefix):].split(":")[0])
    # x = exp(t) passes 4 at t = log 4; the violation is narrowed on the dense output
    assert reported == pytest.approx(np.log(4.0), rel=1e-7)
    assert result.t_reached == pytest.approx(np.log(4.0), rel=1e-7)
    t, x = np.asarray(result.t), np.asarray(result["x"])
    assert t[-1] <= result.t_reached and np.all(x <= 4.0 + 1e-6)
    np.testing.assert_allclose(x, np.exp(t), rtol=1e-6)


@pytest.mark.parametrize("solver", SOLVERS)
def test_a_when_clause_that_cannot_be_evaluated_fails_the_run_at_its_line(solver):
    result = fixture("WhenDivision.mph").simulate(solver=solver)
    assert result.status == "failed"
    assert result.message.startswith("error[ER013]: the `when` clause at ")
    assert "WhenDivision.mph:11:3" in result.message and "t=0.25" in result.message
    assert "division by zero" in result.message
    t, x = np.asarray(result.t), np.asarray(result["x"])
    assert t[-1] <= 0.25 + 1e-12 and len(t) > 20
    np.testing.assert_allclose(x, t, atol=1e-9)


@pytest.mark.parametrize("interval, shown", [(0.0, "0"), (1e-300, "1e-300"), (float("inf"), "inf")])
def test_a_sample_interval_that_cannot_be_scheduled_fails_before_the_run_at_the_sample(interval, shown):
    model = fixture("SampleEvery.mph")
    assert model.simulate().status == "success"
    result = model.simulate(params={"Ts": interval})
    assert result.status == "failed" and result.t_reached == 0.0
    assert result.message.startswith(f"error[ER014]: the interval of sample(0, Ts) is {shown}; it must be finite "
                                     "and above the time resolution 1e-12")
    assert "SampleEvery.mph:9:3" in result.message
