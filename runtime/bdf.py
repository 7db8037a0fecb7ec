"""Variable-order, variable-step BDF in fixed-leading-coefficient form (DASSL / SUNDIALS IDA).

The history is kept as modified divided differences phi_j (Brenan, Campbell,
Petzold, *Numerical Solution of Initial-Value Problems in DAEs*, SIAM 1996,
ch. 5; Hindmarsh et al., *SUNDIALS*, ACM TOMS 31, 2005, and the IDA user
guide, section 2.1). A step from t_n to t_{n+1} = t_n + h at order k:

1. coefficients psi, alpha, beta, sigma, gamma from the step history; the
   leading coefficient cj = -alpha_s / h with alpha_s = -sum_{j=1..k} 1/j;
2. predictor y(0) = sum_{j=0..k} phi*_j, y'(0) = sum_{j=1..k} gamma_j phi*_j;
3. corrector: Newton on F(t_{n+1}, y(0) + e, y'(0) + cj e) = 0 with the
   matrix dF/dy + cj dF/dy' kept as long as cj stays within a band of the
   value it was factorized at (corrections scaled by 2/(1 + cj/cj_old));
4. local error test C_k ||e|| <= 1 in the weighted RMS norm;
5. order and step selection from the error estimates at k-2, k-1, k, k+1.
"""

from __future__ import annotations

import math

import numpy as np

from .base import DaeSolver, DenseOutput
from .common import EPS, wrms_norm

MAX_ORDER = 5  # highest BDF order (BDF6 and up are not zero-stable)
NEWTON_MAXITER = 4  # corrector iterations per attempt (IDA maxcor)
NEWTON_TOL = 0.33  # converged when rate/(1-rate) * ||delta|| <= this (IDA epcon)
RATE_MAX = 0.9  # a Newton contraction rate above this is a failure
CJ_BAND = (0.6, 1 / 0.6)  # refactorize when cj / cj_factorized leaves this band (IDA XRATE = 0.25)
SLOW_NEWTON = 3  # iterations at or above which the Jacobian is re-evaluated at the next refactorization
MAX_FAILURES = 10  # Newton or error-test failures tolerated in one step
SS_AFTER_CJ_CHANGE = 100.0  # pessimistic rate estimate when cj changed (IDA)
FULL_NEWTON_AFTER = 2  # Newton failures of one step after which the step tries full Newton
FULL_NEWTON_MAXITER = 10  # iterations of that full Newton (Jacobian re-evaluated in each)
SCALAR_TIMES = 4  # dense output at up to this many times computes its weights in Python floats
ALPHA_S = [-sum(1.0 / j for j in range(1, k + 1)) for k in range(MAX_ORDER + 2)]  # alpha_s(k) = -sum 1/j


