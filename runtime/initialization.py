"""Consistent initial values: solve F(t0, y, y') = 0 (and the initial equations) for y and y'.

Unknowns are the components of y that are not `fixed` and the derivatives of
the differential components (y' of an algebraic component does not appear in
F and is set to 0). Equations are F and, when present, `init_residual`. The
solver is Newton's method with the analytic Jacobians, damped by backtracking
on ||R||_2 (`damped_newton`). When that fails on the whole system, the
system is solved block by block along its BLT (`blt_blocks`: a maximum
matching, then the strongly connected components of the equation dependency
graph in topological order), so that each block starts from solved values of
the blocks it depends on; a downstream start value that is out of the domain
of its equation (a log, a sqrt) no longer stops the whole solve. A block that
Newton cannot solve gets Newton homotopy from its start values, and the whole
system gets it last (Allgower & Georg, *Introduction to Numerical
Continuation Methods*, ch. 1):

    H(x, s) = R(x) - (1 - s) R(x_start) = 0,   s: 0 -> 1,

whose solution at s = 0 is the start point itself, followed with an adaptive
step in s. A failure raises `InitializationError` naming the worst residuals
and, when the block pass failed, the block: its equations with their
residuals and its unknowns.

The `homotopy(actual, simplified)` operator: given the system compiled a second
time with every homotopy() replaced by its simplified argument (`initialize(...,
simplified=...)`), a failed Newton on the actual system continues from the
simplified one, H = s R_actual + (1 - s) R_simplified (`operator_homotopy`).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import scipy.linalg
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .base import positive_nominal
from .common import DENSE_LIMIT, sparse_lu
from .system import DAESystem

INIT_TOL = 1e-10  # relative size of the last Newton step at convergence
NEWTON_MAXITER = 100  # damped Newton iterations per solve (a cubic from far away needs ~70)
LAMBDA_MIN = 2.0 ** -12  # smallest damping factor of the line search
HOMOTOPY_MIN_STEP = 1e-6  # smallest continuation step in s before giving up
HOMOTOPY_LOOSE = 1e6  # intermediate points of the homotopy path are solved this much less tightly
WORST_SHOWN = 5  # residual components named in a failure message
BLOCK_LIMIT = 5000  # unknowns above which the block pass (one residual evaluation per block) is skipped
RESIDUAL_TOL = 1e-8  # largest residual left at a solution, relative to the one at the start (at least 1)


class InitializationError(RuntimeError):
    """No consistent initial values were found (error code ER001)."""

    code = "ER001"

    def __init__(self, message: str, worst: list[tuple[str, float]], residual_norm: float):
        super().__init__(message)
        self.worst = worst
        self.residual_norm = residual_norm


class InitProblem:
    """R(x) = [F; G](t0, y(x), y'(x)) with x = [y[free], y'[differential]], and dR/dx (sparse)."""

    def __init__(self, system: DAESystem, t0: float, p: np.ndarray, u: np.ndarray):
        self.system, self.t0, self.p, self.u = system, t0, p, u
        self.free = np.flatnonzero(~np.asarray(system.fixed, bool))
        self.diff = np.flatnonzero(np.asarray(system.differential, bool))
        self.y = np.array(system.y0, float)
        self.yp = np.zeros(system.n)
        self.yp[self.diff] = np.asarray(system.yp0, float)[self.diff]
        self.labels = _equation_labels(system)
        n_x = len(self.free) + len(self.diff)
        self.dense = max(len(self.labels), n_x) <= 4 * DENSE_LIMIT
        # position in x of each y and y' component (-1: not an unknown), to scatter Jacobian values
        self.x_of_y = np.full(system.n, -1)
        self.x_of_y[self.free] = np.arange(len(self.free))
        self.x_of_yp = np.full(system.n, -1)
        self.x_of_yp[self.diff] = len(self.free) + np.arange(len(self.diff))

    def start(self) -> np.ndarray:
        return np.concatenate([self.y[self.free], self.yp[self.diff]])

    def unpack(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        y, yp = self.y.copy(), self.yp.copy()
        y[self.free] = x[:len(self.free)]
        yp[self.diff] = x[len(self.free):]
        return y, yp

    def residual(self, x: np.ndarray) -> np.ndarray:
        y, yp = self.unpack(x)
        s = self.system
        parts = [np.asarray(s.residual(self.t0, y, yp, self.p, self.u), float)]
        if s.init_residual is not None:
            parts.append(np.asarray(s.init_residual(self.t0, y, yp, self.p, self.u), float))
        return np.concatenate(parts)

    def jacobian(self, x: np.ndarray):
        """dR/dx: a dense array for small problems (scattered directly), else a CSC matrix."""
        y, yp = self.unpack(x)
        s = self.system
        if self.dense:
            return self._dense_jacobian(y, yp)
        blocks = [_columns(s.jacobian, s.jac_y_pattern, s.jac_yp_pattern, self, y, yp)]
        if s.init_residual is not None:
            blocks.append(_columns(s.init_jacobian, s.init_y_pattern, s.init_yp_pattern, self, y, yp))
        return sp.vstack(blocks, format="csc")

    def structure(self) -> sp.csr_matrix:
        """The structural pattern of dR/dx (rows x unknowns, 1 where an entry may be nonzero)."""
        s = self.system
        groups = [(s.jac_y_pattern, s.jac_yp_pattern, 0)]
        if s.init_residual is not None and s.init_y_pattern is not None:
            groups.append((s.init_y_pattern, s.init_yp_pattern, s.n))
        rows, cols = [], []
        for y_pattern, yp_pattern, row0 in groups:
            for pattern, x_of in ((y_pattern, self.x_of_y), (yp_pattern, self.x_of_yp)):
                c = x_of[np.asarray(pattern.cols, int)]
                keep = c >= 0
                rows.append(row0 + np.asarray(pattern.rows, int)[keep])
                cols.append(c[keep])
        r, c = np.concatenate(rows), np.concatenate(cols)
        shape = (len(self.labels), len(self.free) + len(self.diff))
        return sp.csr_matrix((np.ones(r.size), (r, c)), shape=shape)

    def unknown_names(self) -> list[str]:
        """Names of the components of x: the free y, then der(name) of the differential ones."""
        names = list(self.system.names)
        return [names[i] for i in self.free] + [f"der({names[i]})" for i in self.diff]

    def _dense_jacobian(self, y: np.ndarray, yp: np.ndarray) -> np.ndarray:
        s = self.system
        out = np.zeros((len(self.labels), len(self.free) + len(self.diff)))
        groups = [(s.jacobian, s.jac_y_pattern, s.jac_yp_pattern, 0)]
        if s.init_residual is not None:
            groups.append((s.init_jacobian, s.init_y_pattern, s.init_yp_pattern, s.n))
        for jac_fn, y_pattern, yp_pattern, row0 in groups:
            values = jac_fn(self.t0, y, yp, self.p, self.u)
            for pattern, vals, x_of in ((y_pattern, values[0], self.x_of_y), (yp_pattern, values[1], self.x_of_yp)):
                cols = x_of[pattern.cols]
                keep = cols >= 0
                np.add.at(out, (row0 + pattern.rows[keep], cols[keep]), np.asarray(vals, float)[keep])
        return out

    def nominal(self) -> np.ndarray:
        nom = positive_nominal(self.system)
        return np.concatenate([nom[self.free], nom[self.diff]])


def _columns(jac_fn: Callable, y_pattern, yp_pattern, problem: InitProblem, y, yp) -> sp.csc_matrix:
    """[dG/dy[:, free], dG/dy'[:, differential]] for one group of equations G."""
    jy, jyp = jac_fn(problem.t0, y, yp, problem.p, problem.u)
    dy = y_pattern.matrix(np.asarray(jy, float))
    dyp = yp_pattern.matrix(np.asarray(jyp, float))
    return sp.hstack([dy[:, problem.free], dyp[:, problem.diff]], format="csc")


def _equation_labels(system: DAESystem) -> list[str]:
    """A readable name for each residual row: its description if given, else the paired variable."""
    labels = list(getattr(system, "equation_descriptions", []) or [])
    if len(labels) != system.n:
        labels = [f"residual {i} (row of {name})" for i, name in enumerate(system.names)]
    n_init = 0
    if system.init_residual is not None and system.init_y_pattern is not None:
        n_init = system.init_y_pattern.shape[0]
    init_labels = list(getattr(system, "init_equation_descriptions", []) or [])
    if len(init_labels) != n_init:
        init_labels = [f"initial equation {i}" for i in range(n_init)]
    return labels + init_labels


def _solve_linear(jac, rhs: np.ndarray) -> np.ndarray:
    """J dx = rhs (J dense or sparse): least squares on the column-scaled J for small problems
    (square or not), sparse LU for large square ones, LSQR for large non-square ones.

    Small dense and small square problems use a complete orthogonal factorization: a Jacobian that is singular at
    the guess (a linkage at a dead point, velocities all 0) gets the minimum-norm step, not a
    huge one along its null space. Its rank decision (cond = 1e-13) is taken on J D^-1 with
    D = the largest magnitude in each column, so a column that is small only by its units
    (V/beta der(p) with V/beta = 7e-14) is not taken for a dependent one; dx = D^-1 z.
    """
    rows, cols = jac.shape
    small = max(rows, cols) <= 4 * DENSE_LIMIT
    if sp.issparse(jac) and not small:
        if rows == cols:
            return sparse_lu(jac.tocsc()).solve(rhs)
        return spla.lsqr(jac, rhs, atol=1e-14, btol=1e-14)[0]
    orthogonal = rows == cols or not sp.issparse(jac)
    dense = jac.toarray() if sp.issparse(jac) else np.asarray(jac, float)
    column_scale = np.max(np.abs(dense), axis=0, initial=0.0)
    column_scale = np.where((column_scale > 0) & np.isfinite(column_scale), column_scale, 1.0)
    scaled = dense / column_scale
    if orthogonal:
        z = scipy.linalg.lstsq(scaled, rhs, cond=1e-13, lapack_driver="gelsy")[0]
    else:
        z = np.linalg.lstsq(scaled, rhs, rcond=None)[0]
    return z / column_scale


def damped_newton(fun: Callable, jac: Callable, x0: np.ndarray, weights: np.ndarray,
                  max_iter: int = NEWTON_MAXITER) -> tuple[np.ndarray, bool]:
    """Newton's method with backtracking on ||R||_2; converged when |dx_i| <= weights_i for all i.

    Returns the last iterate and whether it converged. A singular Jacobian, an exception
    in R or a non-finite residual counts as failure.
    """
    x = np.array(x0, float)
    try:
        with np.errstate(all="ignore"):
            r = fun(x)
            for _ in range(max_iter):
                if not np.all(np.isfinite(r)):
                    return x, False
                dx = _solve_linear(jac(x), -r)
                if not np.all(np.isfinite(dx)):
                    return x, False
                if np.all(np.abs(dx) <= weights):  # converged: the residual is at round-off level
                    return x + dx, True
                x, r, lam = _line_search(fun, x, r, dx)
                if lam < LAMBDA_MIN:
                    return x, False
    except (ArithmeticError, ValueError, RuntimeError, np.linalg.LinAlgError):  # incl. SingularMatrixError
        return x, False
    return x, False


def _line_search(fun: Callable, x: np.ndarray, r: np.ndarray, dx: np.ndarray):
    """The largest lambda in 1, 1/2, ... with ||R(x + lambda dx)|| < (1 - lambda/2) ||R(x)||."""
    norm = np.linalg.norm(r)
    lam = 1.0
    while lam >= LAMBDA_MIN:
        x_new = x + lam * dx
        r_new = fun(x_new)
        if np.all(np.isfinite(r_new)) and np.linalg.norm(r_new) <= (1 - 0.5 * lam) * norm + 1e-300:
            return x_new, r_new, lam
        if norm == 0:
            return x_new, r_new, lam
        lam *= 0.5
    return x, r, lam


def homotopy(fun: Callable, jac: Callable, x0: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """Newton homotopy H(x, s) = R(x) - (1 - s) R(x0), followed from s = 0 to 1 with adaptive steps."""
    with np.errstate(all="ignore"):
        r0 = fun(x0)
    if not np.all(np.isfinite(r0)):
        return x0, False
    return follow_path(lambda z, s: fun(z) - (1.0 - s) * r0, lambda z, s: jac(z), x0, weights)


def follow_path(h_fun: Callable, h_jac: Callable, x0: np.ndarray, weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """Natural-parameter continuation of H(x, s) = 0 from a solution x0 at s = 0 to s = 1.

    Each step solves H(., s + ds) by damped Newton from the last point (loosely on the way,
    tightly at s = 1); ds grows by 1.5 after a success (at most 0.5) and halves after a failure.
    """
    x, s, ds = np.array(x0, float), 0.0, 0.1
    while s < 1.0:
        s_try = min(1.0, s + ds)
        tol = weights if s_try == 1.0 else HOMOTOPY_LOOSE * weights
        x_try, ok = damped_newton(lambda z, c=s_try: h_fun(z, c), lambda z, c=s_try: h_jac(z, c), x, tol)
        if ok:
            x, s, ds = x_try, s_try, min(0.5, 1.5 * ds)
        else:
            ds *= 0.5
            if ds < HOMOTOPY_MIN_STEP:
                return x, False
    return x, True


def operator_homotopy(actual: InitProblem, simplified: InitProblem, x0: np.ndarray,
                      weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """The `homotopy(actual, simplified)` operator (Modelica spec 3.7.4.4): solve the problem with
    every homotopy() replaced by its simplified argument, then follow
    H(x, s) = s R_actual(x) + (1 - s) R_simplified(x) from s = 0 to 1."""
    x, ok = damped_newton(simplified.residual, simplified.jacobian, x0, weights)
    if not ok:
        return x0, False

    def h_fun(z, s):
        return s * actual.residual(z) + (1.0 - s) * simplified.residual(z)

    def h_jac(z, s):
        return s * actual.jacobian(z) + (1.0 - s) * simplified.jacobian(z)

    return follow_path(h_fun, h_jac, x, weights)


def solve_problem(problem: InitProblem, tol: float = INIT_TOL, simplified: InitProblem | None = None) -> np.ndarray:
    """Solve one InitProblem; raises InitializationError on failure.

    1. damped Newton on the whole system from the start values (enough for most models);
    2. else, given the `simplified` problem (every homotopy() replaced by its simplified
       argument), the continuation of `operator_homotopy`;
    3. else block by block along the BLT of dR/dx (`blt_blocks`), each block by damped Newton,
       then by homotopy, with the unknowns of the blocks before it already solved;
    4. else Newton homotopy on the whole system from the start values.
    A failure names the first block that could not be solved (its equations, its unknowns and
    the residual left), or the largest residuals when the system has no block structure.
    """
    x0 = problem.start()
    weights = tol * (np.abs(x0) + problem.nominal())
    x, ok = damped_newton(problem.residual, problem.jacobian, x0, weights)
    failed_block = None
    if not ok and simplified is not None:
        x, ok = operator_homotopy(problem, simplified, x0, weights)
    if not ok:
        x, ok, failed_block = solve_by_blocks(problem, x0, weights)
    if not ok:
        x_h, ok = homotopy(problem.residual, problem.jacobian, x0, weights)
        x = x_h if ok or failed_block is None else x
    square = len(problem.labels) == x0.size
    if not ok or not (square or _residual_vanishes(problem, x0, x)):
        raise _failure(problem, x, failed_block)
    return x


def blt_blocks(structure: sp.csr_matrix) -> list[tuple[np.ndarray, np.ndarray]] | None:
    """(rows, unknowns) of each diagonal block of the block lower triangular form, in solve order.

    A maximum matching pairs each equation with an unknown (Duff's algorithm, scipy); equation i
    depends on equation j when it uses the unknown matched to j; the strongly connected components
    of that graph (Tarjan) are the blocks, ordered so that each comes after those it depends on
    (ties by smallest row, for determinism). None when the system is not square or is
    structurally singular.
    """
    from scipy.sparse.csgraph import connected_components, maximum_bipartite_matching

    n_rows, n_cols = structure.shape
    if n_rows != n_cols or n_rows == 0:
        return None
    pattern = sp.csr_matrix(structure, dtype=float)
    col_of_row = maximum_bipartite_matching(pattern, perm_type="column")
    if np.any(col_of_row < 0):
        return None
    row_of_col = np.empty(n_cols, dtype=int)
    row_of_col[col_of_row] = np.arange(n_rows)
    coo = pattern.tocoo()
    depends = sp.csr_matrix((np.ones(coo.nnz), (coo.row, row_of_col[coo.col])), shape=(n_rows, n_rows))
    n_blocks, label = connected_components(depends, directed=True, connection="strong")
    order = _topological_blocks(depends.tocoo(), label, n_blocks)
    members = [np.flatnonzero(label == b) for b in range(n_blocks)]
    return [(members[b], col_of_row[members[b]]) for b in order]


def _topological_blocks(depends: sp.coo_matrix, label: np.ndarray, n_blocks: int) -> list[int]:
    """Blocks ordered so that a block's prerequisites come first (Kahn; ready blocks by smallest row)."""
    import heapq

    first_row = np.full(n_blocks, np.iinfo(np.int64).max)
    np.minimum.at(first_row, label, np.arange(label.size))
    needs: list[set[int]] = [set() for _ in range(n_blocks)]
    needed_by: list[set[int]] = [set() for _ in range(n_blocks)]
    for a, b in zip(label[depends.row], label[depends.col]):
        if a != b:
            needs[a].add(int(b))
            needed_by[int(b)].add(int(a))
    ready = [(int(first_row[b]), b) for b in range(n_blocks) if not needs[b]]
    heapq.heapify(ready)
    order = []
    while ready:
        _, b = heapq.heappop(ready)
        order.append(b)
        for a in sorted(needed_by[b]):
            needs[a].discard(b)
            if not needs[a]:
                heapq.heappush(ready, (int(first_row[a]), a))
    return order


def solve_by_blocks(problem: InitProblem, x0: np.ndarray, weights: np.ndarray):
    """(x, ok, failed block) solving the BLT blocks in order (`solve_problem`, step 2).

    `failed block` is None on success or when there is no block structure; otherwise the
    (rows, unknowns) of the first block neither Newton nor homotopy could solve.
    """
    if x0.size > BLOCK_LIMIT:
        return x0, False, None
    blocks = blt_blocks(problem.structure())
    if blocks is None:
        return x0, False, None
    x = np.array(x0, float)
    for rows, cols in blocks:
        x_block, ok = _solve_block(problem, x, rows, cols, weights[cols])
        if not ok:
            return x, False, (rows, cols)
        x[cols] = x_block
    return x, True, None


def _solve_block(problem: InitProblem, x: np.ndarray, rows: np.ndarray, cols: np.ndarray,
                 weights: np.ndarray) -> tuple[np.ndarray, bool]:
    """Rows `rows` of R solved for the unknowns `cols`, the other unknowns held at x."""
    def fun(z: np.ndarray) -> np.ndarray:
        full = x.copy()
        full[cols] = z
        return problem.residual(full)[rows]

    def jac(z: np.ndarray):
        full = x.copy()
        full[cols] = z
        j = problem.jacobian(full)
        return j[np.ix_(rows, cols)] if not sp.issparse(j) else j[rows][:, cols]

    z, ok = damped_newton(fun, jac, x[cols], weights)
    if not ok:
        z, ok = homotopy(fun, jac, x[cols], weights)
    return z, ok


def _residual_vanishes(problem: InitProblem, x0: np.ndarray, x: np.ndarray) -> bool:
    """Whether R(x) is zero to rounding: Gauss-Newton on a non-square system stops at a
    least-squares point, which is no solution when the equations contradict each other.
    (For a square system a converged Newton step already means a solution.)"""
    with np.errstate(all="ignore"):
        r, r0 = problem.residual(x), problem.residual(x0)
    scale = max(1.0, float(np.max(np.abs(r0), initial=0.0)))
    return bool(np.all(np.isfinite(r)) and np.max(np.abs(r), initial=0.0) <= RESIDUAL_TOL * scale)


def _failure(problem: InitProblem, x: np.ndarray, block=None) -> InitializationError:
    """The error naming the largest residual components left at x (and the block that failed)."""
    try:
        with np.errstate(all="ignore"):
            r = problem.residual(x)
    except (ArithmeticError, ValueError) as exc:
        return InitializationError(f"error[ER001]: initialization failed: residual raised {exc}", [], np.inf)
    magnitude = np.where(np.isfinite(r), np.abs(r), np.inf)
    order = np.argsort(-magnitude, kind="stable")[:WORST_SHOWN]
    worst = [(problem.labels[i], float(r[i])) for i in order if magnitude[i] > 0]
    listing = "; ".join(f"{label} = {value:.3g}" for label, value in worst)
    norm = float(np.linalg.norm(r))
    text = (f"error[ER001]: no consistent initial values found (residual norm {norm:.3g}); "
            f"largest residuals: {listing}")
    if block is not None:
        text += _block_text(problem, r, *block)
    return InitializationError(text, worst, norm)


def _block_text(problem: InitProblem, r: np.ndarray, rows: np.ndarray, cols: np.ndarray) -> str:
    """The failing block: its equations with the residual left in each, and its unknowns."""
    names = problem.unknown_names()
    shown = rows[:WORST_SHOWN]
    equations = "; ".join(f"{problem.labels[i]} (residual {r[i]:.3g})" for i in shown)
    more = f" and {len(rows) - len(shown)} more" if len(rows) > len(shown) else ""
    unknowns = ", ".join(names[j] for j in cols[:2 * WORST_SHOWN])
    more_unknowns = " ..." if len(cols) > 2 * WORST_SHOWN else ""
    return (f". The block of {len(rows)} equation(s) that failed: {equations}{more}; "
            f"its unknowns: {unknowns}{more_unknowns}")


def _improve_guesses(problem: InitProblem) -> None:
    """Start values for the parameters in use, then the system's explicit guess pass (if any)."""
    s = problem.system
    if s.start_values is not None:
        with np.errstate(all="ignore"):
            start = np.asarray(s.start_values(problem.p), float)
        keep = np.isfinite(start)
        problem.y[keep] = start[keep]
    if s.refine_start is not None:
        with np.errstate(all="ignore"):
            y, yp = s.refine_start(problem.t0, problem.y.copy(), problem.yp.copy(), problem.p, problem.u)
        free = np.zeros(s.n, bool)
        free[problem.free] = True
        good = np.isfinite(y) & free
        problem.y[good] = np.asarray(y)[good]
        good_yp = np.isfinite(yp)
        problem.yp[good_yp] = np.asarray(yp)[good_yp]


def initialize(system: DAESystem, t0: float = 0.0, p=None, u=None, *, tol: float = INIT_TOL,
               simplified: DAESystem | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Consistent (y, y') at t0: F = 0 and init_residual = 0 for the free y and the differential y'.

    `simplified` is the same system compiled with every `homotopy(actual, simplified)` replaced
    by its simplified argument (same names, fixed and differential components); when Newton
    fails on the actual system, the solve continues from the simplified one (`solve_problem`).
    """
    p = np.asarray(system.p if p is None else p, float)
    u = np.asarray(system.input_defaults if u is None else u, float)
    problem = InitProblem(system, float(t0), p, u)
    _improve_guesses(problem)
    if problem.start().size == 0:
        return problem.y, problem.yp
    x = solve_problem(problem, tol, _simplified_problem(problem, simplified))
    return problem.unpack(x)


def _simplified_problem(problem: InitProblem, simplified: DAESystem | None) -> InitProblem | None:
    """The InitProblem of the simplified system at the same start point (None if it does not match)."""
    if simplified is None:
        return None
    s = problem.system
    same = (list(simplified.names) == list(s.names)
            and np.array_equal(np.asarray(simplified.fixed, bool), np.asarray(s.fixed, bool))
            and np.array_equal(np.asarray(simplified.differential, bool), np.asarray(s.differential, bool))
            and (simplified.init_residual is None) == (s.init_residual is None))
    if not same:
        raise ValueError("the simplified system must have the names, fixed and differential components "
                         "and initial equations of the actual one")
    other = InitProblem(simplified, problem.t0, problem.p, problem.u)
    other.y, other.yp = problem.y, problem.yp
    return other
