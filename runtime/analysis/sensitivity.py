"""Forward sensitivities s_j = dy/dp_j of F(t, y, y', p) = 0 by the staggered corrector method.

Differentiating F = 0 by a parameter p_j gives the linear sensitivity DAE

    F_y s_j + F_y' s_j' + F_p e_j = 0,                                            (1)

integrated by the same method and on the same steps as the state (Caracotsios & Stewart,
Comput. Chem. Eng. 9, 1985; Maly & Petzold, Appl. Numer. Math. 20, 1996; the staggered
corrector of Feehery, Tolsma & Barton, Appl. Numer. Math. 25, 1997, as in SUNDIALS IDAS):

- BDF: once the state corrector of a step has converged, (1) is discretized with the step's
  own formula, s' = s'_pred + cj (s - s_pred), and solved by a corrector iteration with the
  state's Newton matrix (possibly older, its LU reused) on residuals evaluated with the exact
  Jacobians F_y, F_y' (generated code) and dF/dp (generated symbolically, `DAESystem.jac_p`)
  at the new point, so it converges to the exact solution of the discretized (1); when it
  does not converge in a few iterations the exact matrix is factorized (staggered direct).
  The history of s is kept as divided differences beside the state's, scaled by the same
  coefficients, so s has the interpolant of y.
- Radau IIA: the collocation equations of (1) at the three stages, with the Jacobians at the
  stage points, solved by the same simplified Newton (the state's two LUs, transformed
  variables); the stage values give s at the step end and its collocation polynomial.

Sensitivities are not in the error test (IDAS's default `errconS = false`): they follow
the steps of the state, whose accuracy they share. Consistent initial sensitivities come
from differentiating the initialization problem (F = 0, the initial equations, fixed start
values y_i = start_i(p)). At events the sensitivities of the states are continuous unless
the event time depends on p: then s_x+ = s_x- + (x'- - x'+) dtau/dp, with
dtau/dp = -(g_y s + g_y' s' + g_p) / (dg/dt) for a state event of indicator g, and from the
schedule for a time event (Hiskens & Pai, IEEE TCAS-I 47, 2000); a `reinit` and a change of a
discrete variable are refused with a message. A switch of a state set's dummies
(`runtime.stateselect`) changes only which rows tie y[der(w)] to y'[w]: s keeps its history
and (1) is read from the new system. After
every restart and at every output time, s of the algebraic variables and s' are solved from
(1) with s of the states held.

Parameters bound to others (`param_update`) and start values that depend on parameters
are differentiated by central differences of those generated functions (their bindings
are the user's expressions: linear ones are exact to rounding).
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from ..bdf import BDF, MAX_ORDER, BdfDenseOutput
from ..common import DENSE_LIMIT, NewtonMatrix, SingularMatrixError, wrms_norm
from ..events import EventError
from ..loop import Run
from ..radau import A_INV, C as C_NODES, P, T, T_INV, Radau, RadauDenseOutput
from ..simulate import simulate
from ..system import DAESystem

CORRECTOR_ITERS = 4  # staggered corrector iterations before the exact matrix is factorized
CORRECTOR_TOL = 1e-3  # converged when the error left is estimated this small in the error weights
FD_STEP = 2.0 ** -20  # relative step of the central differences of param_update, start values, outputs


class SensitivityError(EventError):
    """Sensitivities cannot follow the run (a reinit, a discrete change, a change of states)."""


def _fd_step(value: float) -> float:
    """A power of two near FD_STEP * max(1, |value|): value +- h is exact in floating point."""
    return float(2.0 ** np.round(np.log2(FD_STEP * max(1.0, abs(value)))))


class SensitivityProblem:
    """The pieces of (1) for chosen free parameters: dF/dp_free, consistent s, initial s."""

    def __init__(self, system: DAESystem, names: list[str], p: np.ndarray):
        if system.jac_p is None:
            raise ValueError("this compiled model has no dF/dp (compiled by an older mphlang): compile it again")
        index = {name: i for i, name in enumerate(system.param_names)}
        self.system, self.names = system, list(names)
        self.columns = [index[name] for name in names]
        self.n, self.np = system.n, len(names)
        self.D = self._parameter_chain(np.asarray(p, float))
        self.diff = np.flatnonzero(np.asarray(system.differential, bool))
        self.alg = np.flatnonzero(~np.asarray(system.differential, bool))
        self.matrix = NewtonMatrix(system.jac_y_pattern, system.jac_yp_pattern, self.n)
        self.scale_p = np.array([abs(p[k]) if p[k] != 0 else 1.0 for k in self.columns])
        self._scatter = None

    def for_system(self, system: DAESystem) -> SensitivityProblem:
        """The same problem on `system`, another choice of a state set's dummies (same y, same
        patterns, other rows linking y[der(w)] = y'[w] and other differential components)."""
        if system is self.system:
            return self
        problem = object.__new__(SensitivityProblem)
        problem.__dict__.update(self.__dict__)
        problem.system = system
        problem.diff = np.flatnonzero(np.asarray(system.differential, bool))
        problem.alg = np.flatnonzero(~np.asarray(system.differential, bool))
        problem.matrix = NewtonMatrix(system.jac_y_pattern, system.jac_yp_pattern, self.n)
        return problem

    def _parameter_chain(self, p: np.ndarray) -> np.ndarray:
        """D = dp/dp_free (len(p) x np): the free columns, through `param_update` for bound parameters."""
        update = self.system.param_update
        D = np.zeros((len(p), self.np))
        for j, k in enumerate(self.columns):
            h = _fd_step(p[k])
            if update is None:
                D[k, j] = 1.0
                continue
            plus, minus = p.copy(), p.copy()
            plus[k] += h
            minus[k] -= h
            D[:, j] = (np.asarray(update(plus), float) - np.asarray(update(minus), float)) / (2 * h)
        return D

    def f_p(self, t, y, yp, p, u) -> np.ndarray:
        """dF/dp_free at a point (n x np): the pattern's values scattered by a matrix built once."""
        values = np.asarray(self.system.jac_p.values(t, y, yp, p, u), float)
        if self._scatter is None:
            self._scatter = _Scatter(self.system.jac_p.pattern, self.D)
        return self._scatter(values)

    def jacobians(self, t, y, yp, p, u) -> NewtonMatrix:
        jy, jyp = self.system.jacobian(t, y, yp, p, u)
        self.matrix.set_values(jy, jyp)
        return self.matrix

    def residual(self, matrix: NewtonMatrix, S, Sp, Fp) -> np.ndarray:
        """F_y S + F_y' S' + F_p (n x np), with the Jacobians last set on `matrix`."""
        return _matmul(matrix.matrix(1.0, "yp"), Sp) + _matmul(matrix.matrix(0.0), S) + Fp

    def weights(self, S: np.ndarray, rtol: float, atol: np.ndarray) -> np.ndarray:
        """1 / (rtol |s| + atol / |p|): IDAS's sensitivity error weights (atolS = atol / pbar)."""
        return 1.0 / (rtol * np.abs(S) + atol[:, None] / self.scale_p[None, :])

    def consistent(self, t, y, yp, p, u, S) -> tuple[np.ndarray, np.ndarray]:
        """(S, S') with S of the states held and S of the algebraic variables and S' of the states
        solved from (1): [F_y'[:, x]  F_y[:, z]] [S'_x; S_z] = -(F_y[:, x] S_x + F_p)."""
        matrix = self.jacobians(t, y, yp, p, u)
        Jy, Jyp = _dense_or_sparse(matrix.matrix(0.0)), _dense_or_sparse(matrix.matrix(1.0, "yp"))
        S = np.array(S, float)
        rhs = -(_matmul(_columns(Jy, self.diff), S[self.diff]) + self.f_p(t, y, yp, p, u))
        M = _hstack(_columns(Jyp, self.diff), _columns(Jy, self.alg))
        x = _solve(M, rhs)
        Sp = np.zeros_like(S)
        Sp[self.diff] = x[:len(self.diff)]
        S[self.alg] = x[len(self.diff):]
        return S, Sp

    def initial(self, t0, y, yp, p, u) -> tuple[np.ndarray, np.ndarray]:
        """(S, S') at t0 from the differentiated initialization problem (module docstring)."""
        system = self.system
        fixed = np.flatnonzero(np.asarray(system.fixed, bool))
        free = np.flatnonzero(~np.asarray(system.fixed, bool))
        S = np.zeros((self.n, self.np))
        S[fixed] = self._start_sensitivities(p)[fixed]
        matrix = self.jacobians(t0, y, yp, p, u)
        Jy, Jyp = _dense_or_sparse(matrix.matrix(0.0)), _dense_or_sparse(matrix.matrix(1.0, "yp"))
        rows_y, rows_yp, rows_p = [Jy], [Jyp], [self.f_p(t0, y, yp, p, u)]
        if system.init_residual is not None:
            gy, gyp = system.init_jacobian(t0, y, yp, p, u)
            rows_y.append(_dense_or_sparse(system.init_y_pattern.matrix(np.asarray(gy, float))))
            rows_yp.append(_dense_or_sparse(system.init_yp_pattern.matrix(np.asarray(gyp, float))))
            jac = system.jac_p
            rows_p.append(_product(jac.init_pattern, np.asarray(jac.init_values(t0, y, yp, p, u), float), self.D))
        Ry, Ryp, Rp = _vstack(rows_y), _vstack(rows_yp), np.vstack(rows_p)
        rhs = -(Rp + _matmul(_columns(Ry, fixed), S[fixed]))
        x = _least_squares(_hstack(_columns(Ry, free), _columns(Ryp, self.diff)), rhs)
        S[free] = x[:len(free)]
        Sp = np.zeros_like(S)
        Sp[self.diff] = x[len(free):]
        return S, Sp

    def _start_sensitivities(self, p: np.ndarray) -> np.ndarray:
        """d(start values)/dp_free by central differences along the columns of D."""
        start = self.system.start_values
        out = np.zeros((self.n, self.np))
        if start is None:
            return out
        for j in range(self.np):
            h = _fd_step(p[self.columns[j]])
            plus = np.asarray(start(p + h * self.D[:, j]), float)
            minus = np.asarray(start(p - h * self.D[:, j]), float)
            out[:, j] = (plus - minus) / (2 * h)
        return out


