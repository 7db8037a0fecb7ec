"""`DaeSolver`: the base class of the implicit DAE solvers (the shape of scipy.integrate._ivp.OdeSolver)."""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .common import DENSE_LIMIT, EPS, NewtonMatrix, SingularMatrixError, error_scale
from .system import DAESystem

RECOVERABLE = (ArithmeticError, ValueError)  # errors inside F that count as a failed iteration, not a crash
EVENT_TOL = 1e-12  # relative width of the bracket a located event is narrowed to
EVENT_MAXITER = 60  # Illinois iterations per event


class DaeSolver:
    """Base class of solvers for F(t, y, y', p, u) = 0 from consistent (y0, y'0).

    Contract for subclasses:

    1. `__init__(system, t0, y0, yp0, t_bound, *, rtol, atol, p, u, max_step, first_step)`
       calls `super().__init__` first; the base holds `t`, `y`, `yp` (consistent at t0),
       `t_bound`, `rtol`, the absolute tolerance vector `atol` (atol * nominal; atol a scalar
       or one value per component), `p`,
       the input function `u(t)`, the counters and `self.newton` (a `NewtonMatrix`).
       Then the subclass sets up its history and first step size.
    2. `_step_impl() -> (ok, message)` attempts steps from `self.t` until one is accepted
       (then `self.t`, `self.y`, `self.yp` hold the new point and `ok` is True) or it gives
       up (`ok` False, `message` says why). Each rejected attempt adds one to `rejected`;
       `step()` is written once here and counts the accepted steps.
    3. `_dense_output_impl()` returns a `DenseOutput` valid on [t_old, t] of the last step.
    4. F is evaluated only through `self.fun` (counts `nfev`), the Jacobians only through
       `self.update_jacobian` (counts `njev`), and Newton matrices are factorized only through
       `self.factor(c)` (counts `nlu`), solved with `self.solve_lu(lu, b)`: both go to
       `self.newton` (dense LAPACK for n <= DENSE_LIMIT, SuperLU in a fixed ordering above).
    5. Steps never pass `t_bound`: use `self.clip_step(h)` before every attempt.
    6. Numerical failure is never an exception: an `ArithmeticError`/`ValueError` raised in F,
       a non-finite residual or a singular matrix make the Newton iteration fail, and the
       method reduces h; when h falls under `self.min_step()` it returns (False, message).
    7. `_reset_impl()` drops the history so that integration restarts at order 1 from the
       current (t, y, yp); `reset(t, y, yp)` (used after an event changes the state) calls it.
       `_jacobian_stale()` drops Jacobians and factorizations but keeps the history:
       `change_system(system)` (a state set's new choice: same components, other F) calls it.
    8. Error weights are `self.scale(y) = rtol*|y| + atol*nominal`; norms are weighted RMS.
       The local error test uses `self.error_mask`: by default only the differential
       components count (their RMS), as DASSL/IDA with algebraic variables suppressed, and
       as Modelica tools that hide algebraic loops inside the ODE right-hand side do.
       Algebraic variables of an index-1 DAE follow from the differential ones, so their
       accuracy follows too; but after index reduction some (forces, accelerations) are
       functions of y', whose BDF approximation is one order less accurate and jumps when
       h or the order change, and counting them made BDF reject ~4x more steps on the
       pendulum. `algebraic_error_test=True` (or a system without differential components)
       counts every component.
       Newton convergence is always measured on all components.
    """

    sparse_above = DENSE_LIMIT
    """Size above which a sparse Newton matrix uses SuperLU (`NewtonMatrix`); dense LAPACK below."""

    def __init__(self, system: DAESystem, t0: float, y0, yp0, t_bound: float, *, rtol: float = 1e-6,
                 atol=1e-8, p=None, u: Callable | None = None, max_step: float | None = np.inf,
                 first_step: float | None = None, algebraic_error_test: bool = False):
        if t_bound <= t0:
            raise ValueError(f"t_bound {t_bound} must be greater than t0 {t0}")
        self.system = system
        self.n = system.n
        self.t = float(t0)
        self.t_old = float(t0)
        self.y = np.array(y0, dtype=float)
        self.yp = np.array(yp0, dtype=float)
        self.t_bound = float(t_bound)
        self.rtol = max(float(rtol), 100 * EPS)
        self.atol = np.asarray(atol, dtype=float) * positive_nominal(system)
        self.p = np.asarray(system.p if p is None else p, dtype=float)
        n_inputs = len(system.input_names)
        self.u = u if u is not None else (lambda t: np.asarray(system.input_defaults, float)[:n_inputs])
        self.max_step = np.inf if max_step is None else float(max_step)
        self.first_step = first_step
        self.status = "running"
        self.message = ""
        self.nfev = self.njev = self.nlu = 0
        self.steps = self.rejected = 0
        self.last_error: str = ""
        self.bad_point: tuple | None = None
        """(t, y, y') where F last failed (raised or was not finite), for the failure message."""
        self.algebraic_error_test = algebraic_error_test
        self.error_mask = error_mask(system.differential, algebraic_error_test)
        self.newton = NewtonMatrix(system.jac_y_pattern, system.jac_yp_pattern, self.n,
                                   sparse_above=self.sparse_above)
        self.solve_lu = self.newton.solve

    # ---- evaluations with counters -------------------------------------------------------------
    def fun(self, t: float, y: np.ndarray, yp: np.ndarray) -> np.ndarray | None:
        """F(t, y, y') as a float array, or None when F raised a recoverable error or is not finite."""
        self.nfev += 1
        try:
            r = np.asarray(self.system.residual(t, y, yp, self.p, self.u(t)), dtype=float)
        except RECOVERABLE as exc:
            self.last_error = f"residual raised {type(exc).__name__}: {exc} at t={t:.6g}"
            self.bad_point = (t, np.array(y, float), np.array(yp, float))
            return None
        if not math.isfinite(r.dot(r)):  # one reduction instead of an elementwise test
            self.last_error = f"residual is not finite at t={t:.6g}"
            self.bad_point = (t, np.array(y, float), np.array(yp, float))
            return None
        return r

    def update_jacobian(self, t: float, y: np.ndarray, yp: np.ndarray) -> bool:
        """Evaluate dF/dy and dF/dy' at (t, y, y') into `self.newton`; False if that failed."""
        self.njev += 1
        try:
            jy, jyp = self.system.jacobian(t, y, yp, self.p, self.u(t))
        except RECOVERABLE as exc:
            self.last_error = f"Jacobian raised {type(exc).__name__}: {exc} at t={t:.6g}"
            return False
        self.newton.set_values(jy, jyp)
        return True

    def factor(self, c: complex):
        """LU of dF/dy + c dF/dy', or None if singular (the message goes to `last_error`)."""
        self.nlu += 1
        try:
            return self.newton.factor(c)
        except SingularMatrixError as exc:
            self.last_error = f"{exc} (c = {c:.4g}) at t={self.t:.6g}"
            return None

    def note_stalled_newton(self, t: float, correction: np.ndarray, inv_scale: np.ndarray) -> None:
        """Name, in `last_error`, the unknown whose (scaled) Newton correction was largest when the
        iteration diverged or stalled: where the equations have no nearby solution, or one the
        Jacobian does not describe (a kink, a steep branch), it is usually the one concerned."""
        k = int(np.argmax(np.abs(correction) * inv_scale))
        self.last_error = (f"Newton's corrections did not converge at t={t:.6g}, the largest in "
                           f"`{self.system.names[k]}`")

    def scale(self, y: np.ndarray) -> np.ndarray:
        """Error weight denominators rtol*|y| + atol*nominal."""
        return error_scale(y, self.rtol, self.atol)

    def min_step(self) -> float:
        """Smallest step allowed at the current time."""
        return 16 * EPS * max(abs(self.t), abs(self.t_bound), 1e-300) + 1e-300

    def clip_step(self, h: float) -> float:
        """h limited by max_step and by the distance to t_bound (a near-final step is stretched)."""
        h = min(h, self.max_step)
        remaining = self.t_bound - self.t
        if h >= remaining or remaining - h < 0.01 * h:
            return remaining
        return h

    # ---- the driver, written once ---------------------------------------------------------------
    def step(self) -> str | None:
        """Advance one accepted step; returns None, or the failure message (then status is 'failed')."""
        if self.status != "running":
            raise RuntimeError("step() called on a solver that is not running")
        t_old = self.t
        with np.errstate(all="ignore"):  # overflow and nan are detected by the methods and reduce h
            ok, message = self._step_impl()
        if not ok:
            self.status = "failed"
            self.message = message or "step failed"
            return self.message
        self.t_old = t_old
        self.steps += 1
        self.last_error = ""  # recovered from: a later failure should not quote it
        self.bad_point = None
        if self.t >= self.t_bound:
            self.t = self.t_bound
            self.status = "finished"
        return None

    def dense_output(self) -> "DenseOutput":
        """Interpolant of y and y' over the last accepted step."""
        return self._dense_output_impl()

    def reset(self, t: float, y: np.ndarray, yp: np.ndarray) -> None:
        """Continue from a new consistent point (after an event); history is discarded."""
        self.t, self.t_old = float(t), float(t)
        self.y, self.yp = np.array(y, float), np.array(yp, float)
        self.status = "running" if self.t < self.t_bound else "finished"
        self._reset_impl()

    def change_system(self, system: DAESystem) -> None:
        """Go on integrating `system`, whose y has the same components as the current one's and
        whose Jacobians have the same patterns (a state set's new choice of dummies): the history
        stays valid, the Jacobian values and their factorizations do not."""
        self.system = system
        self.error_mask = error_mask(system.differential, self.algebraic_error_test)
        self._jacobian_stale()

    def stats(self) -> dict[str, int]:
        """The counters as a dict."""
        return {"nfev": self.nfev, "njev": self.njev, "nlu": self.nlu, "steps": self.steps,
                "rejected": self.rejected}

    def initial_step(self) -> float:
        """A first step size: 0.001 of the interval, at most 0.5 / ||y'0|| (weighted), as in IDA."""
        if self.first_step is not None:
            return min(float(self.first_step), self.t_bound - self.t)
        h = 1e-3 * (self.t_bound - self.t)
        inv_scale = 1.0 / self.scale(self.y)
        yp_norm = float(np.sqrt(np.mean((self.yp * inv_scale) ** 2))) if self.n else 0.0
        if yp_norm * h > 0.5:
            h = 0.5 / yp_norm
        return max(min(h, self.max_step), self.min_step())

    def _step_impl(self) -> tuple[bool, str | None]:
        raise NotImplementedError

    def _dense_output_impl(self) -> "DenseOutput":
        raise NotImplementedError

    def _reset_impl(self) -> None:
        raise NotImplementedError

    def _jacobian_stale(self) -> None:
        raise NotImplementedError


