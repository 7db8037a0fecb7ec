"""Numerical faults as failures: a run never reports success over NaN, Inf or a value outside a domain.

Three sources, each turned into a failed run with the time, the variable or the equation and its
source line (results are kept up to the last good point):

1. The asserts of the system (`system.assert_values`): the model's own `assert`s, and the domain
   guards the compiler adds (`compiler/domains.py`, kind `domain`: `sqrt`, `log`, `asin`, `acos`
   arguments; kind `sign`: a denominator, violated when its sign changes within a step, i.e. the
   solution went through a pole). `AssertCheck` says which values are violations.
2. The solution itself: a state or derivative that is NaN or infinite after an accepted step
   (`nonfinite_message`).
3. A solver that gives up: the point it last tried is examined (`failure_message`), so "step size
   too small" becomes the domain guard that point violates, or comes with the residual rows that
   are not finite there.

Error codes: ER003 a model assert, ER004 a value that is not finite, ER005 a domain guard.
"""

from __future__ import annotations

import numpy as np

from .system import DAESystem

CODES = {"assert": "ER003", "domain": "ER005", "sign": "ER005"}
"""Error code of a violated assert by its kind."""


class AssertCheck:
    """Which values of `assert_values` are violations: < 0, or for `sign` guards a change of sign."""

    def __init__(self, system: DAESystem):
        kinds = [getattr(info, "kind", "assert") for info in system.asserts]
        self.sign = np.array([kind == "sign" for kind in kinds], dtype=bool)
        self.has_sign = bool(self.sign.any())

    def first(self, values: np.ndarray, reference: np.ndarray | None) -> int | None:
        """Index of the first violated assert in `values` (`reference`: the values at the step start)."""
        values = np.asarray(values, dtype=float)
        bad = values < 0
        if self.has_sign and reference is not None:
            sign = self.sign[: values.size]
            changed = (np.sign(values) != np.sign(reference)) | ~np.isfinite(values)
            bad = np.where(sign, changed & np.isfinite(reference), bad)
        found = np.flatnonzero(bad)
        return int(found[0]) if found.size else None


def violation_message(system: DAESystem, index: int, t: float, text: str | None = None) -> str:
    """`error[ER00x]: ... at t=...: message (location)` for assert `index` violated at `t`
    (`text`: the message with its values formatted at t, when it has any)."""
    info = system.asserts[index] if index < len(system.asserts) else None
    where = f" ({info.location})" if info is not None and info.location else ""
    kind = getattr(info, "kind", "assert") if info is not None else "assert"
    if text is None:
        text = info.message if info is not None else f"assert {index}"
    if kind == "assert":
        return f"error[ER003]: assertion failed at t={t:.10g}: {text}{where}"
    return f"error[{CODES[kind]}]: {text} at t={t:.10g}{where}"


def nonfinite_message(system: DAESystem, t: float, y: np.ndarray, yp: np.ndarray, p, u) -> str | None:
    """ER004 naming the variables of y or y' that are NaN or infinite (and an equation involving
    them whose residual is not finite), or None when everything is finite."""
    bad_y = np.flatnonzero(~np.isfinite(y))
    bad_yp = np.flatnonzero(~np.isfinite(yp))
    if not bad_y.size and not bad_yp.size:
        return None
    names = [f"`{system.names[i]}` is {value_text(y[i])}" for i in bad_y[:3]]
    names += [f"`der({system.names[i]})` is {value_text(yp[i])}" for i in bad_yp[:3]]
    return (f"error[ER004]: the solution is not finite at t={t:.10g}: {', '.join(names)}"
            + _residual_detail(system, t, y, yp, p, u))


def failure_message(system: DAESystem, solver, failure: str, p, u) -> str:
    """The message of a solver that gave up with `failure`: ER005 when the point it last tried
    (`solver.bad_point`) violates a domain guard (the solution ran into the edge of a function's
    domain, the usual reason a step cannot be taken), else ER002 with the residual rows there
    that are not finite."""
    point = getattr(solver, "bad_point", None)
    index = _violated_domain(system, point, p, u)
    if index is None and point is not None:
        index = _changed_sign(system, (solver.t, solver.y, solver.yp), point, p, u)
    if index is not None:
        return (violation_message(system, index, solver.t)
                + f"; the solver cannot step past it ({failure})")
    detail = _residual_detail(system, *point, p, u) if point is not None else ""
    detail += _near_pole(system, (solver.t, solver.y, solver.yp), p, u)
    return f"error[ER002]: simulation failed at t={solver.t:.10g}: {failure}{detail}"


