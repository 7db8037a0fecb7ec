"""Radau IIA of order 5 for the implicit index-1 DAE F(t, y, y') = 0 (after RADAU5).

Hairer & Wanner, *Solving Ordinary Differential Equations II*, 2nd ed., Springer 1996:
sec. IV.8 (implementation: simplified Newton, transformation to a real and a
complex system, error estimate, step control) and sec. VI.1 (index-1 DAEs).

With stage increments Z_i = Y_i - y_n (i = 1, 2, 3) the collocation
polynomial has derivatives Y'_i = (1/h) sum_j (A^{-1})_ij Z_j at the nodes c_i,
and the stage equations are F(t_n + c_i h, y_n + Z_i, Y'_i) = 0. Simplified
Newton with J_y = dF/dy, J_yp = dF/dy' frozen at (t_n, y_n, y'_n) solves

    (I (x) J_y + (1/h) A^{-1} (x) J_yp) dZ = -F(Z).

With A^{-1} = T Lambda T^{-1}, Lambda = diag(gamma, [[alpha, beta], [-beta, alpha]]),
and W = (T^{-1} (x) I) Z, this splits into one real system with the matrix
J_y + (gamma/h) J_yp and one complex system with J_y + ((alpha - i beta)/h) J_yp.

Error estimate. RADAU5 for M y' = f uses err = (gamma/h M - J)^{-1} [f(t_n, y_n) + M e(Z)/h]
with e(Z) = sum_i e_i Z_i (the embedded formula of order 3). Writing F = M y' - f,
M = J_yp, -J = J_y and f(t_n, y_n) = M y'_n, the same estimate in implicit form is

    err = (J_y + (gamma/h) J_yp)^{-1} J_yp (y'_n + e(Z)/h),

which for an ODE F = y' - f(t, y) is exactly RADAU5's. Algebraic components get
their error through the coupling in the matrix (index 1). After a rejected step
the estimate is refined as in RADAU5 by one more solve with the right-hand side
J_yp (y'_n + e(Z)/h) - F(t_n, y_n + err, y'_n) (the implicit form of f(t_n, y_n + err) + M e(Z)/h).

Step control: Gustafsson's predictive controller (IV.8, (8.21)) with the safety factor
0.9 (2 kmax + 1)/(2 kmax + k) of RADAU5. Newton stops when theta/(1 - theta) ||dW|| < tol,
where theta is the contraction rate; the first iteration uses the previous step's factor
(RADAU5's FACCON), so linear problems converge in one iteration. The iteration is given up
when theta >= 1, or, from the third iteration on, when theta^(kmax-k)/(1-theta) ||dW|| > tol
predicts no convergence in time (RADAU5 applies that test from the second: the first
contraction estimate, from an extrapolated start, is pessimistic for fast algebraic
variables, e.g. the forces of an index-reduced pendulum, and made Radau reject most
steps there). J is re-evaluated only
after a slow Newton (rate > 1e-3 with more than two iterations) or a failed one; as in
scipy's Radau an accepted step keeps h and its two LU factorizations unless the controller
asks for a growth of 1.2 or more.
"""

from __future__ import annotations

import numpy as np

from .base import DaeSolver, DenseOutput
from .common import EPS, wrms_norm

SQ6 = np.sqrt(6.0)
C = np.array([(4 - SQ6) / 10, (4 + SQ6) / 10, 1.0])  # collocation nodes
A = np.array([[(88 - 7 * SQ6) / 360, (296 - 169 * SQ6) / 1800, (-2 + 3 * SQ6) / 225],
              [(296 + 169 * SQ6) / 1800, (88 + 7 * SQ6) / 360, (-2 - 3 * SQ6) / 225],
              [(16 - SQ6) / 36, (16 + SQ6) / 36, 1 / 9]])  # Radau IIA Butcher matrix
A_INV = np.linalg.inv(A)
E = np.array([-13 - 7 * SQ6, -13 + 7 * SQ6, -1.0]) / 3  # embedded error weights (RADAU5 DD1..DD3)
NEWTON_MAXITER = 6  # simplified Newton iterations per attempt
MIN_FACTOR = 0.2  # smallest step-size ratio after a rejection
MAX_FACTOR = 10.0  # largest step-size ratio
KEEP_FACTOR = 1.2  # an accepted step keeps h and its LU unless the controller asks for this ratio or more
NOISE_NORM = 1.0  # weighted correction under which a stalled Newton may be at rounding level (`_at_noise_floor`)
SLOW_RATE = 1e-3  # a converged Newton slower than this asks for a fresh Jacobian
SPARSE_ABOVE = 80  # sparse Newton matrices larger than this use SuperLU: Radau refactorizes often, and
# in complex arithmetic; on mass chains dense LAPACK LU lost from n ~ 80 (n = 129: 0.22 s against 0.15 s)


