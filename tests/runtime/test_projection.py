"""`projection.AlgebraicProjection`: output points with the algebraic variables solved from F = 0."""

from __future__ import annotations

import numpy as np
import pytest
from runtime_problems import make_system

from mphlang.runtime.projection import AlgebraicProjection


def cube_root_system(calls=None):
    """x' = 1 - 0.1 (y^3 - exp(x)) and y^3 = exp(x): x' = 1 and y = exp(x/3) on the solution,
    x' depends on y off it. `calls` counts the Jacobian evaluations."""
    def residual(t, y, yp, p, u):
        return np.array([yp[0] - 1.0 + 0.1 * (y[1] ** 3 - np.exp(y[0])), y[1] ** 3 - np.exp(y[0])])

    def jacobian(t, y, yp, p, u):
        if calls is not None:
            calls.append(t)
        e, d = np.exp(y[0]), 3 * y[1] ** 2
        return np.array([[-0.1 * e, 0.1 * d], [-e, d]]), np.array([[1.0, 0.0], [0.0, 0.0]])

    return make_system(["x", "y"], [True, False], residual, jacobian, [0.0, 1.0], [1.0, 0.0])


def projection(system):
    return AlgebraicProjection(system, system.p, lambda t: np.zeros(0), lambda v: 1e-8 * np.abs(v) + 1e-10)


def test_far_interpolated_values_are_solved_and_the_state_kept():
    proj = projection(cube_root_system())
    y, yp = proj.point(0.0, np.array([3.0, 4.0]), np.array([0.3, 7.0]))  # y 48 % off, x' 70 %
    assert y[0] == 3.0  # the differential component stays as interpolated
    assert y[1] == pytest.approx(np.e, rel=1e-12)
    assert yp[0] == pytest.approx(1.0, rel=1e-12)  # x' solved too, from the consistent y
    assert yp[1] == 7.0  # y' of an algebraic component is not an unknown


def test_a_kept_factorization_refreshes_where_it_no_longer_fits():
    calls: list = []
    proj = projection(cube_root_system(calls))
    y = np.array([[0.0, 6.0], [1.1, 7.0]])  # dF/dy = 3 y^2 is 3.6 at the first point, 164 at the second
    solved, _ = proj.points(np.array([0.0, 1.0]), y, np.ones((2, 2)))
    np.testing.assert_allclose(solved[1], np.exp([0.0, 2.0]), rtol=1e-12)
    assert len(calls) >= 2  # the chord from the first point's matrix does not converge at the second


def test_newton_failure_keeps_the_interpolated_point():
    def residual(t, y, yp, p, u):  # y = sqrt(x) has no solution for x < 0
        return np.array([yp[0] - 1.0, y[1] ** 2 + y[0]])

    def jacobian(t, y, yp, p, u):
        return np.array([[0.0, 0.0], [1.0, 2 * y[1]]]), np.array([[1.0, 0.0], [0.0, 0.0]])

    proj = projection(make_system(["x", "y"], [True, False], residual, jacobian, [0.0, 1.0], [1.0, 0.0]))
    y, yp = proj.point(0.0, np.array([1.0, 0.5]), np.array([1.0, 0.0]))
    np.testing.assert_array_equal(y, [1.0, 0.5])
    np.testing.assert_array_equal(yp, [1.0, 0.0])
