"""Consistent initialization: derivatives and algebraic variables from F = 0 and initial equations."""

from __future__ import annotations

import numpy as np
import pytest
from runtime_problems import loop_system, make_system, rlc_system, robertson_system

from mphlang.runtime.initialization import InitializationError, initialize
from mphlang.runtime.system import SparsityPattern


def test_rlc_finds_algebraics_and_derivatives():
    system = rlc_system()
    system.y0 = np.array([0.5, 0.2, 0.0, 0.0])  # states fixed, algebraics wrong
    y, yp = initialize(system, 0.0)
    r, l, c, v = system.p
    assert y[2] == pytest.approx(r * 0.5) and y[3] == pytest.approx(v - 0.5 - 0.2)
    assert yp[0] == pytest.approx((v - 0.5 - 0.2) / l) and yp[1] == pytest.approx(0.5 / c)
    assert yp[2] == 0 and yp[3] == 0
    np.testing.assert_allclose(system.residual(0, y, yp, system.p, []), 0, atol=1e-12)


def test_nonlinear_loop_from_a_poor_start():
    system = loop_system(2.0)
    system.y0 = np.array([2.0, 50.0, -30.0])
    y, yp = initialize(system, 0.0)
    np.testing.assert_allclose(y, [2.0, 2.0 / 1.2, 2.0 / 3], rtol=1e-10)
    assert yp[0] == pytest.approx(-2.0 / 1.2)


def test_robertson_algebraic_component():
    system = robertson_system()
    system.y0 = np.array([1.0, 0.0, 0.7])
    y, yp = initialize(system, 0.0)
    assert y[2] == pytest.approx(0.0, abs=1e-14) and yp[0] == pytest.approx(-0.04)


def test_damped_newton_where_plain_newton_diverges():
    # 0 = atan(10 (z - 1)): plain Newton from z = 3 overshoots and diverges; the line search does not
    def residual(t, y, yp, p, u):
        return np.array([yp[0] + y[0], np.arctan(10 * (y[1] - 1))])

    def jacobian(t, y, yp, p, u):
        return np.array([[1, 0], [0, 10 / (1 + 100 * (y[1] - 1) ** 2)]]), np.diag([1.0, 0])

    system = make_system(["x", "z"], [True, False], residual, jacobian, [1.0, 3.0], [0, 0])
    y, yp = initialize(system, 0.0)
    assert y[1] == pytest.approx(1.0) and yp[0] == pytest.approx(-1.0)


def test_homotopy_follows_the_path_to_the_root():
    from mphlang.runtime.initialization import homotopy

    def fun(x):
        return np.array([np.arctan(10 * (x[0] - 1)) + 0.1 * x[1], x[1] ** 3 + x[1] - 2 - x[0]])

    def jac(x):
        import scipy.sparse as sp

        return sp.csc_matrix([[10 / (1 + 100 * (x[0] - 1) ** 2), 0.1], [-1, 3 * x[1] ** 2 + 1]])

    x, ok = homotopy(fun, jac, np.array([5.0, -3.0]), np.full(2, 1e-12))
    assert ok and np.allclose(fun(x), 0, atol=1e-10)


def test_initial_equation_replaces_a_fixed_start():
    # x not fixed; the initial equation x' = 0 (steady state) gives x = u / k
    def residual(t, y, yp, p, u):
        return np.array([yp[0] + p[0] * y[0] - 3.0])

    def jacobian(t, y, yp, p, u):
        return np.array([[p[0]]]), np.array([[1.0]])

    system = make_system(["x"], [True], residual, jacobian, [0.0], [0.0], fixed=[False], param_names=["k"],
                         p=[2.0])
    pattern = SparsityPattern(rows=np.array([0]), cols=np.array([0]), shape=(1, 1))
    system.init_residual = lambda t, y, yp, p, u: np.array([yp[0]])
    system.init_jacobian = lambda t, y, yp, p, u: (np.array([0.0]), np.array([1.0]))
    system.init_y_pattern = system.init_yp_pattern = pattern
    y, yp = initialize(system, 0.0)
    assert y[0] == pytest.approx(1.5) and yp[0] == pytest.approx(0.0, abs=1e-12)


