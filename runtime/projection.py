"""Consistent output points: the algebraic variables solved from F = 0 at each output time.

The local error test of the solvers counts the differential components only
(`DaeSolver`, item 8), and their dense output interpolates every component
of y. Between long steps the interpolant of an algebraic variable can then be
far from the value the equations give (y = exp(x) with der(x) = 1: 98 % off
in the middle of a long step), while the differential components are
interpolated to the tolerance. At every output time t the recorded point is
therefore made consistent: the interpolated differential components x(t)
are kept, and the index-1 system

    F(t, [x, z], [x', z']) = 0    for the algebraic z and the derivatives x'

is solved by Newton's method from the interpolated (z, x'), with the matrix
[dF/dz, dF/dx'] (square and nonsingular for an index-1 DAE), as the
restart after an event does. The factorization of one Jacobian is reused
from point to point and step to step (one LU per output point doubled the
run time of a 13,000-unknown chain) and refreshed when Newton converges
slowly; a point where Newton fails keeps its interpolated values. When F is
linear in (z, x') with a constant matrix (a constant mass matrix; codegen
proves it), one step is exact and the one factorization serves the run.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from .base import RECOVERABLE
from .common import DENSE_LIMIT, SingularMatrixError, dense_lu, dense_solve, sparse_lu, sparse_solve
from .system import DAESystem

MAX_ITERATIONS = 8  # Newton iterations per output point
MAX_REFRESHES = 3  # new Jacobians per output point
CONVERGED = 1e-3  # the last Newton step is this fraction of the error weights at convergence
MAX_SINGULAR = 3  # failed factorizations after which a projection stops trying (output as interpolated)
SLOW = 0.5  # a contraction factor above this asks for a fresh Jacobian (see `_too_slow`)


class AlgebraicProjection:
    """Solves F = 0 for the algebraic components and the derivatives at fixed differential components."""

    def __init__(self, system: DAESystem, p: np.ndarray, u, scale, converged: float = CONVERGED):
        """`scale(y)` gives the error weights rtol*|y| + atol*nominal of the solver; Newton has
        converged when its step is `converged` times them, or when the steps stop shrinking
        below CONVERGED times them (the rounding floor of a tighter `converged`)."""
        self.system, self.p, self.u, self.scale = system, np.asarray(p, float), u, scale
        self.converged = converged
        differential = np.asarray(system.differential, bool)
        self.algebraic = np.flatnonzero(~differential)
        self.diff = np.flatnonzero(differential)
        self.dense = system.n <= DENSE_LIMIT
        self.lu = None  # factorization of [dF/dz, dF/dx'] at the last point it was computed
        self.columns = _unknown_columns(system, self.algebraic, self.diff)
        self.stale = False  # the last batch handed columns back: refactor at the next one
        self.singular = 0  # factorizations that failed (a matrix singular along the whole stretch costs once)

    def serves(self, system: DAESystem, p: np.ndarray) -> bool:
        """Whether this projection is the one for `system` at the parameters (and relations) p."""
        return system is self.system and np.array_equal(p, self.p)

    @property
    def needed(self) -> bool:
        """Whether there is anything to solve for: y' of the states, the algebraic components.
        (Interpolated y' is one order less accurate than y: an acceleration or a current
        C*der(v) read from it would be off by more than the tolerance.)"""
        return self.system.n > 0

    def points(self, ts, y: np.ndarray, yp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The columns of (y, y') (shape (n, m), at the times ts) made consistent.

        All columns take their chord steps together (one solve with m right-hand sides per
        iteration: a step's output points share the factorization); a column that does not
        converge so goes on alone through `point`, which may refresh the Jacobian.
        """
        y, yp = np.array(y, float), np.array(yp, float)
        ts = np.atleast_1d(np.asarray(ts, float))
        if ts.size == 0:
            return y, yp
        with np.errstate(all="ignore"):
            if (self.lu is None or self.stale) and \
                    (self.singular >= MAX_SINGULAR or not self._factor(ts[0], y[:, 0], yp[:, 0])):
                return y, yp
            pending = self._chord_together(ts, y, yp)
        self.stale = bool(pending)
        for j in pending:
            y[:, j], yp[:, j] = self.point(float(ts[j]), y[:, j], yp[:, j])
        return y, yp

    def _chord_together(self, ts: np.ndarray, y: np.ndarray, yp: np.ndarray) -> list[int]:
        """Chord iterations on every column at once, in place; the columns left unconverged.

        A linear system (`consistent_linear`) takes one exact step. Otherwise a column stops
        when its step is below `converged` of its weights, and is handed back when its steps
        grow or contract slowly (the tests of `_chord`)."""
        solve = dense_solve if self.dense else sparse_solve
        weights = np.vstack([self.scale(y.T).T[self.algebraic], self.scale(yp.T).T[self.diff]])
        active = np.arange(ts.size)
        start_y, start_yp = y.copy(), yp.copy()
        last = np.full(ts.size, np.inf)
        pending: list[int] = []
        iterations = 1 if self.system.consistent_linear else MAX_ITERATIONS
        for iteration in range(iterations):
            residuals, failed = self._residuals(ts[active], y[:, active], yp[:, active])
            dx = solve(self.lu, -residuals)
            failed |= ~np.all(np.isfinite(dx), axis=0)
            size = np.max(np.abs(dx) / weights[:, active], axis=0, initial=0.0)
            grown = ~failed & (size >= last[active])
            failed |= grown & (last[active] > CONVERGED)  # growing above the rounding floor: diverged
            move = ~failed & ~grown
            cols = active[move]
            y[self.algebraic[:, None], cols] += dx[:self.algebraic.size, move]
            yp[self.diff[:, None], cols] += dx[self.algebraic.size:, move]
            if self.system.consistent_linear:
                return list(active[failed])  # `point` keeps their interpolated values
            done = grown | (move & (size <= self.converged))
            slow = move & ~done & np.array([_too_slow(s, l, iterations - 1 - iteration, self.converged)
                                            for s, l in zip(size, last[active])], bool)
            y[:, active[failed]], yp[:, active[failed]] = start_y[:, active[failed]], start_yp[:, active[failed]]
            pending += list(active[failed | slow])
            last[active] = size
            active = active[move & ~done & ~slow]
            if active.size == 0:
                break
        return sorted(set(pending) | set(active.tolist()))

    def _residuals(self, ts: np.ndarray, y: np.ndarray, yp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """F at each column (n, k), and which columns failed (an exception or a non-finite F)."""
        residuals = np.zeros((self.system.n, ts.size))
        failed = np.zeros(ts.size, bool)
        for j, t in enumerate(ts):
            try:
                residuals[:, j] = self.system.residual(float(t), y[:, j], yp[:, j], self.p, self.u(float(t)))
            except RECOVERABLE:
                failed[j] = True
        failed |= ~np.all(np.isfinite(residuals), axis=0)
        residuals[:, failed] = 0.0
        return residuals, failed

    def point(self, t: float, y: np.ndarray, yp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(y, y') at t with F = 0 solved for (z, x'), or the given values if Newton fails."""
        with np.errstate(all="ignore"):
            if self.lu is None and (self.singular >= MAX_SINGULAR or not self._factor(t, y, yp)):
                return y, yp
            solved = self._linear_step(t, y, yp) if self.system.consistent_linear else self._newton(t, y, yp)
        return (y, yp) if solved is None else solved

    def _linear_step(self, t: float, y: np.ndarray, yp: np.ndarray):
        """One Newton step, exact when F is linear in (z, x') with a matrix of parameters only
        (`DAESystem.consistent_linear`): its factorization serves the whole run at these p."""
        try:
            r = np.asarray(self.system.residual(t, y, yp, self.p, self.u(t)), float)
        except RECOVERABLE:
            return None
        dx = (dense_solve if self.dense else sparse_solve)(self.lu, -r)
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(dx))):
            return None
        y, yp = y.copy(), yp.copy()
        self._update(y, yp, dx)
        return y, yp

    def _update(self, y: np.ndarray, yp: np.ndarray, dx: np.ndarray) -> None:
        """Apply a Newton step dx = (dz, dx') in place."""
        y[self.algebraic] += dx[:self.algebraic.size]
        yp[self.diff] += dx[self.algebraic.size:]

    def _factor(self, t: float, y: np.ndarray, yp: np.ndarray) -> bool:
        try:
            self.lu = self._lu(*self.system.jacobian(t, y, yp, self.p, self.u(t)))
        except (*RECOVERABLE, SingularMatrixError):
            self.lu = None
            self.singular += 1
        return self.lu is not None

    def _lu(self, jy: np.ndarray, jyp: np.ndarray):
        """The factorization of [dF/dz, dF/dx'] assembled from the Jacobian values."""
        (rows_y, cols_y, take_y), (rows_yp, cols_yp, take_yp) = self.columns
        rows = np.concatenate([rows_y, rows_yp])
        cols = np.concatenate([cols_y, cols_yp])
        values = np.concatenate([np.asarray(jy, float)[take_y], np.asarray(jyp, float)[take_yp]])
        n = self.system.n
        if self.dense:
            matrix = np.zeros((n, n))
            np.add.at(matrix, (rows, cols), values)
            return dense_lu(matrix)
        return sparse_lu(sp.csc_matrix((values, (rows, cols)), shape=(n, n)))

    def _newton(self, t: float, y: np.ndarray, yp: np.ndarray):
        """Newton from (y, y'): the solution, or None if it does not converge.

        The factorization is kept while the steps contract fast enough (a chord iteration,
        one residual per step, `_too_slow`); otherwise it is refreshed, at the current iterate
        when the steps still contract, at the start point when they grow.
        """
        weights = np.concatenate([self.scale(y)[self.algebraic], self.scale(yp)[self.diff]])
        start = (y, yp)
        for _ in range(MAX_REFRESHES + 1):
            outcome, y_new, yp_new = self._chord(t, y.copy(), yp.copy(), weights)
            if outcome == "converged":
                return y_new, yp_new
            if outcome == "failed":
                return None
            y, yp = (y_new, yp_new) if outcome == "slow" else start
            if not self._factor(t, y, yp):
                return None
        return None

    def _chord(self, t: float, y: np.ndarray, yp: np.ndarray, weights: np.ndarray):
        """Newton steps with the current factorization: ('converged' | 'slow' | 'diverged' | 'failed', y, y')."""
        solve = dense_solve if self.dense else sparse_solve
        last = np.inf
        for iteration in range(MAX_ITERATIONS):
            try:
                r = np.asarray(self.system.residual(t, y, yp, self.p, self.u(t)), float)
            except RECOVERABLE:
                return "failed", y, yp
            dx = solve(self.lu, -r)
            if not (np.all(np.isfinite(r)) and np.all(np.isfinite(dx))):
                return "failed", y, yp
            size = float(np.max(np.abs(dx) / weights, initial=0.0))
            if size >= last:  # growing: at the rounding floor, or a matrix that does not fit the point
                return ("converged" if last <= CONVERGED else "diverged"), y, yp
            self._update(y, yp, dx)
            if size <= self.converged:
                return "converged", y, yp
            if _too_slow(size, last, MAX_ITERATIONS - 1 - iteration, self.converged):
                return "slow", y, yp
            last = size
        return "slow", y, yp


def _too_slow(size: float, last: float, remaining: int, converged: float) -> bool:
    """Whether steps contracting at the rate size/last stay above `converged` for `remaining` more
    iterations (the geometric bound size * rate^remaining / (1 - rate) against `converged`, as
    in Hairer & Wanner's Radau5), or contract by less than SLOW: a fresh Jacobian is then cheaper than the iterations."""
    if not np.isfinite(last):
        return False
    rate = size / last
    return rate > SLOW or size * rate ** remaining / (1.0 - rate) > converged


def _unknown_columns(system: DAESystem, algebraic: np.ndarray, diff: np.ndarray):
    """For dF/dy and dF/dy': the rows, the columns in the unknown vector (z, x') and the entry
    indices of the pattern entries that belong to it (dF/dz and dF/dx')."""
    def select(pattern, chosen: np.ndarray, offset: int):
        position = np.full(pattern.shape[1], -1)
        position[chosen] = offset + np.arange(chosen.size)
        cols = position[np.asarray(pattern.cols, int)]
        take = np.flatnonzero(cols >= 0)
        return np.asarray(pattern.rows, int)[take], cols[take], take

    return select(system.jac_y_pattern, algebraic, 0), select(system.jac_yp_pattern, diff, algebraic.size)
