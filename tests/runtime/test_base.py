"""The solver base: dense output, sparse LU path, counters, events, asserts, restart."""

from __future__ import annotations

import numpy as np
import pytest
from runtime_problems import (heat_exact, heat_system, lag_system, linear_ode, make_system, oscillator_exact,
                              oscillator_system)

from mphlang.runtime.base import locate_events
from mphlang.runtime.common import NewtonMatrix
from mphlang.runtime.simulate import simulate, solver_class
from mphlang.runtime.system import AssertInfo, EventIndicator, SparsityPattern

METHODS = ["bdf", "radau"]


@pytest.mark.parametrize("method", METHODS)
def test_dense_output_between_steps(method):
    system = oscillator_system()
    solver = solver_class(method)(system, 0.0, system.y0, system.yp0, 5.0, rtol=1e-8, atol=1e-10)
    worst_y = worst_yp = 0.0
    while solver.status == "running":
        assert solver.step() is None
        dense = solver.dense_output()
        t_mid = 0.5 * (dense.t_old + dense.t)
        y, yp = dense(t_mid)
        worst_y = max(worst_y, abs(y[0] - oscillator_exact(t_mid)))
        worst_yp = max(worst_yp, abs(yp[0] - y[1]))  # x' = v
        ys, _ = dense(np.array([dense.t_old, dense.t]))
        assert ys.shape == (2, 2) and np.allclose(ys[:, 1], solver.y, rtol=1e-12, atol=1e-14)
    assert solver.status == "finished" and solver.t == 5.0
    assert worst_y < 1e-6 and worst_yp < 1e-5
    with pytest.raises(RuntimeError):
        solver.step()


@pytest.mark.parametrize("method", METHODS)
def test_stiff_sparse_heat_equation(method):
    n = 200  # above DENSE_LIMIT: SuperLU path; eigenvalues down to -1.6e5
    r = simulate(heat_system(n), 0, 0.1, solver=method, rtol=1e-6, atol=1e-9, points=11)
    assert r.status == "success"
    u = np.vstack([r[f"u[{i}]"] for i in range(n)])
    assert np.max(np.abs(u - heat_exact(n, r.t))) < 1e-5
    assert r.stats["steps"] < 300  # an explicit method would need > 1e4 steps
    assert r.stats["njev"] >= 1 and r.stats["nlu"] >= 1 and r.stats["nfev"] > r.stats["steps"]


def test_newton_matrix_dense_and_sparse_agree():
    # duplicate entries are summed; the union of both patterns is used
    py = SparsityPattern(rows=np.array([0, 1, 1, 0]), cols=np.array([0, 1, 1, 1]), shape=(2, 2))
    pyp = SparsityPattern(rows=np.array([1]), cols=np.array([0]), shape=(2, 2))
    expected = np.array([[1.0, 4.0], [2.5j, 5.0]])
    for dense in (True, False):
        m = NewtonMatrix(py, pyp, 2, dense=dense)
        m.set_values(np.array([1.0, 2.0, 3.0, 4.0]), np.array([0.5]))
        a = m.matrix(5j)
        assert np.allclose(a if dense else a.toarray(), expected)
        assert np.allclose(m.matvec_yp(np.array([2.0, 7.0])), [0.0, 1.0])


def test_locate_events_illinois():
    g = lambda t: np.array([np.cos(t), t - 10.0, np.sin(t) - 0.5])  # noqa: E731
    events = locate_events(g, 0.0, 2.0, g(0.0), g(2.0))
    assert [k for _, k in events] == [2, 0]
    assert events[0][0] == pytest.approx(np.pi / 6, abs=1e-10)
    assert events[1][0] == pytest.approx(np.pi / 2, abs=1e-10)


@pytest.mark.parametrize("method", METHODS)
def test_events_are_located_on_dense_output(method):
    # undamped x'' = -9 x, x(0) = 1: x = cos 3t crosses zero at pi/6 + k pi/3
    system = linear_ode([[0, 1], [-9, 0]], [1.0, 0.0], names=["x", "v"])
    system.event_indicators = [EventIndicator("x < 0")]
    system.indicators = lambda t, y, yp, p, u: np.array([y[0]])
    r = simulate(system, 0, 3, solver=method, rtol=1e-9, atol=1e-12)
    times = [t for t, _ in r.events]
    expected = np.pi / 6 + np.pi / 3 * np.arange(3)
    assert r.stats["events"] == 3 and np.allclose(times, expected, atol=1e-7)
    assert all(label in ("x < 0 became true", "x < 0 became false") for _, label in r.events)