# ---- linear algebra on dense arrays or sparse matrices --------------------------------------------
class _Scatter:
    """values -> (matrix of the values in `pattern`) @ D, for one pattern and one D: the rows are
    summed by a 0/1 matrix (dense when small), the columns picked from D once."""

    def __init__(self, pattern, D: np.ndarray):
        nnz = len(pattern.rows)
        rows = sp.csr_matrix((np.ones(nnz), (pattern.rows, np.arange(nnz))), shape=(pattern.shape[0], nnz))
        self.rows = rows.toarray() if pattern.shape[0] * nnz <= 250_000 else rows
        self.picked = D[pattern.cols]
        self.shape = (pattern.shape[0], D.shape[1])

    def __call__(self, values: np.ndarray) -> np.ndarray:
        if not values.size:
            return np.zeros(self.shape)
        return np.asarray(self.rows @ (values[:, None] * self.picked))


def _product(pattern, values: np.ndarray, D: np.ndarray) -> np.ndarray:
    """(matrix of `values` in `pattern`) @ D as a dense array, without forming the matrix."""
    out = np.zeros((pattern.shape[0], D.shape[1]))
    if values.size:
        np.add.at(out, pattern.rows, values[:, None] * D[pattern.cols])
    return out


def _dense_or_sparse(matrix):
    return matrix if isinstance(matrix, np.ndarray) else sp.csc_matrix(matrix)


