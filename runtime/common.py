"""Numeric kernels shared by the DAE solvers: norms, LU back ends, the Newton-matrix assembler.

Everything here is a pure function or a small class over numpy arrays; the
solvers in `bdf.py` and `radau.py` call these in their inner loops, so they
avoid per-call allocation where it is cheap to do so.
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg as la
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from scipy.sparse.csgraph import maximum_bipartite_matching

EPS = np.finfo(float).eps  # machine epsilon
DENSE_LIMIT = 150  # systems up to this size use dense LAPACK LU, larger ones SuperLU
SPARSE_DENSITY = 0.1  # a Newton matrix with at most this fraction of nonzeros counts as sparse
SPARSE_ORDERING = "COLAMD"  # column ordering; MMD on A^T+A cost 40x more per factorization on compiled models


class SingularMatrixError(ArithmeticError):
    """The Newton matrix could not be factorized (exactly singular or not finite)."""


def wrms_norm(v: np.ndarray, inv_scale: np.ndarray) -> float:
    """Weighted root-mean-square norm sqrt(mean((v_i * inv_scale_i)^2)) of a real v (any shape,
    inv_scale broadcast against it)."""
    w = v * inv_scale
    if w.ndim != 1:
        w = w.ravel()
    if w.size == 0:
        return 0.0
    return math.sqrt(w.dot(w) / w.size)


def error_scale(y: np.ndarray, rtol: float, atol_vec: np.ndarray) -> np.ndarray:
    """Error weight denominators rtol*|y_i| + atol_i (atol_i = atol * nominal_i)."""
    return rtol * np.abs(y) + atol_vec


def dense_lu(a: np.ndarray):
    """LU factorization of a dense matrix by LAPACK getrf (no wrapper overhead in the inner loop).

    Raises SingularMatrixError if `a` is singular or not finite.
    """
    if not np.all(np.isfinite(a)):
        raise SingularMatrixError("Newton matrix has non-finite entries")
    getrf, getrs = la.get_lapack_funcs(("getrf", "getrs"), (a,))
    lu, piv, info = getrf(a, overwrite_a=True)
    if info != 0:
        raise SingularMatrixError("Newton matrix is singular")
    return lu, piv, getrs


def dense_solve(factorization, b: np.ndarray) -> np.ndarray:
    """Solve with a `dense_lu` factorization."""
    lu, piv, getrs = factorization
    x, _ = getrs(lu, piv, b)
    return x


def sparse_lu(a: sp.csc_matrix):
    """SuperLU factorization of a CSC matrix; raises SingularMatrixError if singular.

    COLAMD ordering with SuperLU's default partial pivoting, computed on every call: for
    one-off solves (consistent initialization). The solvers' Newton matrices, factorized
    many times in one pattern, go through `NewtonMatrix.factor` and `SparseOrdering` instead.
    (Minimum degree on A^T + A of the compiled mass chain, n = 13,000, with its zero
    diagonal, took 215 ms per factorization against 6 ms with COLAMD.)
    """
    if not np.all(np.isfinite(a.data)):
        raise SingularMatrixError("Newton matrix has non-finite entries")
    try:
        return spla.splu(a, permc_spec=SPARSE_ORDERING)
    except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
        raise SingularMatrixError(str(exc)) from exc


def sparse_solve(lu, b: np.ndarray) -> np.ndarray:
    """Solve with a `sparse_lu` factorization."""
    return lu.solve(b)


TINY = 1e-290  # magnitudes below this are flushed to 0 in Newton corrections (see `flush_subnormal`)


def flush_subnormal(x: np.ndarray) -> np.ndarray:
    """x with the components of magnitude below TINY set to 0 (in place; real and imaginary parts apart).

    Far down a chain the solution of a step is exponentially small (a wave that has not
    arrived: 1e-310 at the 900th of 1000 masses); subnormal numbers make every numpy
    operation on the vectors that hold them 30-60x slower, and a 2000-unknown Newton solve
    with a few hundred of them cost as much as the factorization. 1e-290 is far below any
    error weight, so the flush changes no accepted result.
    """
    for part in ((x.real, x.imag) if x.dtype.kind == "c" else (x,)):
        part[np.abs(part) < TINY] = 0.0
    return x


class NewtonMatrix:
    """Assembles and factorizes dF/dy + c*dF/dy' for any scalar c (real or complex) in one fixed pattern.

    The union of the two sparsity patterns is computed once, in CSC order;
    each Jacobian evaluation is scattered into it with `np.bincount` (which
    also sums duplicate entries), so forming the matrix for a new c is one
    vector operation. `dense` selects LAPACK LU (small n) over SuperLU.
    `factor(c)` and `solve(lu, b)` are the LU the solvers use: on the sparse
    path the fill-reducing ordering is chosen once, at the first factorization
    (`SparseOrdering`), and every later matrix is the same permuted CSC
    structure with new data.
    """

    def __init__(self, jac_y_pattern, jac_yp_pattern, n: int, dense: bool | None = None,
                 sparse_above: int = DENSE_LIMIT):
        """`dense=None` chooses: LAPACK for n <= DENSE_LIMIT, but SuperLU already above
        `sparse_above` when at most SPARSE_DENSITY of the matrix can be nonzero."""
        self.n = n
        rows = np.concatenate([jac_y_pattern.rows, jac_yp_pattern.rows]).astype(np.int64)
        cols = np.concatenate([jac_y_pattern.cols, jac_yp_pattern.cols]).astype(np.int64)
        keys, inverse = np.unique(cols * max(n, 1) + rows, return_inverse=True)
        self.rows = keys % max(n, 1)
        self.cols = keys // max(n, 1)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(self.cols, minlength=n))])
        ny = len(jac_y_pattern.rows)
        self._to_union_y = inverse[:ny]
        self._to_union_yp = inverse[ny:]
        self.nnz = len(keys)
        if dense is None:
            dense = n <= DENSE_LIMIT and (n <= sparse_above or self.nnz > SPARSE_DENSITY * n * n)
        self.dense = dense
        self.dfdy = np.zeros(self.nnz)
        self.dfdyp = np.zeros(self.nnz)
        self._dfdyp_csc = np.zeros((n, n)) if self.dense else sp.csc_matrix((n, n))
        """dF/dy' for `matvec_yp`: dense when the LU is dense, else CSC."""
        self.ordering: SparseOrdering | None = None
        """The sparse LU's ordering, chosen at the first `factor` (None before, and on the dense path)."""

    def set_values(self, jy: np.ndarray, jyp: np.ndarray) -> None:
        """Store the values of dF/dy and dF/dy' (in their own patterns) on the union pattern."""
        self.dfdy = np.bincount(self._to_union_y, weights=np.asarray(jy, float), minlength=self.nnz)
        self.dfdyp = np.bincount(self._to_union_yp, weights=np.asarray(jyp, float), minlength=self.nnz)
        if self.dense:  # a dense product is cheaper than scipy.sparse's dispatch at these sizes
            self._dfdyp_csc = np.zeros((self.n, self.n))
            self._dfdyp_csc[self.rows, self.cols] = self.dfdyp
        else:
            self._dfdyp_csc = sp.csc_matrix((self.dfdyp, self.rows, self.indptr), shape=(self.n, self.n))

    def matrix(self, c: complex, which: str = "both"):
        """dF/dy + c dF/dy' (dense ndarray or CSC matrix); `which='yp'` gives dF/dy' alone."""
        data = self.dfdyp * c if which == "yp" else self.dfdy + c * self.dfdyp
        if self.dense:
            a = np.zeros((self.n, self.n), dtype=data.dtype)
            a[self.rows, self.cols] = data
            return a
        return sp.csc_matrix((data, self.rows, self.indptr), shape=(self.n, self.n))

    def factor(self, c: complex):
        """LU of dF/dy + c dF/dy' for `solve`; raises SingularMatrixError if singular or not finite."""
        if self.dense:
            return dense_lu(self.matrix(c))
        data = self.dfdy + c * self.dfdyp
        if not np.all(np.isfinite(data)):
            raise SingularMatrixError("Newton matrix has non-finite entries")
        if self.ordering is None:
            self.ordering = SparseOrdering.choose(self.matrix(c))
        return self.ordering.factor(data)

    def solve(self, lu, b: np.ndarray) -> np.ndarray:
        """x with (dF/dy + c dF/dy') x = b, for a factorization from `factor`; subnormal x_i set to 0."""
        x = dense_solve(lu, b) if self.dense else self.ordering.solve(lu, b)
        return flush_subnormal(x)

    def matvec_yp(self, v: np.ndarray) -> np.ndarray:
        """dF/dy' times v, without forming a matrix."""
        return self._dfdyp_csc @ v