@pytest.mark.parametrize("method", METHODS)
def test_violated_assert_stops_with_its_message(method):
    system = lag_system()
    system.asserts = [AssertInfo("y must stay below 0.5", "lag.mph:4:3")]
    system.assert_values = lambda t, y, yp, p, u: np.array([0.5 - y[0]])
    r = simulate(system, 0, 2, solver=method)
    crossing = -0.5 * np.log(1 - 0.25)  # y = 2 (1 - exp(-t / 0.5)) reaches 0.5
    assert r.status == "failed" and "y must stay below 0.5 (lag.mph:4:3)" in r.message
    # the violation is narrowed on the dense output: its time to the accuracy of the solution
    assert r.t_reached == pytest.approx(crossing, abs=1e-5) and r.t[-1] <= r.t_reached


@pytest.mark.parametrize("method", METHODS)
def test_reset_restarts_from_a_new_state(method):
    system = lag_system()
    u = lambda t: np.array([1.0])  # noqa: E731
    solver = solver_class(method)(system, 0.0, [0.0], [4.0], 2.0, rtol=1e-8, atol=1e-10, u=u)
    while solver.t < 1.0:
        solver.step()
    t_restart = solver.t
    solver.reset(t_restart, np.array([0.0]), np.array([4.0]))  # y back to 0 (an event), y' consistent
    while solver.status == "running":
        solver.step()
    assert solver.y[0] == pytest.approx(2 * (1 - np.exp(-(2.0 - t_restart) / 0.5)), abs=1e-6)


def test_unknown_names_and_solver_are_errors():
    with pytest.raises(KeyError, match="unknown parameter"):
        simulate(lag_system(), params={"nope": 1.0})
    with pytest.raises(KeyError, match="unknown input"):
        simulate(lag_system(), inputs={"nope": 1.0})
    with pytest.raises(ValueError, match="unknown solver"):
        simulate(lag_system(), solver="euler")


def test_system_without_unknowns_still_gives_outputs():
    from runtime_problems import make_system

    system = make_system([], [], lambda t, y, yp, p, u: np.zeros(0), lambda t, y, yp, p, u: (np.zeros((0, 0)),
                         np.zeros((0, 0))), [], [], param_names=["a"], p=[2.0], output_names=["s"],
                         outputs=lambda t, y, yp, p, u: np.array([p[0] * np.sin(t)]))
    r = simulate(system, 0, 1, points=5)
    assert r.status == "success" and np.allclose(r["s"], 2 * np.sin(r.t))


@pytest.mark.parametrize("method", METHODS)
def test_sparse_dae_with_zero_diagonal(method):
    from runtime_problems import heat_flux_system

    n = 100  # 201 unknowns: SuperLU with threshold pivoting; the diagonal of dF/dy is nearly all 0
    system = heat_flux_system(n)
    assert np.count_nonzero(system.jac_y_pattern.rows == system.jac_y_pattern.cols) <= 3
    r = simulate(system, 0, 0.1, solver=method, rtol=1e-6, atol=1e-9, points=11)
    assert r.status == "success", r.message
    u = np.vstack([r[f"u[{i}]"] for i in range(n)])
    assert np.max(np.abs(u - heat_exact(n, r.t))) < 1e-5
    # the algebraic fluxes are consistent from the start: q_1 = (0 - u_1) / dx
    assert r["q[0]"][0] == pytest.approx(-np.sin(np.pi / (n + 1)) * (n + 1), rel=1e-9)


@pytest.mark.parametrize("method", METHODS)
def test_zero_nominal_is_treated_as_one(method):
    system = oscillator_system()
    system.nominal = np.array([0.0, 1.0])
    r = simulate(system, 0, 2, solver=method, rtol=1e-8, atol=1e-10)
    assert r.status == "success" and compute_error_max(r["x"], oscillator_exact(r.t)) < 1e-6


def compute_error_max(a, b):
    return float(np.max(np.abs(a - b)))