class BDF(DaeSolver):
    """BDF of orders 1..`max_order` for F(t, y, y') = 0; see the module docstring and `DaeSolver`."""

    def __init__(self, *args, max_order: int = MAX_ORDER, **kwargs):
        super().__init__(*args, **kwargs)
        self.max_order = int(min(max(max_order, 1), MAX_ORDER))
        self._reset_impl()

    def _reset_impl(self) -> None:
        h = self.clip_step(self.initial_step())
        self.h = h
        self.phi = np.zeros((MAX_ORDER + 2, self.n))
        self.phi[0] = self.y
        self.phi[1] = h * self.yp
        # scalar coefficient histories as Python lists: element access is ~10x cheaper than numpy's
        self.psi = [h] + [0.0] * (MAX_ORDER + 1)
        self.alpha = [0.0] * (MAX_ORDER + 2)
        self.beta = [1.0] * (MAX_ORDER + 2)
        self.sigma = [1.0] * (MAX_ORDER + 2)
        self.gamma = [0.0] * (MAX_ORDER + 2)
        self.k, self.k_used, self.h_used, self.ns, self.phase = 1, 0, 0.0, 0, 0
        self.cj, self.cj_last, self.cj_factorized, self.ck = 1.0 / h, 0.0, 0.0, 1.0
        self.LU = None
        self.refresh_jac, self.jac_current = True, False
        self.ss, self.newton_iters = 20.0, 0
        self.inv_scale = 1.0 / self.scale(self.y)
        self.error_weights = self.inv_scale * self.error_mask

    def _jacobian_stale(self) -> None:
        self.LU = None
        self.refresh_jac, self.jac_current = True, False
        self.error_weights = self.inv_scale * self.error_mask

    # ---- 1. coefficients ---------------------------------------------------------------------
    def _set_coefficients(self) -> None:
        """psi, alpha, beta, sigma, gamma, cj and the error constant ck; phi -> phi* (IDA SetCoeffs)."""
        k, h = self.k, self.h
        if h != self.h_used or k != self.k_used:
            self.ns = 0
        self.ns = min(self.ns + 1, self.k_used + 2)
        psi, alpha, beta, sigma, gamma = self.psi, self.alpha, self.beta, self.sigma, self.gamma
        if k + 1 >= self.ns:
            beta[0] = alpha[0] = sigma[0] = 1.0
            gamma[0] = 0.0
            temp1 = h
            for i in range(1, k + 1):
                temp2 = psi[i - 1]
                psi[i - 1] = temp1
                beta[i] = beta[i - 1] * psi[i - 1] / temp2
                temp1 = temp2 + h
                alpha[i] = h / temp1
                sigma[i] = i * sigma[i - 1] * alpha[i]
                gamma[i] = gamma[i - 1] + alpha[i - 1] / h
            psi[k] = temp1
        alpha_s = ALPHA_S[k]
        alpha_0 = -sum(alpha[:k])
        self.cj_last, self.cj = self.cj, -alpha_s / h
        self.ck = max(abs(alpha[k] + alpha_s - alpha_0), alpha[k])
        if self.ns <= k:
            self.phi[self.ns:k + 1] *= np.array(beta[self.ns:k + 1])[:, None]

    def _restore(self) -> None:
        """Undo `_set_coefficients` after a rejected attempt (IDA Restore)."""
        k = self.k
        if self.ns <= k:
            self.phi[self.ns:k + 1] /= np.array(self.beta[self.ns:k + 1])[:, None]
        for j in range(1, k + 1):
            self.psi[j - 1] = self.psi[j] - self.h

    # ---- 2./3. predictor and corrector ---------------------------------------------------------
    def _predict(self) -> tuple[np.ndarray, np.ndarray]:
        k = self.k
        # ufunc methods directly: the ndarray.sum / np.cumsum wrappers cost more than the sums here
        y_pred = np.add.reduce(self.phi[:k + 1], axis=0)
        yp_pred = np.dot(self.gamma[1:k + 1], self.phi[1:k + 1])
        return y_pred, yp_pred

    def _correct(self, t_new: float, y_pred: np.ndarray, yp_pred: np.ndarray) -> np.ndarray | None:
        """The converged correction e, or None; refreshes the Jacobian once if it was stale."""
        if self.cj != self.cj_last:
            self.ss = SS_AFTER_CJ_CHANGE
        ratio = self.cj / self.cj_factorized if self.cj_factorized else 0.0
        refactor = self.LU is None or not CJ_BAND[0] < ratio < CJ_BAND[1]
        if refactor and self.newton_iters >= SLOW_NEWTON:
            self.refresh_jac = True
        for _ in range(2):
            if self.refresh_jac:
                self.refresh_jac = False
                if not self.update_jacobian(t_new, y_pred, yp_pred):
                    return None
                self.jac_current, refactor = True, True
            if refactor:
                self.LU, self.cj_factorized = self.factor(self.cj), self.cj
            if self.LU is not None:
                e = self._newton(t_new, y_pred, yp_pred)
                if e is not None:
                    return e
            if self.jac_current:
                return None
            self.refresh_jac = True
        return None

    def _full_newton(self, t_new: float, y_pred: np.ndarray, yp_pred: np.ndarray) -> np.ndarray | None:
        """Newton with the Jacobian of each iterate; the correction e, or None.

        The simplified iteration (one Jacobian, IDA's four iterations) fails at every h when the
        algebraic equations alone are strongly nonlinear at the point (a steep table inverted in
        a torn loop): shrinking h does not make them more linear. After FULL_NEWTON_AFTER failed
        attempts of a step, each iterate gets its own Jacobian (quadratic convergence), with up
        to FULL_NEWTON_MAXITER iterations, as a nested solver of the algebraic loop would do.
        Converged by IDA's test on the estimated remaining error, rate/(1 - rate)*||delta|| <=
        NEWTON_TOL with rate = ||delta_m|| / ||delta_{m-1}||, from the second iteration on."""
        cj, inv_scale = self.cj, self.inv_scale
        e = np.zeros_like(y_pred)
        norm_old = math.inf
        for m in range(FULL_NEWTON_MAXITER):
            y, yp = y_pred + e, yp_pred + cj * e
            r = self.fun(t_new, y, yp)
            if r is None or not self.update_jacobian(t_new, y, yp):
                return None
            lu = self.factor(cj)
            if lu is None:
                return None
            self.LU, self.cj_factorized, self.jac_current = lu, cj, True
            delta = self.solve_lu(lu, -r)
            e = e + delta
            norm = wrms_norm(delta, inv_scale)
            if not math.isfinite(norm):
                return None
            rate = norm / norm_old
            if m > 0 and rate < 1.0 and rate / (1.0 - rate) * norm <= NEWTON_TOL:
                self.newton_iters = FULL_NEWTON_MAXITER  # the next step re-evaluates the Jacobian
                return e
            norm_old = norm
        self.note_stalled_newton(t_new, delta, inv_scale)
        return None

    def _newton(self, t_new: float, y_pred: np.ndarray, yp_pred: np.ndarray) -> np.ndarray | None:
        """Simplified Newton with the IDA convergence-rate test; the correction e or None."""
        cj = self.cj
        damp = 2.0 / (1.0 + cj / self.cj_factorized) if cj != self.cj_factorized else 1.0
        inv_scale, fun, solve, lu = self.inv_scale, self.fun, self.solve_lu, self.LU
        e = None
        y, yp = y_pred, yp_pred
        norm_0 = 0.0
        for m in range(NEWTON_MAXITER):
            r = fun(t_new, y, yp)
            if r is None:
                return None
            delta = solve(lu, -r)
            if damp != 1.0:
                delta *= damp
            e = delta if e is None else e + delta
            y = y_pred + e
            yp = yp_pred + cj * e
            norm = wrms_norm(delta, inv_scale)
            if not math.isfinite(norm):
                return None
            if m == 0:
                norm_0 = norm
                # |y_pred| * inv_scale < 1/rtol, so the exact test is needed only below 200 eps/rtol
                if norm <= 200 * EPS / self.rtol and norm <= 100 * EPS * wrms_norm(y_pred, inv_scale):
                    self.newton_iters = 1
                    return e
            else:
                rate = (norm / norm_0) ** (1.0 / m)
                if rate > RATE_MAX:
                    self.note_stalled_newton(t_new, delta, inv_scale)
                    return None
                self.ss = rate / (1.0 - rate)
            if self.ss * norm <= NEWTON_TOL:
                self.newton_iters = m + 1
                return e
        self.note_stalled_newton(t_new, delta, inv_scale)
        return None

    # ---- 4. error test ------------------------------------------------------------------------
    def _error_test(self, e: np.ndarray) -> tuple[bool, dict]:
        """Local error test and the estimates at orders k-2..k (IDA TestError)."""
        k, w, sigma = self.k, self.error_weights, self.sigma
        e_norm = wrms_norm(e, w)
        est = {"err_k": sigma[k] * e_norm, "knew": k, "err_km1": np.inf, "terr_km1": np.inf}
        est["terr_k"] = (k + 1) * est["err_k"]
        if k > 1:
            delta = self.phi[k] + e
            est["err_km1"] = sigma[k - 1] * wrms_norm(delta, w)
            est["terr_km1"] = k * est["err_km1"]
            if k > 2:
                delta = delta + self.phi[k - 1]
                terr_km2 = (k - 1) * sigma[k - 2] * wrms_norm(delta, w)
                if max(est["terr_km1"], terr_km2) <= est["terr_k"]:
                    est["knew"] = k - 1
            elif est["terr_km1"] <= 0.5 * est["terr_k"]:
                est["knew"] = k - 1
        return self.ck * e_norm <= 1.0, est

    def _after_error_failure(self, n_fail: int, est: dict) -> None:
        """New order and step after the n-th error-test failure of this step (IDA)."""
        self.phase = 1
        if n_fail == 1:
            err = est["err_km1"] if est["knew"] < self.k else est["err_k"]
            self.k = est["knew"]
            ratio = 0.9 * (2 * err + 1e-4) ** (-1.0 / (self.k + 1))
            self.h *= min(0.9, max(0.25, ratio))
        elif n_fail == 2:
            self.k = est["knew"]
            self.h *= 0.25
        else:
            self.k = 1
            self.h *= 0.25

    # ---- 5. step completion, order and step selection ----------------------------------------
    def _select_order(self, e: np.ndarray, est: dict, k_diff: int) -> float:
        """Choose the next order (sets self.k) and return the error estimate at that order."""
        k = self.k
        if est["knew"] == k - 1:
            self.k = k - 1
            return est["err_km1"]
        if k == self.max_order or k + 1 >= self.ns or k_diff == 1:
            return est["err_k"]
        terr_kp1 = wrms_norm(e - self.phi[k + 1], self.error_weights)
        err_kp1 = terr_kp1 / (k + 2)
        if k == 1:
            raise_order = terr_kp1 < 0.5 * est["terr_k"]
        elif est["terr_km1"] <= min(est["terr_k"], terr_kp1):
            self.k = k - 1
            return est["err_km1"]
        else:
            raise_order = terr_kp1 < est["terr_k"]
        if raise_order:
            self.k = k + 1
            return err_kp1
        return est["err_k"]

    def _next_step_size(self, err: float) -> None:
        """h for the next step from the error estimate at the new order (IDA CompleteStep)."""
        ratio = (2 * err + 1e-4) ** (-1.0 / (self.k + 1))
        if ratio >= 2.0:
            self.h *= 2.0
        elif ratio <= 1.0:
            self.h *= max(0.5, min(0.9, ratio))

    def _complete_step(self, t_new: float, e: np.ndarray, yp_pred: np.ndarray, est: dict) -> None:
        k_diff = self.k - self.k_used
        self.k_used, self.h_used = self.k, self.h
        if est["knew"] == self.k - 1 or self.k == self.max_order:
            self.phase = 1
        if self.phase == 0:
            if self.steps >= 1:
                self.k = min(self.k + 1, self.max_order)
                self.h *= 2.0
        else:
            self._next_step_size(self._select_order(e, est, k_diff))
        ku = self.k_used
        if ku < self.max_order:
            self.phi[ku + 1] = e
        phi = self.phi
        phi[ku] += e
        for j in range(ku - 1, -1, -1):  # phi_j += phi_{j+1}: row adds, 4x cheaper than a reversed accumulate
            phi[j] += phi[j + 1]
        self.t = t_new
        self.y = self.phi[0].copy()
        self.yp = yp_pred + self.cj * e
        self.inv_scale = 1.0 / (self.rtol * np.abs(self.y) + self.atol)  # `scale`, inlined
        self.error_weights = self.inv_scale * self.error_mask
        self.jac_current = False

    def _step_impl(self) -> tuple[bool, str | None]:
        n_newton_fail = n_error_fail = 0
        while True:
            self.h = self.clip_step(self.h)
            if self.h < self.min_step():
                return False, self._failure_message("step size too small")
            self._set_coefficients()
            self.jac_current = False  # a Jacobian from an earlier attempt counts as stale
            t_new = self.t + self.h
            y_pred, yp_pred = self._predict()
            e = self._correct(t_new, y_pred, yp_pred)
            if e is None and n_newton_fail >= FULL_NEWTON_AFTER:
                e = self._full_newton(t_new, y_pred, yp_pred)
            if e is None:
                self._restore()
                self.rejected += 1
                n_newton_fail += 1
                self.phase = 1
                if n_newton_fail >= MAX_FAILURES:
                    return False, self._failure_message("Newton iteration failed repeatedly")
                self.h *= 0.25
                continue
            ok, est = self._error_test(e)
            if not ok:
                self._restore()
                self.rejected += 1
                n_error_fail += 1
                if n_error_fail >= MAX_FAILURES:
                    return False, self._failure_message("error test failed repeatedly")
                self._after_error_failure(n_error_fail, est)
                continue
            self._complete_step(t_new, e, yp_pred, est)
            return True, None

    def _failure_message(self, what: str) -> str:
        detail = f"; last problem: {self.last_error}" if self.last_error else ""
        return f"BDF: {what} at t={self.t:.10g} (h={self.h:.3g}){detail}"

    def _dense_output_impl(self) -> "BdfDenseOutput":
        k = max(self.k_used, 1)
        return BdfDenseOutput(self.t_old, self.t, self.phi[:k + 1].copy(), list(self.psi[:k + 1]))


