"""Consistent output points: y' and the algebraic unknowns recomputed at each output time.

Between steps a solver's dense output interpolates y and y'. The
differential components are as accurate as the error test makes them, but
the interpolated y' (the derivative of the interpolant, one order less
accurate) and the algebraic components (outside the error test, as in
DASSL/IDA) are not; a force or a velocity sensor read from them can be off by
far more than the tolerance between long steps.

At each output time the differential components x are held and

    F(t, x, z, x', p, u) = 0

is solved for (x', z) by simplified Newton (the matrix [dF/dx' | dF/dz],
nonsingular for an index-1 system, factored once per point): the
interpolated values are close, so few iterations are needed (one, exactly,
when F is linear in them, as for M(x) x' = f(x), plus one to confirm). Where Newton fails, the interpolated values stay.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .common import SingularMatrixError, dense_lu, dense_solve, sparse_lu, sparse_solve, DENSE_LIMIT
from .system import DAESystem

MAX_ITERATIONS = 4
TOLERANCE = 1e-10
"""Stop when the Newton update is below this, relative to 1 + |value| (weighted RMS)."""


class _Columns:
    """Which Jacobian entries form [dF/dx' | dF/dz] (column k: y'_k if k is differential, else y_k)."""

    def __init__(self, system: DAESystem):
        differential = np.asarray(system.differential, bool)
        ypat, yppat = system.jac_y_pattern, system.jac_yp_pattern
        self.from_y = np.flatnonzero(~differential[ypat.cols])
        self.from_yp = np.flatnonzero(differential[yppat.cols])
        self.rows = np.concatenate([ypat.rows[self.from_y], yppat.rows[self.from_yp]])
        self.cols = np.concatenate([ypat.cols[self.from_y], yppat.cols[self.from_yp]])
        self.differential = differential
        self.n = system.n

    def factor(self, jy: np.ndarray, jyp: np.ndarray):
        values = np.concatenate([np.asarray(jy, float)[self.from_y], np.asarray(jyp, float)[self.from_yp]])
        matrix = sp.csc_matrix((values, (self.rows, self.cols)), shape=(self.n, self.n))
        if self.n <= DENSE_LIMIT:
            return dense_solve, dense_lu(matrix.toarray())
        return sparse_solve, sparse_lu(matrix)


def make_consistent(system: DAESystem, t: float, y: np.ndarray, yp: np.ndarray, p: np.ndarray, u: np.ndarray,
                    columns: _Columns | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(y, y') at one time with the differential y held and F = 0 solved for the rest (see module
    docstring); the inputs unchanged where Newton does not converge."""
    columns = columns or _Columns(system)
    differential = columns.differential
    y_new, yp_new = np.array(y, float), np.array(yp, float)
    try:
        solve, lu = columns.factor(*system.jacobian(t, y_new, yp_new, p, u))  # simplified Newton: kept
        for _ in range(MAX_ITERATIONS):
            residual = np.asarray(system.residual(t, y_new, yp_new, p, u), float)
            if not np.all(np.isfinite(residual)):
                return y, yp
            step = solve(lu, -residual)
            yp_new[differential] += step[differential]
            y_new[~differential] += step[~differential]
            current = np.where(differential, yp_new, y_new)
            if np.sqrt(np.mean((step / (1.0 + np.abs(current))) ** 2)) < TOLERANCE:
                return y_new, yp_new
    except (SingularMatrixError, ArithmeticError, ValueError):
        return y, yp
    residual = np.asarray(system.residual(t, y_new, yp_new, p, u), float)
    return (y_new, yp_new) if np.all(np.isfinite(residual)) else (y, yp)


def consistent_columns(system: DAESystem, t: np.ndarray, y: np.ndarray, yp: np.ndarray, p_columns: np.ndarray,
                       u) -> tuple[np.ndarray, np.ndarray]:
    """`make_consistent` at every output time (columns of y, y', p; `u` a function of t)."""
    if system.n == 0:
        return y, yp
    columns = _Columns(system)
    y, yp = np.array(y, float), np.array(yp, float)
    for j in range(y.shape[1]):
        y[:, j], yp[:, j] = make_consistent(system, float(t[j]), y[:, j], yp[:, j], p_columns[:, j], u(t[j]),
                                            columns)
    return y, yp