def _transformation() -> tuple[np.ndarray, np.ndarray, float, complex]:
    """T, T^{-1}, gamma and alpha - i beta with T^{-1} A^{-1} T = diag(gamma, [[alpha, beta], [-beta, alpha]])."""
    values, vectors = np.linalg.eig(A_INV)
    real = int(np.argmin(np.abs(values.imag)))
    cplx = int(np.argmax(values.imag))
    v_real = vectors[:, real].real
    v = vectors[:, cplx]
    t = np.column_stack([v_real / np.linalg.norm(v_real), v.real, v.imag])
    t_inv = np.linalg.inv(t)
    lam = t_inv @ A_INV @ t
    return t, t_inv, float(lam[0, 0]), complex(lam[1, 1], -lam[1, 2])


T, T_INV, GAMMA, MU_COMPLEX = _transformation()
P = np.linalg.inv(np.vander(C, 4, increasing=True)[:, 1:])  # Z -> coefficients of s, s^2, s^3


def predict_factor(h: float, h_old: float | None, err: float, err_old: float | None) -> float:
    """Gustafsson's predictive step-size ratio (Hairer & Wanner II, IV.8, eq. (8.21))."""
    if err == 0:
        return MAX_FACTOR
    multiplier = 1.0
    if err_old is not None and h_old is not None and err_old > 0:
        multiplier = h / h_old * (err_old / err) ** 0.25
    return min(1.0, multiplier) * err ** -0.25