NEAR_ZERO = 1e-8
"""A denominator this close to 0 where the solver gave up is the likely reason (a pole ahead)."""


def _near_pole(system: DAESystem, point, p, u) -> str:
    """`; probably: division by zero ...` when a denominator is nearly 0 at `point`."""
    values = _assert_values(system, point, p, u)
    if values is None:
        return ""
    for index, info in enumerate(system.asserts[:values.size]):
        if getattr(info, "kind", "assert") == "sign" and abs(values[index]) < NEAR_ZERO:
            where = f" ({info.location})" if info.location else ""
            return f"; probably: {info.message}, it is {values[index]:.3g} here{where}"
    return ""


def _violated_domain(system: DAESystem, point, p, u) -> int | None:
    """The first domain guard violated at `point` = (t, y, y'), or None."""
    values = _assert_values(system, point, p, u)
    if values is None:
        return None
    kinds = [getattr(info, "kind", "assert") for info in system.asserts]
    bad = [i for i in np.flatnonzero(values < 0) if i < len(kinds) and kinds[i] == "domain"]
    return int(bad[0]) if bad else None


def _changed_sign(system: DAESystem, good, bad, p, u) -> int | None:
    """The first sign guard (a denominator) whose sign differs between the points `good` and `bad`."""
    before, after = _assert_values(system, good, p, u), _assert_values(system, bad, p, u)
    if before is None or after is None:
        return None
    kinds = [getattr(info, "kind", "assert") for info in system.asserts]
    changed = [i for i in np.flatnonzero(np.sign(before) != np.sign(after))
               if i < len(kinds) and kinds[i] == "sign" and np.isfinite(before[i])]
    return int(changed[0]) if changed else None


def _assert_values(system: DAESystem, point, p, u) -> np.ndarray | None:
    if point is None or system.assert_values is None:
        return None
    t, y, yp = point
    try:
        with np.errstate(all="ignore"):
            return np.asarray(system.assert_values(t, y, yp, p, u(t)), dtype=float)
    except (ArithmeticError, ValueError, TypeError):
        return None


def initialization_hint(system: DAESystem, t: float, p, u) -> str:
    """`; probably: ...` when the start values violate a domain guard (a failed initialization)."""
    index = _violated_domain(system, (t, np.asarray(system.y0, float), np.asarray(system.yp0, float)), p, u)
    if index is None:
        return ""
    return "; probably: " + violation_message(system, index, t).split("]: ", 1)[1]


def _residual_detail(system: DAESystem, t, y, yp, p, u) -> str:
    """`; the equation `...` (location) evaluates to nan` for the first residual row that is not finite."""
    try:
        with np.errstate(all="ignore"):
            r = np.asarray(system.residual(t, y, yp, p, u(t)), dtype=float)
    except (ArithmeticError, ValueError, TypeError):
        return ""
    rows = np.flatnonzero(~np.isfinite(r))
    if not rows.size:
        return ""
    row = int(rows[0])
    descriptions = system.equation_descriptions
    equation = descriptions[row] if row < len(descriptions) else f"residual row {row}"
    return f"; the equation {equation} evaluates to {value_text(r[row])}"


def value_text(value: float) -> str:
    """`nan`, `inf` or `-inf`."""
    return "nan" if np.isnan(value) else ("inf" if value > 0 else "-inf")


def first_nonfinite_output(values: np.ndarray) -> tuple[int, int] | None:
    """(column, row) of the first output time (column) holding a value that is not finite."""
    bad = ~np.isfinite(values)
    if not bad.any():
        return None
    column = int(np.flatnonzero(bad.any(axis=0))[0])
    return column, int(np.flatnonzero(bad[:, column])[0])
