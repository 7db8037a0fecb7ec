"""Time events: a Step source and `sample` are scheduled and hit exactly, without root finding."""

import numpy as np
import pytest
from event_support import SOLVERS, example, fixture

import mphlang


@pytest.mark.parametrize("solver", SOLVERS)
def test_step_source_switches_at_its_start_time_to_the_last_bit(solver):
    result = fixture("StepFilter.mph").simulate(solver=solver)
    assert result.status == "success", result.message
    assert [t for t, _ in result.events] == [0.3]  # exactly, not to a tolerance
    assert "time < step.startTime" in result.events[0][1]
    assert result.stats["time_events"] == 1 and result.stats["state_events"] == 0
    t, y = np.asarray(result.t), np.asarray(result["y"])
    before = t < 0.3
    np.testing.assert_array_equal(y[before], 0.0)  # the left limit: the step is not seen before 0.3
    after = t > 0.3
    np.testing.assert_allclose(y[after], 1 - np.exp(-(t[after] - 0.3) / 0.1), atol=1e-7)


def sampled_pi_reference(stop: float, period=0.1, tau=0.5, gain=2.0, ti=0.4, setpoint=1.0):
    """(sample instants, held outputs u_k, plant outputs x_k) of SampledPI by the exact recurrence."""
    count = int(round(stop / period))
    x, integral, held = 0.0, 0.0, 0.0
    instants, outputs, states = [], [], []
    for k in range(1, count + 1):
        x = held + (x - held) * np.exp(-period / tau)  # exact plant response over one period
        integral += period * (setpoint - x)
        held = gain * ((setpoint - x) + integral / ti)
        instants.append(k * period)
        outputs.append(held)
        states.append(x)
    return np.array(instants), np.array(outputs), np.array(states)


@pytest.mark.parametrize("solver", SOLVERS)
def test_sampled_pi_output_is_piecewise_constant_between_samples(solver):
    result = example("events/SampledPI.mph").simulate(solver=solver)
    assert result.status == "success", result.message
    instants, outputs, states = sampled_pi_reference(3.0)
    events = np.array([t for t, _ in result.events])
    np.testing.assert_allclose(events, instants, rtol=4e-16, atol=0)  # k*T to the rounding of k*T
    assert all("sample(0, T)" in d and "SampledPI.mph:16:3" in d for _, d in result.events)
    t, u, x = np.asarray(result.t), np.asarray(result["u"]), np.asarray(result["x"])
    # between two sample instants u is exactly constant and equals the controller's output
    bounds = np.concatenate([[0.0], events])  # the last sample is at the stop time, 3
    held = np.concatenate([[0.0], outputs])
    for lo, hi, value in zip(bounds[:-1], bounds[1:], held[:-1]):
        inside = (t > lo * (1 + 1e-12)) & (t < hi * (1 - 1e-12))
        assert inside.any()
        np.testing.assert_array_equal(u[inside], u[inside][0])
        assert u[inside][0] == pytest.approx(value, rel=1e-7, abs=1e-9)
    # the plant between samples: x at the grid points against the exact exponential
    k = np.clip(np.searchsorted(events, t, side="right"), 0, len(events))
    start_x = np.concatenate([[0.0], states])[k]
    start_t = np.concatenate([[0.0], instants])[k]
    exact = held[k] + (start_x - held[k]) * np.exp(-(t - start_t) / 0.5)
    np.testing.assert_allclose(x, exact, atol=1e-7)


@pytest.mark.parametrize("condition", ["time > 0.5", "late"])
def test_a_when_clause_on_a_relation_of_time_fires_at_its_instant(tmp_path, condition):
    """`when time > 0.5` is false at 0.5 itself and true right after: at the time event the condition
    takes its right limit, so the clause fires there (it never fired: the counter stayed at 3)."""
    path = tmp_path / "Late.mph"
    path.write_text("model Late\n  Integer f(start = 3, fixed = true);\n  Boolean late = time > 0.5;\n"
                    f"equation\n  when {condition} then\n    f = 1;\n  end when;\n"
                    "  annotation(experiment(StopTime = 1, Interval = 0.01));\nend Late;\n")
    result = mphlang.load(path).simulate()
    assert result.status == "success"
    t, f = np.asarray(result.t), np.asarray(result["f"])
    np.testing.assert_array_equal(f[t < 0.5 - 1e-9], 3)
    np.testing.assert_array_equal(f[t > 0.5 + 1e-9], 1)
    assert [round(e[0], 12) for e in result.events] == [0.5]
