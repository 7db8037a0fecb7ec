"""Whether initial conditions left out as redundant agree with the ones kept.

The over-determined part of the initial problem (its Dulmage-Mendelsohn part, Pothen & Fan
1990) is self-contained: its equations involve only its own unknowns, and once the redundant
conditions are taken out it is square (`init`). Solved by Newton's method from the start
values, with parameters at their defaults, the residuals of the redundant conditions at that
solution say whether they hold too: x(start = 1, fixed = true) with `initial equation x = 1`
is consistent, with `x = 2` it is not. A redundant condition is consistent when its residual
is below CONSISTENT_RTOL times the size of the values it involves.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import symengine as se

from ..parameters import evaluate
from .reassemble import partial_derivatives

CONSISTENT_RTOL = 1e-6  # |residual| <= CONSISTENT_RTOL * (1 + largest |value| in the condition)
NEWTON_TOL = 1e-12  # relative step size at which Newton has converged
NEWTON_ITERATIONS = 50
MAX_UNKNOWNS = 2000  # larger over-determined parts are not solved (dense Newton)


@dataclass(frozen=True)
class Verdict:
    """The redundant conditions evaluated where the kept ones hold."""

    solved: bool
    """Whether the kept equations were solved (else nothing is known about consistency)."""
    residuals: tuple[float, ...] = ()
    """Residual of each redundant condition at the solution."""
    consistent: tuple[bool, ...] = ()
    """Per redundant condition: its residual is within CONSISTENT_RTOL."""


def check_redundant(kept, unknowns, redundant, values: dict) -> Verdict:
    """Solve the residuals `kept` = 0 for `unknowns` (symbols; as many as `kept`) from `values`,
    then evaluate the residuals `redundant` there."""
    if len(unknowns) > MAX_UNKNOWNS or len(kept) != len(unknowns):
        return Verdict(False)
    known = {s: float(v) for s, v in values.items() if s not in set(unknowns)}
    kept = [_numeric(r, known) for r in kept]
    x = np.array([float(values.get(u, 0.0)) for u in unknowns])
    x = _newton(kept, list(unknowns), x)
    if x is None:
        return Verdict(False)
    point = dict(zip(unknowns, x.tolist()))
    residuals, consistent = [], []
    for residual in redundant:
        value = evaluate(_numeric(residual, known), point, float("nan"))
        scale = 1.0 + max((abs(point[s]) for s in residual.free_symbols if s in point), default=0.0)
        residuals.append(value)
        consistent.append(bool(abs(value) <= CONSISTENT_RTOL * scale))
    return Verdict(True, tuple(residuals), tuple(consistent))


def _numeric(residual, known: dict):
    """`residual` with the known symbols (parameters, inputs, time) replaced by their values."""
    present = {s: known[s] for s in residual.free_symbols if s in known}
    return residual.xreplace(present) if present else residual


def _newton(residuals: list, unknowns: list, x: np.ndarray) -> np.ndarray | None:
    """Damped Newton on residuals(unknowns) = 0 from x; None if it does not converge."""
    if not unknowns:
        return x
    column = {u: j for j, u in enumerate(unknowns)}
    entries = []  # (row, column, derivative expression)
    for i, r in enumerate(residuals):
        present = sorted((s for s in r.free_symbols if s in column), key=lambda s: column[s])
        entries += [(i, column[s], d) for s, d in zip(present, partial_derivatives(r, present)) if d != 0]
    f = _evaluator(residuals, unknowns)
    jac_values = _evaluator([d for _, _, d in entries], unknowns)
    rows, cols = [i for i, _, _ in entries], [j for _, j, _ in entries]
    value = f(x)
    for _ in range(NEWTON_ITERATIONS):
        if not np.all(np.isfinite(value)):
            return None
        jacobian = np.zeros((len(residuals), len(unknowns)))
        np.add.at(jacobian, (rows, cols), jac_values(x))
        step = np.linalg.lstsq(jacobian, -value, rcond=None)[0]
        x, value = _damped(f, x, value, step)
        if np.max(np.abs(step)) <= NEWTON_TOL * (1.0 + np.max(np.abs(x))):
            return x
    return None


def _damped(f, x, value, step):
    """x + t*step for the largest t in 1, 1/2, ... that does not increase the residual norm."""
    norm = np.linalg.norm(value)
    for k in range(12):
        trial = x + step / 2 ** k
        trial_value = f(trial)
        if np.all(np.isfinite(trial_value)) and np.linalg.norm(trial_value) <= norm:
            return trial, trial_value
    return x + step, f(x + step)


def _evaluator(expressions: list, unknowns: list):
    """x -> the expressions' values as an array: symengine's compiled `Lambdify` where it
    supports every function, else one substitution per expression."""
    if not expressions:
        return lambda x: np.zeros(0)
    try:
        compiled = se.Lambdify(unknowns, expressions, real=True)
        return lambda x: np.asarray(compiled(x), dtype=float).reshape(-1)
    except (RuntimeError, TypeError, ValueError):
        def slow(x):
            point = dict(zip(unknowns, x.tolist()))
            return np.array([evaluate(e, point, float("nan")) for e in expressions])
        return slow