def test_failure_names_the_worst_residual():
    # 0 = z^2 + 1 has no real solution
    def residual(t, y, yp, p, u):
        return np.array([yp[0] - y[0], y[1] ** 2 + 1])

    def jacobian(t, y, yp, p, u):
        return np.array([[-1, 0], [0, 2 * y[1]]]), np.diag([1.0, 0])

    system = make_system(["x", "z"], [True, False], residual, jacobian, [1.0, 0.5], [1.0, 0])
    system.equation_descriptions = ["der(x) = x", "z^2 + 1 = 0  (m.mph:3:5)"]
    with pytest.raises(InitializationError, match=r"ER001.*z\^2 \+ 1 = 0") as info:
        initialize(system, 0.0)
    assert info.value.worst[0][0].startswith("z^2 + 1") and info.value.worst[0][1] >= 1.0


def test_failed_initialization_is_a_failed_result():
    from mphlang.runtime.simulate import simulate

    def residual(t, y, yp, p, u):
        return np.array([yp[0] - y[0], y[1] ** 2 + 1])

    def jacobian(t, y, yp, p, u):
        return np.array([[-1, 0], [0, 2 * y[1]]]), np.diag([1.0, 0])

    system = make_system(["x", "z"], [True, False], residual, jacobian, [1.0, 0.5], [1.0, 0])
    r = simulate(system, 0, 1)
    assert r.status == "failed" and "residual 1 (row of z)" in r.message and r.t_reached == 0


def test_overdetermined_start_is_checked():
    # x fixed at 1 and also required by an initial equation: consistent if they agree, an error if not
    def residual(t, y, yp, p, u):
        return np.array([yp[0] + y[0]])

    def jacobian(t, y, yp, p, u):
        return np.array([[1.0]]), np.array([[1.0]])

    pattern = SparsityPattern(rows=np.array([0]), cols=np.array([0]), shape=(1, 1))
    for x_required, consistent in ((1.0, True), (2.0, False)):
        system = make_system(["x"], [True], residual, jacobian, [1.0], [0.0])
        system.init_residual = lambda t, y, yp, p, u, c=x_required: np.array([y[0] - c])
        system.init_jacobian = lambda t, y, yp, p, u: (np.array([1.0]), np.array([0.0]))
        system.init_y_pattern = system.init_yp_pattern = pattern
        if consistent:
            y, yp = initialize(system, 0.0)
            assert yp[0] == pytest.approx(-1.0)
        else:
            with pytest.raises(InitializationError, match="initial equation 0"):
                initialize(system, 0.0)


def test_blt_blocks_in_dependency_order():
    import scipy.sparse as sp

    from mphlang.runtime.initialization import blt_blocks

    # rows: r0(x2, x3), r1(x0), r2(x0, x1, x2), r3(x1, x2): x0 from r1 first, then the loop
    # {x1, x2} from r2 and r3, then x3 from r0
    pattern = sp.csr_matrix(np.array([[0, 0, 1, 1], [1, 0, 0, 0], [1, 1, 1, 0], [0, 1, 1, 0]], float))
    blocks = blt_blocks(pattern)
    assert [sorted(rows.tolist()) for rows, _ in blocks] == [[1], [2, 3], [0]]
    assert [sorted(cols.tolist()) for _, cols in blocks] == [[0], [1, 2], [3]]
    singular = sp.csr_matrix(np.array([[1, 0], [1, 0]], float))
    assert blt_blocks(singular) is None


def log_chain_system():
    """x' = -x (x fixed at 1); z1 = 9 + x; z2 = log(z1 - 9.5): the start z1 = 0 puts log out of its domain."""
    def residual(t, y, yp, p, u):
        x, z1, z2 = y
        return np.array([yp[0] + x, z1 - 9 - x, z2 - np.log(z1 - 9.5)])

    def jacobian(t, y, yp, p, u):
        x, z1, z2 = y
        dfdy = np.array([[1.0, 0, 0], [-1.0, 1, 0], [0, -1 / (z1 - 9.5), 1]])
        return dfdy, np.diag([1.0, 0, 0])

    structure = ([[1, 0, 0], [1, 1, 0], [0, 1, 1]], np.diag([1, 0, 0]))
    return make_system(["x", "z1", "z2"], [True, False, False], residual, jacobian, [1.0, 0.0, 0.0],
                       [0, 0, 0], structure=structure)


def test_blocks_solve_what_whole_newton_cannot():
    # whole-system Newton and homotopy start from a non-finite residual; along the BLT, z1 is
    # solved first and the log block then starts inside its domain
    y, yp = initialize(log_chain_system(), 0.0)
    np.testing.assert_allclose(y, [1.0, 10.0, np.log(0.5)], rtol=1e-12)
    assert yp[0] == pytest.approx(-1.0)