def _matmul(matrix, X: np.ndarray) -> np.ndarray:
    return np.asarray(matrix @ X)


def _columns(matrix, index: np.ndarray):
    return matrix[:, index]


def _hstack(a, b):
    if isinstance(a, np.ndarray):
        return np.hstack([a, b])
    return sp.hstack([a, b], format="csc")


def _vstack(blocks):
    if all(isinstance(b, np.ndarray) for b in blocks):
        return np.vstack(blocks)
    return sp.vstack([sp.csc_matrix(b) for b in blocks], format="csc")


def _solve(M, rhs: np.ndarray) -> np.ndarray:
    if M.shape[1] == 0:
        return np.zeros((0, rhs.shape[1]))
    try:
        if isinstance(M, np.ndarray):
            return np.linalg.solve(M, rhs)
        return spla.splu(sp.csc_matrix(M)).solve(rhs)
    except (np.linalg.LinAlgError, RuntimeError) as exc:
        raise SensitivityError(f"error[ER020]: sensitivities: the matrix [dF/dy', dF/dz] is singular ({exc})") from None


def _least_squares(M, rhs: np.ndarray) -> np.ndarray:
    """The solution of a consistent (possibly over-determined) linear system."""
    if M.shape[1] == 0:
        return np.zeros((0, rhs.shape[1]))
    if isinstance(M, np.ndarray) or max(M.shape) <= 4 * DENSE_LIMIT:
        dense = M if isinstance(M, np.ndarray) else M.toarray()
        return np.linalg.lstsq(dense, rhs, rcond=None)[0]
    if M.shape[0] == M.shape[1]:
        return _solve(M, rhs)
    return np.column_stack([spla.lsqr(M, rhs[:, j], atol=1e-14, btol=1e-14)[0] for j in range(rhs.shape[1])])


