"""Domain guards: the places where a model's math can leave its domain, watched during simulation.

The Modelica specification leaves no result for `sqrt(v)` with v < 0 ("otherwise an error
occurs", MLS §3.7.1), `log(u)` with u <= 0 and `asin(u)`, `acos(u)` with |u| > 1 (§3.7.3), nor
for a division by zero. A run that meets one must fail there, saying which equation and where,
and keep the results computed before, instead of reporting success over NaN. The compiler finds
each such argument in the continuous-time equations, with the condition of the `if` branch it
sits in, and hands it to the runtime next to the model's own asserts:

- a `domain` guard is a Boolean condition that must hold (`x >= 0`, or `not c or x >= 0`
  inside `if c then sqrt(x) else ...`), checked like an assert;
- a `sign` guard is a denominator whose value must keep its sign: a change of sign between
  two points means the solution passed through a pole (`y = 1/(x - 0.5)` with x rising through
  0.5 never evaluates exactly 0, but its sign flips). Only denominators outside `if` branches get
  one: a branch usually exists to avoid the pole.

Arguments without symbols were already checked while flattening (`symbolic.real_or_error`).
"""

from __future__ import annotations

from dataclasses import dataclass

import symengine as se

from . import symbolic
from . import symengine_api as api
from .flat import FlatEquation, FlatModel
from .structure.alias import substitute

DOMAIN = "domain"
SIGN = "sign"


@dataclass(frozen=True)
class Guard:
    """One watched argument."""

    kind: str
    """`domain` (the condition must hold) or `sign` (the value must keep its sign)."""
    value: object
    """symengine: the condition of a `domain` guard, the denominator of a `sign` guard."""
    message: str
    """What went wrong, with the equation (the runtime adds the time and the location)."""
    location: str
    """`file:line:col` of the equation."""


def domain_guards(flat: FlatModel) -> list[Guard]:
    """The guards of the continuous-time equations of `flat`, each argument once (first equation)."""
    found: dict[tuple, Guard] = {}
    for equation in flat.equations:
        for guard in _guards_in(equation):
            found.setdefault((guard.kind, guard.value), guard)
    return list(found.values())


def _guards_in(equation: FlatEquation):
    """The guards of one equation: an iterative walk (no recursion on the expression's depth)."""
    pending = [(equation.residual, ())]
    while pending:
        node, path = pending.pop()
        kind = api.kind(node)
        if kind in api.LEAVES or api.is_boolean(node):
            continue  # relations decide branches: their operands are not evaluated as values
        if kind == api.PIECEWISE:
            pending += _branches(node, path)
            continue
        guard = _guard_at(node, kind, path, equation)
        if guard is not None:
            yield guard
        pending += [(arg, path) for arg in node.args]


def _branches(node, path: tuple) -> list:
    """(value, conditions under which it is evaluated) for each branch of a Piecewise."""
    args, out, before = node.args, [], []
    for value, condition in zip(args[0::2], args[1::2]):
        taken = tuple(se.Not(c) for c in before) + (() if condition == se.true else (condition,))
        out.append((value, path + taken))
        before.append(condition)
    return out


def _guard_at(node, kind: str, path: tuple, equation: FlatEquation) -> Guard | None:
    args = node.args
    if kind == "log" and args[0].free_symbols:
        return _domain(se.Gt(args[0], 0), path, equation, f"log of a value that is not positive: `{_text(args[0])}`",
                       "log(u) needs u > 0, MLS §3.7.3")
    if kind in ("asin", "acos") and args[0].free_symbols:
        inside = se.And(se.Ge(args[0], -1), se.Le(args[0], 1))
        return _domain(inside, path, equation, f"{kind} of a value outside [-1, 1]: `{_text(args[0])}`",
                       f"{kind}(u) needs -1 <= u <= 1, MLS §3.7.3")
    if kind != api.POW or not args[0].free_symbols or not api.is_number(args[1]):
        return None
    base, exponent = args[0], float(args[1])
    if not exponent.is_integer():
        requirement = se.Gt(base, 0) if exponent < 0 else se.Ge(base, 0)
        name = "sqrt" if exponent == 0.5 else "a fractional power"
        return _domain(requirement, path, equation, f"{name} of a negative value: `{_text(base)}`",
                       "sqrt(v) needs v >= 0, MLS §3.7.1" if exponent == 0.5 else
                       "a real power with a fractional exponent needs a base >= 0")
    if exponent < 0 and not path:
        return Guard(SIGN, base, f"division by zero: `{_text(base)}` passes through 0 in "
                     f"`{equation.equation_text()}`", _where(equation))
    return None


def _domain(requirement, path: tuple, equation: FlatEquation, what: str, rule: str) -> Guard:
    condition = se.Or(se.Not(se.And(*path)), requirement) if path else requirement
    return Guard(DOMAIN, condition, f"{what} in `{equation.equation_text()}` ({rule})", _where(equation))


def _text(expr) -> str:
    return symbolic.to_modelica(expr)


def _where(equation: FlatEquation) -> str:
    return str(equation.span) if equation.span is not None else ""


def guard_asserts(guards: list[Guard], mapping: dict, has_place) -> list[tuple[Guard, object]]:
    """(guard, watched value) for each of `guards` whose symbols all satisfy `has_place(name)`
    once eliminated aliases are substituted (`mapping`): the condition of a domain guard, the
    denominator of a sign guard. A guard with a symbol that has no place in the solved system is
    left out: it never stops a build."""
    kept = []
    for guard in guards:
        value = substitute(guard.value, mapping)
        if all(has_place(s.name) for s in value.free_symbols):
            kept.append((guard, value))
    return kept
