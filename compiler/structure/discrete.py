"""Discrete-valued variables defined by ordinary equations: `Boolean on = x > 0.5;`.

A Boolean, Integer or `discrete Real` that no `when` clause assigns is a
function of the continuous state between events, so it is not an unknown
of the DAE: its defining equation `d = expr` (explicit in d) is removed and
`expr` substituted for d (and for `pre(d)`, equal to d between events)
everywhere. Its value stays available through the alias map.
"""

from __future__ import annotations

from dataclasses import replace

import symengine as se

from ...lang.diagnostics import error
from .. import symbolic
from ..algorithms import is_section_function
from ..flat import FlatModel, OriginKind, Variability
from .alias import Alias, substitute
from .. import symengine_api as api


def when_assigned(flat: FlatModel) -> set[str]:
    """Names assigned (not reinitialised) in some `when` branch."""
    names = set()
    for when in flat.whens:
        for _, actions in when.branches:
            names.update(a.target for a in actions if a.kind == "assign")
    return names


def eliminate_discrete_definitions(flat: FlatModel) -> tuple[FlatModel, dict[str, Alias]]:
    """(flat without the defining equations, name -> Alias(value = defining expression))."""
    assigned = when_assigned(flat)
    discrete = {symbolic.var(v.name) for v in flat.variables.values()
                if v.variability == Variability.DISCRETE and v.name not in assigned
                and not (v.top_level and v.causality == "input")}
    if not discrete:
        return flat, {}
    continuous = {symbolic.var(v.name) for v in flat.variables.values()
                  if v.variability == Variability.CONTINUOUS} if flat.function_calls else set()
    definitions: dict[str, Alias] = {}
    mapping: dict = {}
    kept = list(flat.equations)
    found = True
    while found:  # a connection `a.y = b.u` defines b.u only once a.y is known: repeat to a fixed point
        found, pending = False, []
        for eq in kept:
            residual = substitute(eq.residual, mapping)
            present = sorted((s for s in residual.free_symbols if s in discrete), key=lambda s: s.name)
            target = _explicit_target(residual, present)
            if target is None:
                pending.append(replace(eq, residual=residual))
                continue
            found = True
            coefficient = se.expand(_collapse(symbolic.differentiate(residual, target)))  # +-1
            value = se.expand(target - residual / coefficient)
            declared = flat.variables.get(target.name)
            if declared is not None and declared.type_name == "Real" and eq.origin.kind != OriginKind.CONNECTION:
                raise error("EF122", f"`{target.name}` is declared `discrete Real`, so it is assigned in a `when` "
                                     "clause, not by an equation that holds at all times (MLS §4.4.4); drop "
                                     "`discrete` or write the equation inside `when condition then ... end when;`",
                            eq.span)
            _check_discrete_time(flat, continuous, target, value, eq)
            if symbolic.pre(target) in value.free_symbols:
                # d = f(pre(d)) outside a when-clause has memory, so d is not a function of the
                # continuous state; between events it would be a fixed point of f, at an event a loop
                raise error("EF121", f"`{target.name}` is defined from its own `pre({target.name})` outside a "
                                     "`when` clause; a discrete variable with memory is assigned in a `when` "
                                     f"clause (`when condition then {target.name} = ...; end when;`)", eq.span)
            definitions[target.name] = Alias(target.name, None, value=value)
            mapping = {k: substitute(v, {target: value, symbolic.pre(target): value}) for k, v in mapping.items()}
            mapping[target] = mapping[symbolic.pre(target)] = value
        kept = pending
    undefined = sorted(s.name for s in discrete if s.name not in definitions)
    if undefined:
        variable = flat.variables[undefined[0]]
        raise error("EF120", f"the discrete variable `{undefined[0]}` is neither assigned in a `when` clause "
                             "nor defined by an equation `name = expression`", variable.span)
    equations = tuple(replace(eq, residual=substitute(eq.residual, mapping)) for eq in kept)
    return replace(flat, equations=equations), definitions


def _check_discrete_time(flat: FlatModel, continuous: set, target, value, eq) -> None:
    """EF123 when the value of discrete `target` calls a function (kept as code) on a continuous
    variable: such a call is no discrete-time expression (MLS 3.8.3), it would change between
    events without one; relations and `integer()` of the same argument are."""
    if not flat.function_calls:
        return
    found: list = []

    def continuous_call(node) -> bool:
        parts = symbolic.kept_call_parts(node.get_name()) if api.kind(node) == api.CALL else None
        call = flat.function_calls.get(parts[0]) if parts is not None else None
        if call is None or is_section_function(call.function):  # a section's relations make its events
            return False
        if not any(s in continuous or s == symbolic.TIME for a in node.args for s in a.free_symbols):
            return False
        found.append(parts[0])
        return True

    if api.any_call(value, continuous_call):
        name = flat.function_calls[found[0]].function
        raise error("EF123", f"`{target.name}` is discrete, but its equation calls `{name}` on a continuous "
                             "variable, which is no discrete-time expression (MLS 3.8.3); compute it in a `when` "
                             "clause, or from a relation or `integer()`", eq.span)


def _explicit_target(residual, present):
    """The discrete symbol the residual is explicit in (coefficient +-1, nothing else discrete), or None."""
    if len(present) != 1:
        return None
    target = present[0]
    coefficient = se.expand(_collapse(symbolic.differentiate(residual, target)))
    return target if coefficient in (1, -1) else None


def _collapse(expr):
    """`expr` with every Piecewise whose branches hold one same value replaced by that value.

    The derivative of `y - (if c then a else b)` by y keeps a Piecewise of zeros
    (`1 - Piecewise((0, c), (0, True))`), which is the constant 1.
    """
    args = getattr(expr, "args", ())
    if not args:
        return expr
    collapsed = [_collapse(a) if isinstance(a, se.Basic) else a for a in args]
    if api.kind(expr) == api.PIECEWISE:
        values = collapsed[0::2]
        if all(v == values[0] for v in values[1:]):
            return values[0]
    if all(c is a for c, a in zip(collapsed, args)):
        return expr
    return expr.func(*collapsed)