class Radau(DaeSolver):
    """Radau IIA (order 5, stiffly accurate, L-stable) for F(t, y, y') = 0; see the module docstring."""

    sparse_above = SPARSE_ABOVE

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self.newton_tol = max(10 * EPS / self.rtol, min(0.03, self.rtol ** 0.5))
        self._reset_impl()

    def _reset_impl(self) -> None:
        self.h = self.clip_step(self.initial_step())
        self.h_old = self.err_old = None
        self.lu_real = self.lu_complex = None
        self.jac_current = self.have_jac = False
        self.faccon = 1.0
        self.dense = None

    def _jacobian_stale(self) -> None:
        self.lu_real = self.lu_complex = None
        self.jac_current = self.have_jac = False

    def _factorize(self, h: float) -> bool:
        self.lu_real = self.factor(GAMMA / h)
        self.lu_complex = self.factor(MU_COMPLEX / h) if self.lu_real is not None else None
        return self.lu_real is not None and self.lu_complex is not None

    def _stage_residuals(self, t: float, h: float, Z: np.ndarray) -> np.ndarray | None:
        """F at the three stages, shape (3, n), or None if an evaluation failed."""
        yp_stages = (A_INV @ Z) / h
        out = np.empty_like(Z)
        for i in range(3):
            r = self.fun(t + C[i] * h, self.y + Z[i], yp_stages[i])
            if r is None:
                return None
            out[i] = r
        return out

    def _solve_collocation(self, h: float, Z0: np.ndarray, inv_scale: np.ndarray):
        """Simplified Newton in the transformed variables; (converged, iterations, Z, rate).

        Converged when rate/(1-rate) * ||dW|| < tol; in the first iteration the factor
        rate/(1-rate) of the previous step is used, relaxed by ^0.8 (RADAU5's FACCON), so a
        linear problem converges in one iteration.
        """
        W = T_INV @ Z0
        Z = Z0
        norm_old, rate = None, None
        self.faccon = max(self.faccon, EPS) ** 0.8
        for k in range(NEWTON_MAXITER):
            F = self._stage_residuals(self.t, h, Z)
            if F is None:
                return False, k + 1, Z, rate
            G = T_INV @ F
            dW = np.empty_like(W)
            dW[0] = self.solve_lu(self.lu_real, -G[0])
            dw_complex = self.solve_lu(self.lu_complex, -(G[1] + 1j * G[2]))
            dW[1], dW[2] = dw_complex.real, dw_complex.imag
            norm = wrms_norm(dW, inv_scale)
            if not np.isfinite(norm):
                return False, k + 1, Z, rate
            if norm_old is not None:
                rate = norm / norm_old
                if rate >= 1 or (k >= 2 and rate ** (NEWTON_MAXITER - k) / (1 - rate) * norm > self.newton_tol):
                    if self._at_noise_floor(norm, dW, inv_scale):
                        return True, k + 1, T @ (W + dW), rate
                    self.note_stalled_newton(self.t + h, (T @ dW)[2], inv_scale)
                    return False, k + 1, Z, rate
                self.faccon = rate / (1 - rate)
            W = W + dW
            Z = T @ W
            if norm == 0 or self.faccon * norm < self.newton_tol:
                return True, k + 1, Z, rate
            norm_old = norm
        self.note_stalled_newton(self.t + h, (T @ dW)[2], inv_scale)
        return False, NEWTON_MAXITER, Z, rate

    def _at_noise_floor(self, norm: float, dW: np.ndarray, inv_scale: np.ndarray) -> bool:
        """Whether a stalled iteration has reached the rounding level of the stage equations.

        At tight tolerances the corrections of the algebraic variables that index reduction
        made functions of y' (accelerations, forces: in the original DAE of index 2 or 3)
        cannot fall below the rounding error of F amplified by the Newton matrix, which grows
        like 1/h^k for them (Hairer & Wanner II, sec. VII.4: RADAU5 relaxes their weights by
        h and h^2 for this). Their corrections then go up and down at that level and the rate
        estimate is meaningless, while the differential components, which the error test
        measures, have converged: the iteration is accepted when those corrections are below
        the Newton tolerance and the whole correction is within the error tolerance (weighted
        norm below NOISE_NORM). Without it Radau at rtol 1e-10 reduced h to 1e-16 on Andrews'
        squeezer and on the transistor amplifier.
        """
        if norm >= NOISE_NORM or self.error_mask.all():
            return False
        return wrms_norm(dW, inv_scale * self.error_mask) < self.newton_tol

    def _newton_with_refresh(self, h: float, Z0: np.ndarray, inv_scale: np.ndarray):
        """Collocation solve; on failure with a stale Jacobian, re-evaluate it at (t_n, y_n) once."""
        while True:
            ok = True
            if self.lu_real is None:
                ok = self._factorize(h)
            if ok:
                converged, n_iter, Z, rate = self._solve_collocation(h, Z0, inv_scale)
                if converged:
                    return True, n_iter, Z, rate
            if self.jac_current:
                return False, 0, Z0, None
            self.lu_real = None
            self.jac_current = self.update_jacobian(self.t, self.y, self.yp)
            if not self.jac_current:
                return False, 0, Z0, None

    def _error(self, h: float, Z: np.ndarray, refine: bool) -> np.ndarray:
        """The RADAU5 error estimate in implicit form (module docstring); refined after a rejection."""
        ze = (E @ Z) / h
        rhs = self.newton.matvec_yp(self.yp + ze)
        err = self.solve_lu(self.lu_real, rhs)
        if refine:
            r = self.fun(self.t, self.y + err, self.yp)
            if r is not None:
                err = self.solve_lu(self.lu_real, rhs - r)
        return err

    def _initial_guess(self, h: float) -> np.ndarray:
        """Stage increments extrapolated from the last collocation polynomial.

        At the start (or a restart) there is no polynomial yet: Z_i = c_i h y'_n, the tangent.
        RADAU5 starts from Z = 0, which for y' = f(y) costs nothing, but in the implicit form
        Z = 0 means stage derivatives y' = 0; with F nonlinear in y' (the differentiated
        constraints of an index-reduced pendulum hold der(x)^2) the simplified Newton then
        corrects the algebraic components back and forth by the same amount, its rate
        estimate is 1, and no step size can make it converge.
        """
        if self.dense is None:
            return np.outer(h * C, self.yp)
        return self.dense.increments(self.t + h * C, self.y)

    def _step_impl(self) -> tuple[bool, str | None]:
        if not self.have_jac and not self._fresh_jacobian():
            return False, self._failure_message("Jacobian evaluation failed")
        h = self.clip_step(self.h)
        rejected = False
        while True:
            if h < self.min_step():
                return False, self._failure_message("step size too small", h)
            if h != self.h:
                self.lu_real = None
            self.h = h
            converged, n_iter, Z, rate = self._newton_with_refresh(h, self._initial_guess(h),
                                                                   1.0 / self.scale(self.y))
            if not converged:
                self.rejected += 1
                h = self.clip_step(0.5 * h)
                self.lu_real, rejected = None, True
                continue
            y_new = self.y + Z[2]
            err = self._error(h, Z, refine=rejected or self.dense is None)
            err_scale = self.atol + self.rtol * np.maximum(np.abs(self.y), np.abs(y_new))
            err_norm = wrms_norm(err, self.error_mask / err_scale)
            safety = 0.9 * (2 * NEWTON_MAXITER + 1) / (2 * NEWTON_MAXITER + n_iter)
            if not np.isfinite(err_norm) or err_norm > 1:
                factor = predict_factor(h, self.h_old, err_norm, self.err_old) if np.isfinite(err_norm) else 0
                self.rejected += 1
                h = self.clip_step(h * max(MIN_FACTOR, safety * factor))
                self.lu_real, rejected = None, True
                continue
            self._accept(h, Z, y_new, err_norm, safety, n_iter, rate)
            return True, None

    def _accept(self, h, Z, y_new, err_norm, safety, n_iter, rate) -> None:
        """Move to t + h, build the dense output, choose the next h and whether to refresh J and LU."""
        factor = min(MAX_FACTOR, safety * predict_factor(h, self.h_old, err_norm, self.err_old))
        recompute_jac = n_iter > 2 and rate is not None and rate > SLOW_RATE
        if not recompute_jac and factor < KEEP_FACTOR:
            factor = 1.0
        y_old = self.y
        self.dense = RadauDenseOutput(self.t, self.t + h, y_old, P @ Z)
        self.t = self.t + h
        self.y = y_new
        self.yp = (A_INV[2] @ Z) / h
        self.h_old, self.err_old = h, err_norm
        self.h = h * factor
        self.jac_current = False
        if recompute_jac:
            self._fresh_jacobian()
        if factor != 1.0:
            self.lu_real = None

    def _fresh_jacobian(self) -> bool:
        self.lu_real = None
        self.jac_current = self.update_jacobian(self.t, self.y, self.yp)
        self.have_jac = self.have_jac or self.jac_current
        return self.jac_current

    def _failure_message(self, what: str, h: float | None = None) -> str:
        detail = f"; last problem: {self.last_error}" if self.last_error else ""
        return f"Radau: {what} at t={self.t:.10g} (h={self.h if h is None else h:.3g}){detail}"

    def _dense_output_impl(self) -> "RadauDenseOutput":
        return self.dense


