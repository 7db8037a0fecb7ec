"""optimize recovers the known optimum of the damped oscillator released from rest.

For x'' + 2 zeta w x' + w^2 x = 0 from x(0) = x0 the integral of x^2 over t >= 0 is
x0^2 (1 + 4 zeta^2) / (4 zeta w), minimal at zeta = 1/2 exactly: d = 2 zeta w m = 10 N.s/m for
the example's m = 1 kg, c = 100 N/m. Runs to 2.5 s (the tail at the optimum is exp(-25)).
The searches run 50-100 simulations each: slow on a loaded machine.
"""

from __future__ import annotations

import pytest

from mphlang import ModelUsageError

OBJECTIVE = "integral(mass.s^2)"
BOUNDS = {"springDamper.d": (0.5, 60.0)}
RUN = {"stop": 2.5, "points": 251, "rtol": 1e-8}
SMALL = {"maxiter": 4, "popsize": 6, "polish": 1}


pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def de_nm(oscillator):
    return oscillator.optimize(OBJECTIVE, BOUNDS, method="de+nm", seed=7, options=SMALL, workers=1,
                               progress=False, **RUN)


def test_de_then_nelder_mead_finds_the_optimum(de_nm):
    assert de_nm.success, de_nm.message
    assert de_nm.x["springDamper.d"] == pytest.approx(10.0, rel=1e-3)
    assert de_nm.fun == pytest.approx(0.01 * 2 / 20, rel=1e-4)
    assert set(de_nm.history["phase"]) == {"de", "nm1"}
    assert len(de_nm.history) == de_nm.nfev


def test_seeded_runs_reproduce_exactly(oscillator, de_nm):
    again = oscillator.optimize(OBJECTIVE, BOUNDS, method="de+nm", seed=7, options=SMALL, workers=2,
                                progress=False, **RUN)
    assert again.x == de_nm.x
    assert list(again.history["springDamper.d"]) == list(de_nm.history["springDamper.d"])


def test_gradient_method_with_exact_sensitivities(oscillator):
    result = oscillator.optimize(OBJECTIVE, BOUNDS, method="gradient", options={"x0": [30.0]}, progress=False,
                                 **RUN)
    assert result.success, result.message
    assert result.x["springDamper.d"] == pytest.approx(10.0, rel=1e-3)
    assert result.nfev < 40  # a handful of sensitivity runs, not a population


def test_constraint_penalties():
    from mphlang.runtime.analysis.optimize import Constraint, Evaluator

    upper, band = Constraint("c0", upper=3.0, weight=10.0), Constraint("c1", lower=1.0, upper=2.0)
    assert upper.penalty(2.0) == 0 and upper.penalty(3.5) == pytest.approx(2.5)
    assert band.penalty(0.5) == pytest.approx(0.25) and band.penalty(1.5) == 0
    evaluator = Evaluator(["k"], __import__("numpy").array([[0.0, 1.0]]), None, [upper, band])
    record = {"objective": 1.0, "constraint0": 4.0, "constraint1": 1.5, "status": "success"}
    assert evaluator.total(record) == pytest.approx(1.0 + 10.0)
    assert evaluator.total({**record, "status": "failed"}) >= 1e20


def test_history_and_convergence_plot(de_nm, tmp_path):
    from mphlang.analyses import plot_convergence

    plot_convergence(de_nm, tmp_path / "c.png")
    assert (tmp_path / "c.png").stat().st_size > 1000


@pytest.mark.parametrize("params, message", [
    ({"springDamper.d": (10.0, 1.0)}, "lower bound 10 is above the upper bound 1"),
    ({"springDamper.x": (1.0, 2.0)}, "no parameter `springDamper.x`"),
])
def test_bad_bounds_and_names(oscillator, params, message):
    with pytest.raises(ModelUsageError, match=message):
        oscillator.optimize(OBJECTIVE, params, progress=False)
