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
        """The columns of (y, y') (shape (n, m), at the times ts) made consistent."""
        y, yp = np.array(y, float), np.array(yp, float)
        for j, t in enumerate(np.atleast_1d(ts)):
            y[:, j], yp[:, j] = self.point(float(t), y[:, j], yp[:, j])
        return y, yp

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
            jy, jyp = self.system.jac_matrices(t, y, yp, self.p, self.u(t))
            matrix = sp.hstack([jy.tocsc()[:, self.algebraic], jyp.tocsc()[:, self.diff]], format="csc")
            self.lu = dense_lu(matrix.toarray()) if self.dense else sparse_lu(matrix)
        except (*RECOVERABLE, SingularMatrixError):
            self.lu = None
            self.singular += 1
        return self.lu is not None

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
