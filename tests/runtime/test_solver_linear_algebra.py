"""The sparse Newton-matrix LU with an ordering chosen once (`SparseOrdering`) against dense solves."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp

from mphlang.runtime.common import NewtonMatrix, SingularMatrixError, SparseOrdering
from mphlang.runtime.simulate import simulate
from mphlang.runtime.system import SparsityPattern

BENCHMARK = Path(__file__).resolve().parents[2] / "benchmarks" / "solver_overhead.py"


def newton_matrix(dfdy: sp.coo_matrix, dfdyp: sp.coo_matrix) -> NewtonMatrix:
    n = dfdy.shape[0]
    m = NewtonMatrix(SparsityPattern(dfdy.row, dfdy.col, (n, n)), SparsityPattern(dfdyp.row, dfdyp.col, (n, n)),
                     n, dense=False)
    m.set_values(dfdy.data, dfdyp.data)
    return m


def shuffled_chain(n: int, seed: int) -> tuple[sp.coo_matrix, sp.coo_matrix]:
    """A banded diagonally dominant matrix with its rows shuffled: a zero diagonal, as the compiler's
    residual rows are in no relation to the variable order; dF/dy' a shuffled diagonal."""
    rng = np.random.default_rng(seed)
    band = sp.diags([rng.uniform(-1, 1, n - 1), rng.uniform(4, 5, n), rng.uniform(-1, 1, n - 1)], [-1, 0, 1])
    rows = rng.permutation(n)
    return (sp.csr_matrix(band)[rows].tocoo(),
            sp.csr_matrix(sp.diags(rng.uniform(0.5, 2, n)))[rows].tocoo())


@pytest.mark.parametrize("c", [3.0, 2.0 - 5.0j])
def test_solves_match_dense_on_a_matrix_with_zero_diagonal(c):
    n = 300
    dfdy, dfdyp = shuffled_chain(n, seed=4)
    m = newton_matrix(dfdy, dfdyp)
    a = dfdy.toarray() + c * dfdyp.toarray()
    assert np.count_nonzero(np.diag(a)) < n // 10
    b = np.random.default_rng(5).standard_normal(n)
    x = m.solve(m.factor(c), b)
    np.testing.assert_allclose(x, np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)
    # the rows were matched to a zero-free diagonal, so the symmetric ordering applies
    assert m.ordering.symmetric


def test_ordering_is_chosen_once_and_reused_for_other_values():
    n = 200
    dfdy, dfdyp = shuffled_chain(n, seed=8)
    m = newton_matrix(dfdy, dfdyp)
    m.factor(10.0)
    ordering = m.ordering
    rng = np.random.default_rng(9)
    b = rng.standard_normal(n)
    for c in (1e-3, 1e4, 7.0 + 3.0j):
        new_y, new_yp = dfdy.data * rng.uniform(0.5, 1.5, dfdy.nnz), dfdyp.data * rng.uniform(0.5, 1.5, dfdyp.nnz)
        m.set_values(new_y, new_yp)
        a = sp.coo_matrix((new_y, (dfdy.row, dfdy.col)), (n, n)).toarray() + c * sp.coo_matrix(
            (new_yp, (dfdyp.row, dfdyp.col)), (n, n)).toarray()
        x = m.solve(m.factor(c), b)
        assert m.ordering is ordering
        assert np.linalg.norm(a @ x - b) <= 1e-11 * np.linalg.norm(b)