def positive_nominal(system: DAESystem) -> np.ndarray:
    """|nominal|, with 1 where it is 0 or not finite (a zero weight would divide by zero)."""
    nominal = np.abs(np.asarray(system.nominal, dtype=float))
    return np.where((nominal > 0) & np.isfinite(nominal), nominal, 1.0)


def error_mask(differential: np.ndarray, algebraic_error_test: bool) -> np.ndarray:
    """Multipliers of the error weights: 1 everywhere, or sqrt(n/n_diff) on differential components
    and 0 on algebraic ones (so the weighted RMS norm is the RMS over the differential components)."""
    differential = np.asarray(differential, bool)
    n, n_diff = differential.size, int(np.count_nonzero(differential))
    if algebraic_error_test or n_diff == 0 or n_diff == n:
        return np.ones(n)
    return differential * np.sqrt(n / n_diff)


class DenseOutput:
    """Interpolant of y and y' on [t_old, t]; `__call__(t)` returns (y, y') for a scalar or an array t.

    For an array of m times, y and y' have shape (n, m).
    """

    def __init__(self, t_old: float, t: float):
        self.t_old = t_old
        self.t = t

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return self._call_impl(t)

    def _call_impl(self, t: np.ndarray):
        raise NotImplementedError


def locate_events(g: Callable[[float], np.ndarray], t_old: float, t_new: float, g_old: np.ndarray,
                  g_new: np.ndarray) -> list[tuple[float, int]]:
    """Zero crossings of the components of g(t) in (t_old, t_new], located by the Illinois method.

    A crossing is a change of sign between g_old and g_new (a component that becomes exactly 0
    counts). Returns (time, indicator index) pairs sorted by time, ties by index.
    """
    g_old, g_new = np.asarray(g_old, float), np.asarray(g_new, float)
    # a product > 0 means the same sign (underflow to 0 or nan goes on to the exact test): one
    # product and one reduction rule out most steps
    if (g_old * g_new > 0).all():
        return []
    crossing = np.flatnonzero((np.sign(g_old) != np.sign(g_new)) & (g_old != 0))
    events = [(_illinois(lambda s, k=k: g(s)[k], t_old, t_new, g_old[k], g_new[k]), int(k))
              for k in crossing]
    return sorted(events)


def _illinois(f: Callable[[float], float], lo: float, hi: float, f_lo: float, f_hi: float) -> float:
    """The right end of a bracket [lo, hi] around a sign change of f, narrowed by the Illinois method.

    Regula falsi, halving the function value kept at an end that survived twice in a row
    (Dowell & Jarratt, BIT 11, 1971). Returning the right end places the event just after the crossing.
    """
    side = 0
    for _ in range(EVENT_MAXITER):
        if hi - lo <= EVENT_TOL * max(abs(lo), abs(hi), 1.0) or f_hi == 0:
            break
        c = (lo * f_hi - hi * f_lo) / (f_hi - f_lo)
        c = min(max(c, lo), hi)
        f_c = f(c)
        if f_c == 0:
            return c
        if np.sign(f_c) == np.sign(f_hi):  # the root lies in [lo, c]
            hi, f_hi = c, f_c
            f_lo = f_lo * 0.5 if side == 1 else f_lo
            side = 1
        else:
            lo, f_lo = c, f_c
            f_hi = f_hi * 0.5 if side == -1 else f_hi
            side = -1
    return hi