# ---- the solvers with sensitivities ---------------------------------------------------------------
class _Carrier:
    """What both solvers share: the sensitivities S, S' (n x np) at the current point."""

    def _init_sensitivities(self, problem: SensitivityProblem, S: np.ndarray, Sp: np.ndarray) -> None:
        self.problem = problem
        self.S, self.Sp = np.array(S, float), np.array(Sp, float)
        self.sens_dense_output = None

    def sensitivities_at(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(S, S') at t in the last step (the current values at its end)."""
        if t == self.t or self.sens_dense_output is None:
            return self.S, self.Sp
        flat_S, flat_Sp = self.sens_dense_output(t)
        return flat_S.reshape(self.S.shape), flat_Sp.reshape(self.S.shape)

    def change_system(self, system: DAESystem) -> None:
        """A state set's new choice (`runtime.stateselect`): s = dy/dp are the same quantities
        under every choice, so their history stays valid; (1) is read from the new system."""
        super().change_system(system)
        self.problem = self.problem.for_system(system)

    def _corrector(self, Mc, solve, S_pred, rhs_fixed, weights) -> np.ndarray | None:
        """S with M_c S + rhs_fixed = 0 (M_c = F_y + cj F_y' at the new point) by iterations with the
        state's LU `solve`; None if they do not converge (the caller factorizes M_c itself).

        Converged when the error left, estimated from the contraction rate as in IDA
        (rate / (1 - rate) * ||delta||), is below CORRECTOR_TOL in the error weights."""
        S = S_pred
        first = None
        for m in range(CORRECTOR_ITERS):
            delta = solve(-(_matmul(Mc, S) + rhs_fixed))
            S = S + delta
            norm = wrms_norm(delta, weights)
            if m == 0:
                first = norm
            if norm <= CORRECTOR_TOL * 1e-2 or (m and _converged(norm, first, m)):
                return S
        return None


class SensitivityBDF(_Carrier, BDF):
    """BDF carrying forward sensitivities (module docstring)."""

    def __init__(self, *args, problem: SensitivityProblem, S0, Sp0, **kwargs):
        self._init_sensitivities(problem, S0, Sp0)
        super().__init__(*args, **kwargs)

    def _reset_impl(self) -> None:
        super()._reset_impl()
        self.phi_s = np.zeros((MAX_ORDER + 2, *self.S.shape))
        self.phi_s[0] = self.S
        self.phi_s[1] = self.h * self.Sp
        self.sens_dense_output = None
        self._pending = None

    def _set_coefficients(self) -> None:
        super()._set_coefficients()
        if self.ns <= self.k:
            self.phi_s[self.ns:self.k + 1] *= np.array(self.beta[self.ns:self.k + 1])[:, None, None]

    def _restore(self) -> None:
        if self.ns <= self.k:
            self.phi_s[self.ns:self.k + 1] /= np.array(self.beta[self.ns:self.k + 1])[:, None, None]
        super()._restore()

    def _correct(self, t_new, y_pred, yp_pred):
        e = super()._correct(t_new, y_pred, yp_pred)
        self._pending = None if e is None else (t_new, y_pred + e, yp_pred + self.cj * e)
        return e

    def _error_test(self, e):
        ok, est = super()._error_test(e)
        if ok:
            self._new_sensitivities = self._sensitivity_step()
            if self._new_sensitivities is None:
                return False, est
        return ok, est

    def _sensitivity_step(self):
        """(S, S', E) at the step end from the staggered corrector, or None (a failed attempt)."""
        t_new, y, yp = self._pending
        k = self.k
        S_pred = np.add.reduce(self.phi_s[:k + 1], axis=0)
        Sp_pred = np.dot(self.gamma[1:k + 1], self.phi_s[1:k + 1].reshape(k, -1)).reshape(S_pred.shape)
        problem, cj = self.problem, self.cj
        try:
            matrix = problem.jacobians(t_new, y, yp, self.p, self.u(t_new))
            Fp = problem.f_p(t_new, y, yp, self.p, self.u(t_new))
        except (ArithmeticError, ValueError) as exc:
            self.last_error = f"sensitivities: {type(exc).__name__}: {exc}"
            return None
        # F_y S + F_y' (S'_pred + cj (S - S_pred)) + F_p = M_c S + [F_y' (S'_pred - cj S_pred) + F_p]
        rhs_fixed = _matmul(matrix.matrix(1.0, "yp"), Sp_pred - cj * S_pred) + Fp
        weights = problem.weights(S_pred, self.rtol, self.atol)
        damp = 2.0 / (1.0 + cj / self.cj_factorized) if self.cj_factorized else 1.0
        S = self._corrector(matrix.matrix(cj), lambda b: damp * self.solve_lu(self.LU, b), S_pred, rhs_fixed,
                            weights)
        if S is None:
            try:
                S = matrix.solve(matrix.factor(cj), -rhs_fixed)
            except SingularMatrixError as exc:
                self.last_error = f"sensitivities: {exc}"
                return None
        E = S - S_pred
        return S, Sp_pred + cj * E, E

    def _complete_step(self, t_new, e, yp_pred, est) -> None:
        S, Sp, E = self._new_sensitivities
        super()._complete_step(t_new, e, yp_pred, est)
        ku = self.k_used
        if ku < self.max_order:
            self.phi_s[ku + 1] = E
        self.phi_s[ku] += E
        for j in range(ku - 1, -1, -1):
            self.phi_s[j] += self.phi_s[j + 1]
        self.S, self.Sp = self.phi_s[0].copy(), Sp
        k = max(self.k_used, 1)
        shape = self.phi_s.shape[1] * self.phi_s.shape[2]
        self.sens_dense_output = BdfDenseOutput(self.t_old_step, self.t, self.phi_s[:k + 1].reshape(k + 1, shape).copy(),
                                                list(self.psi[:k + 1]))

    def _step_impl(self):
        self.t_old_step = self.t
        return super()._step_impl()


class SensitivityRadau(_Carrier, Radau):
    """Radau IIA carrying forward sensitivities (module docstring)."""

    def __init__(self, *args, problem: SensitivityProblem, S0, Sp0, **kwargs):
        self._init_sensitivities(problem, S0, Sp0)
        super().__init__(*args, **kwargs)

    def _reset_impl(self) -> None:
        super()._reset_impl()
        self.sens_dense_output = None

    def _accept(self, h, Z, y_new, err_norm, safety, n_iter, rate) -> None:
        Zs = self._stage_sensitivities(h, Z)
        S_old = self.S
        t_old = self.t
        self.S = S_old + Zs[2]
        self.Sp = (A_INV[2] @ Zs.reshape(3, -1)).reshape(S_old.shape) / h
        flat = Zs.reshape(3, -1)
        self.sens_dense_output = RadauDenseOutput(t_old, t_old + h, S_old.reshape(-1), P @ flat)
        super()._accept(h, Z, y_new, err_norm, safety, n_iter, rate)

    def _stage_sensitivities(self, h: float, Z: np.ndarray) -> np.ndarray:
        """Zs (3 x n x np): the collocation of (1) at the stages, by simplified Newton, else directly."""
        problem, t = self.problem, self.t
        yp_stages = (A_INV @ Z) / h
        stages = []
        for i in range(3):
            ti, yi, ypi = t + C_NODES[i] * h, self.y + Z[i], yp_stages[i]
            matrix = problem.jacobians(ti, yi, ypi, self.p, self.u(ti))
            stages.append((_dense_or_sparse(matrix.matrix(0.0)), _dense_or_sparse(matrix.matrix(1.0, "yp")),
                           problem.f_p(ti, yi, ypi, self.p, self.u(ti))))
        weights = problem.weights(self.S, self.rtol, self.atol)
        Zs = np.multiply.outer(C_NODES * h, self.Sp)  # the tangent as the first guess
        first = None
        for m in range(2 * CORRECTOR_ITERS):
            G = _stage_mix(T_INV, _stage_residuals(stages, self.S, Zs, h))
            dW = np.empty_like(G)
            dW[0] = self.solve_lu(self.lu_real, -G[0])
            complex_part = self.solve_lu(self.lu_complex, -(G[1] + 1j * G[2]))
            dW[1], dW[2] = complex_part.real, complex_part.imag
            dZ = _stage_mix(T, dW)
            Zs = Zs + dZ
            norm = wrms_norm(dZ, weights)
            if m == 0:
                first = norm
            if norm <= CORRECTOR_TOL * 1e-2 or (m and _converged(norm, first, m)):
                return Zs
        return _collocation_direct(stages, self.S, h)


def _stage_mix(M: np.ndarray, X: np.ndarray) -> np.ndarray:
    """sum_j M[i, j] X[j] over the stage axis of X (3 x n x np), as one small matrix product."""
    return (M @ X.reshape(X.shape[0], -1)).reshape(X.shape)


def _converged(norm: float, first: float, m: int) -> bool:
    """The error left after iteration m, estimated from the contraction rate (IDA's test), is small."""
    rate = (norm / first) ** (1.0 / m) if first > 0 else 0.0
    return rate < 1 and rate / (1 - rate) * norm <= CORRECTOR_TOL


def _stage_residuals(stages, S: np.ndarray, Zs: np.ndarray, h: float) -> np.ndarray:
    """R_i = F_y^i (S + Zs_i) + F_y'^i (A^-1 Zs)_i / h + F_p^i at the three stages."""
    Zp = _stage_mix(A_INV, Zs) / h
    return np.stack([_matmul(Jy, S + Zs[i]) + _matmul(Jyp, Zp[i]) + Fp for i, (Jy, Jyp, Fp) in enumerate(stages)])


def _collocation_direct(stages, S: np.ndarray, h: float) -> np.ndarray:
    """Zs from the whole 3n x 3n collocation matrix of (1), factorized."""
    n = S.shape[0]
    blocks = [[(stages[i][0] if i == j else 0 * stages[i][0]) + A_INV[i, j] / h * stages[i][1] for j in range(3)]
              for i in range(3)]
    rhs = np.concatenate([-(_matmul(Jy, S) + Fp) for Jy, _, Fp in stages])
    M = np.block(blocks) if isinstance(stages[0][0], np.ndarray) else sp.bmat(blocks, format="csc")
    return _solve(M, rhs).reshape(3, n, S.shape[1])


# ---- the run ----------------------------------------------------------------------------------------
class SensitivityRun(Run):
    """A `Run` whose solvers carry sensitivities, recorded on the output grid (module docstring)."""

    def __init__(self, cls, options: dict, problem: SensitivityProblem, system, t0, t1, y0, yp0, p, u, recorder):
        self.problem = problem
        self.solver_class = {"BDF": SensitivityBDF, "Radau": SensitivityRadau}.get(cls.__name__)
        if self.solver_class is None:
            raise SensitivityError(f"error[ER020]: sensitivities need the bdf or radau solver, not {cls.__name__}")
        self.options = options
        self.previous = None
        self.events_seen = 0
        grid = recorder.grid
        self.S_out = np.zeros((len(grid), problem.n, problem.np))
        self.Sp_out = np.zeros_like(self.S_out)
        S0, Sp0 = problem.initial(t0, y0, yp0, p, u(t0))
        self.S_out[0], self.Sp_out[0] = S0, Sp0
        self.start = (S0, Sp0)
        super().__init__(self._make_solver, system, t0, t1, y0, yp0, p, u, recorder)

    def run(self):
        try:
            return super().run()
        except SensitivityError as exc:
            return "failed", str(exc)

    def _make_solver(self, system, t, y, yp, t_bound, p):
        self.problem = self.problem.for_system(system)  # after a switch of a state set's choice
        if self.previous is None:
            S, Sp = self.start
        else:
            S, Sp = self._restart_sensitivities(t, y, yp, p)
        solver = self.solver_class(system, t, y, yp, t_bound, p=p, problem=self.problem, S0=S, Sp0=Sp,
                                   **self.options)
        self.previous = solver
        return solver

    def _restart_sensitivities(self, t, y, yp, p):
        prev = self.previous
        S_left, Sp_left = prev.sensitivities_at(t)
        S = np.array(S_left)
        if len(self.events) > self.events_seen:
            self.events_seen = len(self.events)
            S = self._event_jump(prev, t, y, yp, p, S, Sp_left)
        S, Sp = self.problem.consistent(t, y, yp, p, self.u(t), S)
        count = self.recorder.count
        if count and abs(self.recorder.grid[count - 1] - t) <= 1e-12 * max(1.0, abs(t)):
            self.S_out[count - 1], self.Sp_out[count - 1] = S, Sp  # the right limit, as the states show
        return S, Sp

    def _event_jump(self, prev, t, y, yp, p, S, Sp):
        """S after an event at t: refuse reinit and discrete changes; jump by (x'- - x'+) dtau/dp."""
        y_left, yp_left = prev.dense_output()(t) if t != prev.t else (prev.y, prev.yp)
        diff = self.problem.diff
        nominal = np.abs(np.asarray(self.system.nominal, float))[diff]
        if np.any(np.abs(y[diff] - y_left[diff]) > 1e-9 * np.maximum(np.abs(y_left[diff]), nominal) + 1e-12):
            raise SensitivityError(f"error[ER020]: sensitivities at t={t:.10g}: an event changed states "
                                   "(reinit); sensitivities across a reinit are not supported")
        d0, d1 = self.system.discrete
        if d1 > d0 and not np.array_equal(p[d0:d1], prev.p[d0:d1]):
            raise SensitivityError(f"error[ER020]: sensitivities at t={t:.10g}: an event changed discrete "
                                   "variables; sensitivities of discrete changes are not supported")
        tau_p = self._event_time_derivative(prev, t, y_left, yp_left, S, Sp)
        if np.any(tau_p != 0):
            S = S.copy()
            S[diff] += np.outer(yp_left[diff] - yp[diff], tau_p)
        return S

    def _event_time_derivative(self, prev, t, y, yp, S, Sp) -> np.ndarray:
        """dtau/dp_free of the event at t: the state event's indicator, or the time event's schedule."""
        problem, p_left = self.problem, prev.p
        if self.switched is not None:  # a state event: the crossing of indicator k
            k = self.switched[0]
            return _state_event_tau(self.system, prev, t, y, yp, S, Sp, p_left, self.u, problem, k)
        if self.system.next_time_event is None:
            return np.zeros(problem.np)
        tau_p = np.zeros(problem.np)
        for j in range(problem.np):
            h = _fd_step(p_left[problem.columns[j]])
            times = [self.system.next_time_event(prev.t_old, p_left + s * h * problem.D[:, j], True)[0]
                     for s in (1, -1)]
            if all(np.isfinite(times)):
                tau_p[j] = (times[0] - times[1]) / (2 * h)
        return tau_p

    def _record(self, dense, t_end: float) -> None:
        start = self.recorder.count
        super()._record(dense, t_end)
        rec, solver = self.recorder, self.solver
        for k in range(start, rec.count):
            t = rec.grid[k]
            S, _ = solver.sensitivities_at(t)
            self.S_out[k], self.Sp_out[k] = solver.problem.consistent(t, rec.y[:, k], rec.yp[:, k], rec.p[:, k],
                                                                      self.u(t), S)


def _state_event_tau(system, prev, t, y, yp, S, Sp, p, u, problem, k) -> np.ndarray:
    """dtau/dp = -(dg/dp along s) / (dg/dt) for indicator k, by central differences of the indicators."""
    def g(tt, yy, yyp, pp):
        return float(np.asarray(system.indicators(tt, yy, yyp, pp, u(tt)), float)[k])

    dense = prev.dense_output()
    delta = 1e-4 * max(prev.t - prev.t_old, 1e-12)
    lo, hi = max(prev.t_old, t - delta), min(prev.t, t + delta)
    (y_lo, yp_lo), (y_hi, yp_hi) = dense(lo), dense(hi)
    dg_dt = (g(hi, y_hi, yp_hi, p) - g(lo, y_lo, yp_lo, p)) / (hi - lo) if hi > lo else 0.0
    if dg_dt == 0:
        return np.zeros(problem.np)
    tau_p = np.zeros(problem.np)
    for j in range(problem.np):
        h = _fd_step(p[problem.columns[j]]) * max(1.0, float(np.max(np.abs(y)))) / max(
            1.0, float(np.max(np.abs(S[:, j]))))
        plus = g(t, y + h * S[:, j], yp + h * Sp[:, j], p + h * problem.D[:, j])
        minus = g(t, y - h * S[:, j], yp - h * Sp[:, j], p - h * problem.D[:, j])
        tau_p[j] = -((plus - minus) / (2 * h)) / dg_dt
    return tau_p


# ---- results ----------------------------------------------------------------------------------------
class Sensitivities:
    """A simulation result with d(variable)/d(parameter) along its output times.

    `sens["c.v", "r.R"]` is the trajectory of d(c.v)/d(r.R); `sens["c.v"]` the value itself;
    `sens.gradient("c.v")` has shape (len(t), number of parameters). Variables not in y (aliases,
    outputs) are differentiated through the generated output function along (s, s', dp).
    """

    def __init__(self, system: DAESystem, result, params: list[str], S: np.ndarray, Sp: np.ndarray,
                 problem: SensitivityProblem, u, p: np.ndarray):
        self.system, self.result, self.params = system, result, list(params)
        self.t = result.t
        self.S, self.Sp = S, Sp
        self.problem, self.u, self.p = problem, u, p
        self.p_t = None
        """p at each output time (relations and discrete variables change at events), when known."""
        self._y_index = {name: i for i, name in enumerate(system.names)}
        self._cache: dict[str, np.ndarray] = {}

    @property
    def n_params(self) -> int:
        return len(self.params)

    @property
    def status(self) -> str:
        return self.result.status

    def __getitem__(self, key):
        if isinstance(key, tuple):
            name, param = key
            if param not in self.params:
                raise KeyError(f"no sensitivity with respect to {param!r}; computed for: {', '.join(self.params)}")
            return self.gradient(name)[:, self.params.index(param)]
        return self.result[key]

    def __contains__(self, name: str) -> bool:
        return name in self.result

    def gradient(self, name: str) -> np.ndarray:
        """d(name)/d(params) at the output times, shape (len(t), number of parameters)."""
        if name not in self._cache:
            self._cache[name] = self._gradient(name)
        return self._cache[name]

    def _gradient(self, name: str) -> np.ndarray:
        m = len(self.t)
        if name == "time":
            return np.zeros((m, self.n_params))
        if name in self._y_index:
            return self.S[:m, self._y_index[name], :]
        if name in self.params:
            return np.tile(np.eye(self.n_params)[self.params.index(name)], (m, 1))
        if name in self.system.param_names:
            k = self.system.param_names.index(name)
            return np.tile(self.problem.D[k], (m, 1))
        if name in self.system.output_names:
            return self._output_gradient(self.system.output_names.index(name))
        raise KeyError(f"no variable {name!r} in the result")

    def _output_gradient(self, index: int) -> np.ndarray:
        """Central differences of the output function along (s_j, s'_j, D_j) at every output time."""
        system, res = self.system, self.result
        y_rows = np.array([res[name] for name in system.names]) if system.n else np.zeros((0, len(self.t)))
        out = np.zeros((len(self.t), self.n_params))
        for k, t in enumerate(self.t):
            y = y_rows[:, k]
            yp = _derivatives(res, system, k)
            p = self.p if self.p_t is None else self.p_t[:, k]  # relations and discrete values at t
            for j in range(self.n_params):
                h = _fd_step(float(np.max(np.abs(y)))) if y.size else FD_STEP
                direction = (self.S[k, :, j], self.Sp[k, :, j], self.problem.D[:, j])
                plus = system.outputs(t, y + h * direction[0], yp + h * direction[1], p + h * direction[2], self.u(t))
                minus = system.outputs(t, y - h * direction[0], yp - h * direction[1], p - h * direction[2],
                                       self.u(t))
                out[k, j] = (plus[index] - minus[index]) / (2 * h)
        return out


def _derivatives(result, system, k: int) -> np.ndarray:
    """y' at output k: kept by the run (`SimulationResult.yp`) when present, else zeros."""
    yp = getattr(result, "yp", None)
    return np.zeros(system.n) if yp is None else yp[:, k]


def sensitivities(system: DAESystem, settings, names: list[str], params: dict | None = None) -> Sensitivities:
    """Simulate with forward sensitivities with respect to the parameters `names`."""
    from ..simulate import input_function, resolve_params

    overrides = {**settings.params, **(params or {})}
    p = resolve_params(system, overrides)
    problem = SensitivityProblem(system, names, p)
    holder: dict = {}

    def factory(cls, options, system_, t0, t1, y0, yp0, p_, u, recorder):
        holder["run"] = SensitivityRun(cls, options, problem, system_, t0, t1, y0, yp0, p_, u, recorder)
        holder["recorder"] = recorder
        return holder["run"]

    result = simulate(system, settings.t0, settings.t1, solver=settings.solver, rtol=settings.rtol,
                      atol=settings.atol, interval=settings.interval, points=settings.points, params=overrides,
                      inputs=settings.inputs, simplified=system.simplified, run_factory=factory)
    run, recorder = holder.get("run"), holder.get("recorder")
    m = len(result.t)
    if run is None:
        S = np.zeros((m, system.n, len(names)))
        Sp = np.zeros_like(S)
    else:
        S, Sp = run.S_out[:m], run.Sp_out[:m]
        result.yp = recorder.yp[:, :m]
    sens = Sensitivities(system, result, names, S, Sp, problem, input_function(system, settings.inputs), p)
    if recorder is not None:
        sens.p_t = recorder.p[:, :m]
    return sens


def criteria_gradients(system: DAESystem, settings, params: dict, criteria: dict, names: list[str]):
    """(record of the criteria as in a sweep, {criterion: gradient with respect to `names`})."""
    import time

    started = time.perf_counter()
    sens = sensitivities(system, settings, names, params)
    record = {"status": sens.status, "message": sens.result.message}
    grads = {}
    for key, item in criteria.items():
        if sens.status == "failed":
            record[key] = np.nan
            continue
        record[key], grads[key] = item.value_and_gradient(sens)
    record["seconds"] = time.perf_counter() - started
    return record, grads
