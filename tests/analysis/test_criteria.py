"""The criteria vocabulary: values against closed forms, gradients against finite differences, errors."""

from __future__ import annotations

import numpy as np
import pytest

import mphlang.criteria as criteria
from mphlang.runtime.result import SimulationResult

T = np.linspace(0.0, 2.0, 4001)


def _result(x: np.ndarray) -> SimulationResult:
    return SimulationResult(t=T, names=["x"], trajectories=x[None, :], trajectory_names=["x"],
                            param_names=[], params=np.zeros(0))


class _Source:
    """A result with a gradient: x(t; a) = 1 - exp(-a t) at a = 2, dx/da = t exp(-a t)."""

    def __init__(self, a: float):
        self.t, self.n_params = T, 1
        self.x = 1 - np.exp(-a * T)
        self.dx = (T * np.exp(-a * T))[:, None]

    def __getitem__(self, name):
        return self.x

    def gradient(self, name):
        return self.dx


@pytest.mark.parametrize("text, exact", [
    ("integral(x^2, 0, 1)", 1 / 3),                   # x = t
    ("mean(x)", 1.0),
    ("rms(x, 0, 1)", np.sqrt(1 / 3)),
    ("max(x) - min(x)", 2.0),
    ("final(x) / at(x, 0.5)", 4.0),
    ("initial(x) + 3", 3.0),
    ("max(abs(x - 1), 0.5, 1.5)", 0.5),
])
def test_values_of_a_ramp(text, exact):
    assert criteria.parse(text)(_result(T.copy())) == pytest.approx(exact, rel=1e-6)


def test_overshoot_and_settling_time_of_a_second_order_step():
    """1 - exp(-zeta w t)(cos(wd t) + ...) with zeta = 0.5: overshoot exp(-pi zeta/sqrt(1-zeta^2))."""
    zeta, w = 0.5, 20.0
    wd = w * np.sqrt(1 - zeta ** 2)
    x = 1 - np.exp(-zeta * w * T) * (np.cos(wd * T) + zeta / np.sqrt(1 - zeta ** 2) * np.sin(wd * T))
    result = _result(x)
    assert criteria.overshoot("x")(result) == pytest.approx(100 * np.exp(-np.pi * zeta / np.sqrt(1 - zeta ** 2)),
                                                            rel=1e-4)
    settle = criteria.parse("settling_time(x, 0.02)")(result)
    outside = np.abs(x - x[-1]) > 0.02 * abs(x[-1] - x[0])
    assert T[np.flatnonzero(outside)[-1]] <= settle <= T[np.flatnonzero(outside)[-1] + 1]


@pytest.mark.parametrize("text", ["integral(x^2)", "rms(x, 0.2, 1.5)", "max(x) / final(x)", "at(x, 0.3)",
                                  "mean(sqrt(x + 1))", "settling_time(x)", "overshoot(x)"])
def test_gradients_equal_differences(text):
    item = criteria.parse(text)
    value, grad = item.value_and_gradient(_Source(2.0))
    h = 1e-6
    fd = (item(_Source(2.0 + h)) - item(_Source(2.0 - h))) / (2 * h)
    assert value == pytest.approx(item(_Source(2.0)))
    assert grad[0] == pytest.approx(fd, rel=1e-4, abs=1e-9)


def test_functions_combine_into_criteria():
    ratio = criteria.maximum("x") / criteria.final("x") + 1
    assert ratio(_result(T.copy())) == pytest.approx(2.0)
    assert criteria.rms("x", 0, 1).text == "rms(x, 0.0, 1.0)"


@pytest.mark.parametrize("text, message", [
    ("max(x", "expected `)`"),
    ("maxx(x)", "did you mean `max`"),
    ("x + 1", "is a signal, not a number"),
    ("max(x, 2, 1)", "t0 < t1"),
    ("max(x, y)", "must be numbers"),
    ("max(max(x))", "needs a signal"),
    ("3 $ 4", "unexpected `$` at column 3"),
])
def test_bad_criteria_are_located(text, message):
    with pytest.raises(criteria.CriterionError, match=message.replace("(", r"\(").replace(")", r"\)").replace("$", r"\$")):
        criteria.parse(text)


def test_a_missing_variable_names_a_close_one():
    with pytest.raises(criteria.CriterionError, match="no variable `c.vv`.*did you mean `c.v`"):
        criteria.parse("max(c.vv)").check(["c.v", "l.i"])


def test_a_failed_run_has_nan_criteria():
    result = _result(T.copy())
    result.status = "failed"
    assert np.isnan(criteria.evaluate_all({"m": criteria.parse("max(x)")}, result)["m"])