class RadauDenseOutput(DenseOutput):
    """The collocation polynomial y(t_old + s h) = y_old + sum_k Q_k s^k (k = 1..3) and its derivative."""

    def __init__(self, t_old: float, t: float, y_old: np.ndarray, Q: np.ndarray):
        super().__init__(t_old, t)
        self.h = t - t_old
        self.y_old = y_old
        self.Q = Q  # shape (3, n): coefficients of s, s^2, s^3

    def _call_impl(self, t: np.ndarray):
        # (m x 3) powers of s times the (3 x n) coefficients: one small matmul each for y and y';
        # broadcasting (n, 1) against (m,) instead runs numpy's inner loop over m = 1..3 only
        s = (np.atleast_1d(t) - self.t_old) / self.h
        y = (self.y_old + _powers(s) @ self.Q).T
        yp = ((np.column_stack([np.ones_like(s), 2 * s, 3 * s * s]) / self.h) @ self.Q).T
        if t.ndim == 0:
            return y[:, 0], yp[:, 0]
        return y, yp

    def increments(self, t: np.ndarray, y_ref: np.ndarray) -> np.ndarray:
        """y(t_i) - y_ref for the times t_i, shape (len(t), n): the stage increments of a next step."""
        s = (np.asarray(t, float) - self.t_old) / self.h
        return _powers(s) @ self.Q + (self.y_old - y_ref)


def _powers(s: np.ndarray) -> np.ndarray:
    """The rows (s, s^2, s^3) for the times s, shape (len(s), 3)."""
    return np.column_stack([s, s * s, s * s * s])
