"""Consistent output points: y' and the algebraic unknowns recomputed at each output time.

Between steps a solver's dense output interpolates y and y'. The
differential components are as accurate as the error test makes them, but
the interpolated y' (the derivative of the interpolant, one order less
accurate) and the algebraic components (outside the error test, as in
DASSL/IDA) are not; a force or a velocity sensor read from them can be off by
far more than the tolerance between long steps.

At each output time the differential components x are held and

    F(t, x, z, x', p, u) = 0

is solved for (x', z) by simplified Newton with the matrix [dF/dx' | dF/dz]
(nonsingular for an index-1 system): the interpolated values are close, so
few iterations are needed (one, exactly, when F is linear in them, as for
M(x) x' = f(x), plus one to confirm). Where Newton fails, the interpolated values stay.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .common import SingularMatrixError, dense_lu, dense_solve, sparse_lu, sparse_solve, DENSE_LIMIT
from .system import DAESystem

MAX_ITERATIONS = 5
TOLERANCE = 1e-10
"""Converged when every Newton update is below this times |value| + atol."""
NOISE_FLOOR = 1e-6
"""An update that stops shrinking but is below this times |value| + atol is round-off: accepted."""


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


class Consistency:
    """Consistent output points of one system (module docstring), keeping the factored matrix.

    Output times are close together, so the matrix of the previous point serves the next
    (simplified Newton); it is refactored when Newton contracts slowly or fails. For the
    common F linear in (x', z) with a constant matrix (a constant mass matrix), one
    factorization serves the whole run.
    """

    def __init__(self, system: DAESystem, atol=1e-8):
        self.system = system
        self.columns = _Columns(system) if system.n else None
        self.atol = np.broadcast_to(np.asarray(atol, float), (system.n,))
        self.lu = None
        self.factored_at = None

    def point(self, t: float, y: np.ndarray, yp: np.ndarray, p: np.ndarray, u: np.ndarray):
        """(y, y') at t with F = 0 solved for y' and the algebraic unknowns; unchanged on failure."""
        if self.columns is None:
            return y, yp
        if self.system.consistent_linear:
            return self._linear_step(t, y, yp, p, u)
        for fresh in (False, True):
            if fresh or self.lu is None:
                if not self._factor(t, y, yp, p, u):
                    return y, yp
            solved = self._iterate(t, y, yp, p, u)
            if solved is not None:
                return solved
            if fresh or self.lu is None:
                break
        return y, yp

    def _linear_step(self, t, y, yp, p, u):
        """One exact Newton step: F is linear in the solved components with a matrix of p only,
        factored again only when p changes (a discrete variable at an event)."""
        if self.lu is None or not np.array_equal(p, self.factored_at):
            if not self._factor(t, y, yp, p, u):
                return y, yp
            self.factored_at = np.array(p, float)
        differential = self.columns.differential
        solve, lu = self.lu
        try:
            step = solve(lu, -np.asarray(self.system.residual(t, y, yp, p, u), float))
        except (ArithmeticError, ValueError):
            return y, yp
        if not np.all(np.isfinite(step)):
            return y, yp
        y_new, yp_new = np.array(y, float), np.array(yp, float)
        yp_new[differential] += step[differential]
        y_new[~differential] += step[~differential]
        return y_new, yp_new

    def _factor(self, t, y, yp, p, u) -> bool:
        try:
            self.lu = self.columns.factor(*self.system.jacobian(t, y, yp, p, u))
        except (SingularMatrixError, ArithmeticError, ValueError):
            self.lu = None
        return self.lu is not None

    def _iterate(self, t, y, yp, p, u):
        """Simplified Newton with the kept factorization; None if it does not converge."""
        differential = self.columns.differential
        solve, lu = self.lu
        y_new, yp_new = np.array(y, float), np.array(yp, float)
        previous = np.inf
        try:
            for _ in range(MAX_ITERATIONS):
                residual = np.asarray(self.system.residual(t, y_new, yp_new, p, u), float)
                step = solve(lu, -residual)
                if not np.all(np.isfinite(step)):
                    return None
                yp_new[differential] += step[differential]
                y_new[~differential] += step[~differential]
                size = float(np.max(np.abs(step) / (np.abs(np.where(differential, yp_new, y_new)) + self.atol)))
                if size < TOLERANCE:
                    return y_new, yp_new
                if size > 0.5 * previous:  # no longer shrinking: round-off, or a stale matrix
                    return (y_new, yp_new) if size < NOISE_FLOOR else None
                previous = size
        except (ArithmeticError, ValueError):
            return None
        return None

    def columns_at(self, t: np.ndarray, y: np.ndarray, yp: np.ndarray, p: np.ndarray, u):
        """`point` at every output time (columns of y and y'; one p; `u` a function of t)."""
        if self.columns is None:
            return y, yp
        y, yp = np.array(y, float), np.array(yp, float)
        for j in range(y.shape[1]):
            y[:, j], yp[:, j] = self.point(float(t[j]), y[:, j], yp[:, j], p, u(t[j]))
        return y, yp