def test_failure_names_the_block_its_equations_and_unknowns():
    def residual(t, y, yp, p, u):
        return np.array([yp[0] - y[0], y[1] - 2 * y[0], y[2] ** 2 + y[1]])

    def jacobian(t, y, yp, p, u):
        return np.array([[-1, 0, 0], [-2, 1, 0], [0, 1, 2 * y[2]]]), np.diag([1.0, 0, 0])

    structure = ([[1, 0, 0], [1, 1, 0], [0, 1, 1]], np.diag([1, 0, 0]))
    system = make_system(["x", "z", "w"], [True, False, False], residual, jacobian, [1.0, 0.0, 0.5], [0, 0, 0],
                         structure=structure)
    system.equation_descriptions = ["der(x) = x", "z = 2*x", "w^2 + z = 0  (m.mph:4:3)"]
    with pytest.raises(InitializationError) as info:
        initialize(system, 0.0)
    text = str(info.value)
    assert "block of 1 equation(s) that failed: w^2 + z = 0  (m.mph:4:3) (residual" in text
    assert "its unknowns: w" in text


def stiff_exponential_system(simplified: bool):
    """x' = -x; 0 = homotopy(exp(20 z) - exp(20), z - 1): the actual branch, or the simplified one."""
    calls = []

    def residual(t, y, yp, p, u):
        calls.append(t)
        g = y[1] - 1 if simplified else np.exp(20 * y[1]) - np.exp(20.0)
        return np.array([yp[0] + y[0], g])

    def jacobian(t, y, yp, p, u):
        dg = 1.0 if simplified else 20 * np.exp(20 * y[1])
        return np.array([[1.0, 0], [0, dg]]), np.diag([1.0, 0])

    structure = (np.eye(2), np.diag([1, 0]))
    system = make_system(["x", "z"], [True, False], residual, jacobian, [1.0, -1.0], [0, 0], structure=structure)
    return system, calls


def test_homotopy_operator_continues_from_the_simplified_system():
    from mphlang.runtime.initialization import InitProblem, damped_newton

    actual, _ = stiff_exponential_system(False)
    problem = InitProblem(actual, 0.0, actual.p, np.zeros(0))
    _, ok = damped_newton(problem.residual, problem.jacobian, problem.start(), np.full(2, 1e-10))
    assert not ok  # Newton's first step overflows exp and the line search gives up
    simplified, calls = stiff_exponential_system(True)
    y, yp = initialize(actual, 0.0, simplified=simplified)
    assert calls  # the continuation started from the simplified problem
    assert y[1] == pytest.approx(1.0, abs=1e-12) and yp[0] == pytest.approx(-1.0)
    other, _ = stiff_exponential_system(True)
    other.names = ["x", "w"]
    with pytest.raises(ValueError, match="names"):
        initialize(actual, 0.0, simplified=other)


def test_simulate_passes_the_simplified_system_to_initialization():
    from mphlang.runtime.simulate import simulate

    actual, _ = stiff_exponential_system(False)
    simplified, calls = stiff_exponential_system(True)
    r = simulate(actual, 0, 1, simplified=simplified, rtol=1e-8, atol=1e-10)
    assert r.status == "success", r.message
    assert calls and np.max(np.abs(r["z"] - 1.0)) < 1e-10
    assert abs(r.final("x") - np.exp(-1.0)) < 1e-6


def test_tiny_derivative_coefficients_are_not_dropped():
    # two hydraulic chambers V/beta p' = flow (V/beta = 6.7e-14) joined by q = G (p1 - p2): the
    # y' columns are 1e-13 of the others, which a rank decision on the unscaled Jacobian drops
    # (it then stops at a least-squares point: q = 6.7e-7 instead of 1e-6, p' ~ 1e-20)
    c, g, q_in = 8e-5 / 1.2e9, 1e-11, 2e-6

    def residual(t, y, yp, p, u):
        p1, p2, q, dp = y
        return np.array([c * yp[0] - (q_in - q), c * yp[1] - q, q - g * dp, dp - (p1 - p2)])

    def jacobian(t, y, yp, p, u):
        dfdy = np.array([[0, 0, 1, 0], [0, 0, -1, 0], [0, 0, 1, -g], [-1, 1, 0, 1.0]])
        return dfdy, np.diag([c, c, 0, 0])

    system = make_system(["p1", "p2", "q", "dp"], [True, True, False, False], residual, jacobian,
                         [2e5, 1e5, 0, 0], [0, 0, 0, 0])
    y, yp = initialize(system, 0.0)
    np.testing.assert_allclose(y, [2e5, 1e5, 1e-6, 1e5], rtol=1e-12)
    np.testing.assert_allclose(yp[:2], [(q_in - 1e-6) / c, 1e-6 / c], rtol=1e-10)