SYMMETRIC_PIVOT_THRESHOLD = 0.1  # a diagonal pivot is kept while >= this times its column's largest entry
SYMMETRIC_FILL_ALLOWANCE = 2.0  # the symmetric ordering is taken unless its L+U has this much more fill


class SparseOrdering:
    """Row and column permutations of one CSC pattern, fixed for every later factorization.

    SuperLU computes its column ordering on every call, although the Newton
    matrix keeps its pattern for the whole run. Here it is chosen once, on the
    first matrix A, between two candidates:

    - symmetric: the rows permuted by a maximum matching so that the diagonal
      is zero-free (a maximum transversal, as MC64 / SuperLU_DIST do; the
      compiler's residual rows are in no relation to the variable order), then
      minimum degree on B^T + B with diagonal pivots preferred (SuperLU's
      SymmetricMode, threshold SYMMETRIC_PIVOT_THRESHOLD);
    - COLAMD with partial pivoting (SuperLU's default), for any pattern.

    The symmetric one is taken unless its L+U has SYMMETRIC_FILL_ALLOWANCE
    times more nonzeros. With pivots kept on the diagonal the supernodes are
    larger and the solves, which dominate BDF and Radau, 3-5x faster (mass
    chain: hand-written 2N at N = 1000, 22 us against 112 us; compiled 13N at
    N = 1000, 135 us against 397 us, with less fill and cheaper factorizations).
    Minimum degree on the unmatched compiled matrix, with its zero diagonal,
    took 0.4 s; after the matching, 8 ms.
    The candidate's whole pivot sequence (its row pivots as well as its column
    order) is kept: every later matrix is permuted to put those pivots on the
    diagonal, by one gather of its data into a CSC structure built once, and
    SuperLU factorizes it in the natural order, still free to pivot off the
    diagonal where a pivot fell below the threshold for the new values. Keeping
    the column order alone let SuperLU choose other row pivots: on the compiled
    RC ladder, 5.6x the fill and a 10x slower factorization.
    """

    def __init__(self, row_new: np.ndarray, col_new: np.ndarray, symmetric: bool, pattern: sp.csc_matrix):
        n = pattern.shape[0]
        self.row_new = row_new  # B[row_new[i], col_new[j]] = A[i, j]
        self.col_new = col_new
        self.symmetric = symmetric
        coo = pattern.tocoo()
        new_rows, new_cols = row_new[coo.row], col_new[coo.col]
        self.data_order = np.lexsort((new_rows, new_cols))  # A's data -> CSC order of B
        self.indices = new_rows[self.data_order].astype(np.intc)
        self.indptr = np.concatenate([[0], np.cumsum(np.bincount(new_cols, minlength=n))]).astype(np.intc)
        self.n = n
        self.threshold = SYMMETRIC_PIVOT_THRESHOLD

    @classmethod
    def choose(cls, a: sp.csc_matrix) -> "SparseOrdering":
        """The better of the two candidate orderings for `a` (see the class docstring)."""
        a = sp.csc_matrix(a)
        a.sum_duplicates()
        candidates = []  # (fill, symmetric, row_new, col_new)
        match = _diagonal_matching(a)
        if match is not None:
            matched = sp.csc_matrix((a.data, match[a.indices], a.indptr), shape=a.shape)
            matched.sort_indices()
            lu = _superlu_ordered(matched, True)
            if lu is not None:
                candidates.append((lu.L.nnz + lu.U.nnz, True, *_pivot_order(lu, match)))
        lu = _superlu_ordered(a, False)
        if lu is not None:
            candidates.append((lu.L.nnz + lu.U.nnz, False, *_pivot_order(lu, None)))
        if not candidates:
            raise SingularMatrixError("Newton matrix is singular")
        best = candidates[0]
        if len(candidates) == 2 and candidates[0][0] > SYMMETRIC_FILL_ALLOWANCE * candidates[1][0]:
            best = candidates[1]
        _, symmetric, row_new, col_new = best
        return cls(row_new, col_new, symmetric, a)

    def factor(self, data: np.ndarray):
        """SuperLU of the matrix with these values (in NewtonMatrix's CSC order) in this ordering."""
        permuted = sp.csc_matrix((data[self.data_order], self.indices, self.indptr), shape=(self.n, self.n))
        try:
            return spla.splu(permuted, permc_spec="NATURAL", diag_pivot_thresh=self.threshold)
        except RuntimeError as exc:  # SuperLU: "Factor is exactly singular"
            raise SingularMatrixError(str(exc)) from exc

    def solve(self, lu, b: np.ndarray) -> np.ndarray:
        """x with A x = b from the LU of the permuted B: B z = b permuted by rows, x = z[col_new]."""
        rhs = np.empty_like(b)
        rhs[self.row_new] = b
        return lu.solve(rhs)[self.col_new]