def test_structurally_singular_matrix_raises_and_small_diagonals_pivot_off_it():
    # rows 0 and 1 have entries in column 0 only: no perfect matching, no LU
    a = sp.csc_matrix(np.array([[1.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.0, 5.0, 6.0]]))
    with pytest.raises(SingularMatrixError):
        SparseOrdering.choose(a)
    # a matrix that is structurally fine but numerically needs off-diagonal pivots
    b = sp.csc_matrix(np.array([[1e-12, 1.0, 0.0], [1.0, 1e-12, 1.0], [0.0, 1.0, 2.0]]))
    ordering = SparseOrdering.choose(b)
    data = b.data.copy()
    x = ordering.solve(ordering.factor(data), np.array([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(b.toarray() @ x, [1.0, 2.0, 3.0], atol=1e-12)


def test_non_finite_newton_matrix_is_singular():
    dfdy, dfdyp = shuffled_chain(160, seed=1)
    dfdy.data[3] = np.nan
    with pytest.raises(SingularMatrixError):
        newton_matrix(dfdy, dfdyp).factor(1.0)


@pytest.fixture(scope="module")
def overhead():
    spec = importlib.util.spec_from_file_location("solver_overhead", BENCHMARK)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_benchmark_dae_is_the_hand_coded_ode(overhead):
    n = 9
    system = overhead.mass_chain_dae(n)
    ode = overhead.mass_chain(n)
    y = np.random.default_rng(2).standard_normal(2 * n)
    f = ode.f(0.0, y)
    np.testing.assert_allclose(system.residual(0.0, y, f, system.p, None), 0.0, atol=1e-10)
    dfdy, dfdyp = system.jac_matrices(0.0, y, f, system.p, None)
    mass = np.diag(dfdyp.toarray())
    np.testing.assert_allclose(-dfdy.toarray() / mass[:, None], ode.matrix.toarray(), atol=1e-10)


@pytest.mark.parametrize("method", ["bdf", "radau"])
def test_sparse_mass_chain_matches_the_exact_solution(overhead, method):
    # n = 2N = 200 > DENSE_LIMIT: the SuperLU path with the fixed ordering
    n = 100
    grid = np.linspace(0.0, 2.0, 21)
    system = overhead.mass_chain_dae(n)
    result = simulate(system, 0.0, 2.0, solver=method, rtol=1e-6, atol=1e-8, points=len(grid))
    reference = overhead.reference_positions(n, grid)
    assert result.status == "success"
    assert overhead.relative_error(result.trajectories[:n], reference) < 2e-5


def test_subnormal_solution_components_are_flushed_to_zero():
    # a diagonal system whose exact solution has components of 1e-300 and 1e-310 (subnormal)
    n = 160
    diag = np.full(n, 1.0)
    dfdy = sp.diags(diag).tocoo()
    dfdyp = sp.diags(np.zeros(n)).tocoo()
    for dense in (True, False):
        m = NewtonMatrix(SparsityPattern(dfdy.row, dfdy.col, (n, n)), SparsityPattern(dfdyp.row, dfdyp.col, (n, n)),
                         n, dense=dense)
        m.set_values(dfdy.data, dfdyp.data)
        b = np.ones(n)
        b[3], b[4], b[5] = 1e-310, -1e-300, 1e-280
        x = m.solve(m.factor(1.0), b)
        assert x[3] == 0.0 and x[4] == 0.0 and x[5] == pytest.approx(1e-280) and x[0] == pytest.approx(1.0)
        xc = m.solve(m.factor(1.0 + 1.0j), b * (1.0 + 1e-305j))  # dF/dy' = 0: the matrix is I
        assert xc[0] == 1.0 and xc[5] == pytest.approx(1e-280) and xc[3] == 0.0


def test_radau_dense_output_is_its_cubic_and_increments_agree():
    from mphlang.runtime.radau import RadauDenseOutput

    rng = np.random.default_rng(3)
    y_old, q = rng.standard_normal(5), rng.standard_normal((3, 5))
    dense = RadauDenseOutput(1.0, 1.5, y_old, q)
    times = np.array([1.0, 1.2, 1.5, 1.8])
    s = (times - 1.0) / 0.5
    expected_y = y_old[:, None] + np.outer(q[0], s) + np.outer(q[1], s ** 2) + np.outer(q[2], s ** 3)
    expected_yp = (np.outer(q[0], np.ones_like(s)) + np.outer(2 * q[1], s) + np.outer(3 * q[2], s ** 2)) / 0.5
    y, yp = dense(times)
    np.testing.assert_allclose(y, expected_y, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(yp, expected_yp, rtol=1e-13, atol=1e-13)
    y_mid, yp_mid = dense(1.2)
    np.testing.assert_allclose(y_mid, expected_y[:, 1], rtol=1e-13)
    assert y_mid.shape == yp_mid.shape == (5,)
    y_ref = rng.standard_normal(5)
    np.testing.assert_allclose(dense.increments(times, y_ref), (expected_y - y_ref[:, None]).T, rtol=1e-12, atol=1e-12)