def test_bdf_dense_output_few_and_many_times_agree():
    # up to SCALAR_TIMES times the weights are computed in floats, above with numpy: same values
    from mphlang.runtime.bdf import SCALAR_TIMES

    system = oscillator_system()
    solver = solver_class("bdf")(system, 0.0, system.y0, system.yp0, 5.0, rtol=1e-8, atol=1e-10)
    for _ in range(40):
        assert solver.step() is None
    dense = solver.dense_output()
    many = np.linspace(dense.t_old, dense.t, SCALAR_TIMES + 7)
    y_many, yp_many = dense(many)
    for j in (0, 3, len(many) - 1):
        y_one, yp_one = dense(many[j])
        np.testing.assert_allclose(y_one, y_many[:, j], rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(yp_one, yp_many[:, j], rtol=1e-12, atol=1e-14)
    np.testing.assert_allclose(y_many[:, -1], solver.y, rtol=1e-12)


def test_locate_events_prefilter_keeps_the_zero_cases():
    def g(t):
        return np.array([1.0, t - 0.5])

    assert locate_events(g, 0.0, 1.0, np.array([1.0, 2.0]), np.array([1.0, 3.0])) == []
    # becoming exactly 0 counts as a crossing; a component that stays at 0 does not
    found = locate_events(lambda t: np.array([0.0, 1.0 - t]), 0.0, 1.0, np.array([0.0, 1.0]),
                          np.array([0.0, 0.0]))
    assert [k for _, k in found] == [1]
    found = locate_events(g, 0.0, 1.0, np.array([1.0, -0.5]), np.array([1.0, 0.5]))
    assert len(found) == 1 and abs(found[0][0] - 0.5) < 1e-10


@pytest.mark.parametrize("method", METHODS)
def test_failure_names_the_unknown_newton_could_not_settle(method):
    """x' = 1, w = 2 x, z^2 = 1 - x: the branch z = sqrt(1 - x) ends at x = 1 (t = 1), where
    the algebraic equation loses its solution; the failure names z, not just a step size."""
    def residual(t, y, yp, p, u):
        x, w, z = y
        return np.array([yp[0] - 1, w - 2 * x, z ** 2 + x - 1])

    def jacobian(t, y, yp, p, u):
        return np.array([[0, 0, 0], [-2, 1, 0], [1, 0, 2 * y[2]]]), np.diag([1.0, 0, 0])

    system = make_system(["x", "w", "z"], [True, False, False], residual, jacobian, [0, 0, 1], [1, 2, -0.5])
    r = simulate(system, 0, 2, solver=method, rtol=1e-6, atol=1e-8)
    assert r.status == "failed" and r.t[-1] == pytest.approx(1.0, abs=0.01)  # the last output point
    assert "Newton's corrections did not converge" in r.message and "the largest in `z`" in r.message


@pytest.mark.parametrize("full_newton_after", [2, 100])
def test_bdf_step_falls_back_to_full_newton_when_the_algebraic_part_is_far_off(monkeypatch, full_newton_after):
    """x' = -x, z^3 + z = 2 + x from z = 10 (x = 0, so z = 1): the algebraic equation's mismatch
    does not shrink with h, and Newton with the Jacobian of z = 10 (slope 301 against 4 at the
    solution) contracts too slowly at any step size. The full-Newton fallback converges in one
    step; without it (FULL_NEWTON_AFTER = 100) the step fails."""
    from mphlang.runtime import bdf

    def residual(t, y, yp, p, u):
        return np.array([yp[0] + y[0], y[1] ** 3 + y[1] - 2 - y[0]])

    def jacobian(t, y, yp, p, u):
        return np.array([[1, 0], [-1, 3 * y[1] ** 2 + 1]]), np.diag([1.0, 0])

    monkeypatch.setattr(bdf, "FULL_NEWTON_AFTER", full_newton_after)
    system = make_system(["x", "z"], [True, False], residual, jacobian, [0, 10.0], [0, 0])
    solver = bdf.BDF(system, 0.0, system.y0, system.yp0, 1.0, rtol=1e-6, atol=1e-8)
    message = solver.step()
    if full_newton_after == 2:
        assert message is None and solver.y[1] == pytest.approx(1.0, abs=1e-7)
    else:
        assert "Newton iteration failed repeatedly" in message and "`z`" in message