def _pivot_order(lu, match: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """(new row of each row, new column of each column) of a SuperLU factorization: its pivots on the diagonal.

    SuperLU factors Pr A Pc = L U with (Pr A)[perm_r[i]] = A[i] and (A Pc)[:, perm_c[j]] = A[:, j];
    `match` is a row permutation applied before it (row i of A was row match[i] of its input).
    """
    perm_r = np.asarray(lu.perm_r, np.int64)
    row_new = perm_r if match is None else perm_r[match]
    return row_new, np.asarray(lu.perm_c, np.int64)


def _diagonal_matching(a: sp.csc_matrix) -> np.ndarray | None:
    """New position of each row so that the diagonal is zero-free, or None if `a` has no perfect matching.

    A maximum bipartite matching of rows to columns (Hopcroft-Karp) on the numerically
    nonzero entries; on the structural pattern when those have none.
    """
    nonzero = a.copy()
    nonzero.eliminate_zeros()
    for pattern in (nonzero, a):
        column_of_row = maximum_bipartite_matching(pattern.tocsr(), perm_type="column")
        if np.all(column_of_row >= 0):
            return np.asarray(column_of_row, np.int64)
    return None


def _superlu_ordered(a: sp.csc_matrix, symmetric: bool):
    """SuperLU of `a` with the symmetric or the COLAMD candidate ordering, or None if singular."""
    try:
        if symmetric:
            return spla.splu(a, permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=SYMMETRIC_PIVOT_THRESHOLD,
                             options={"SymmetricMode": True})
        return spla.splu(a, permc_spec=SPARSE_ORDERING)
    except RuntimeError:
        return None