class BdfDenseOutput(DenseOutput):
    """The BDF interpolating polynomial through the last k+1 points, from the divided differences phi.

    y(t) = sum_j c_j(t) phi_j, y'(t) = sum_j d_j(t) phi_j with the recursions of IDA's IDAGetSolution.
    """

    def __init__(self, t_old: float, t: float, phi: np.ndarray, psi: list[float]):
        super().__init__(t_old, t)
        self.phi = phi
        self.psi = psi

    def _call_impl(self, t: np.ndarray):
        # the recursions give the weights of the phi_j at each time; y and y' are then one
        # product with phi each. The weights of a few times are cheaper in Python floats
        # than in numpy (the recorder asks for about one time per step).
        scalar = t.ndim == 0
        times = np.atleast_1d(t)
        if times.size <= SCALAR_TIMES:
            weights = [self._weights(float(s)) for s in times]
            c_all = np.array([w[0] for w in weights]).T
            d_all = np.array([w[1] for w in weights]).T
        else:
            c_all, d_all = self._weights_array(times - self.t)
        y = self.phi.T @ c_all
        yp = self.phi.T @ d_all
        if scalar:
            return y[:, 0], yp[:, 0]
        return y, yp

    def _weights(self, s: float) -> tuple[list[float], list[float]]:
        """Weights c_j(s), d_j(s) of phi_j in y(s) and y'(s) (IDAGetSolution's recursion)."""
        psi = self.psi
        delta = s - self.t
        c, d, gam = 1.0, 0.0, delta / psi[0]
        cs, ds = [1.0], [0.0]
        for j in range(1, len(self.phi)):
            d = d * gam + c / psi[j - 1]
            c = c * gam
            gam = (delta + psi[j - 1]) / psi[j]
            cs.append(c)
            ds.append(d)
        return cs, ds

    def _weights_array(self, delta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`_weights` for an array of times (offsets delta from t), shape (k + 1, m) each."""
        k = len(self.phi) - 1
        c_all = np.empty((k + 1, delta.size))
        d_all = np.empty((k + 1, delta.size))
        c_all[0], d_all[0] = 1.0, 0.0
        c, d = c_all[0], d_all[0]
        gam = delta / self.psi[0]
        for j in range(1, k + 1):
            d = d * gam + c / self.psi[j - 1]
            c = c * gam
            gam = (delta + self.psi[j - 1]) / self.psi[j]
            c_all[j], d_all[j] = c, d
        return c_all, d_all
