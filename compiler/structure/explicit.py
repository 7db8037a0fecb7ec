"""`eliminate_explicit(structured) -> StructuredDAE`: algebraic unknowns solved in closed form.

After alias elimination a component model still carries many algebraic
unknowns that one equation determines explicitly: a spring's `f_c =
c*(s_rel - s_rel0)`, a damper's `f = f_c + f_d`, a flange position `s -
L/2`. The solver need not iterate on them. Every 1x1 block of the BLT whose
equation is linear in its variable v, r = a*v + b(...) with the coefficient a
free of unknowns, defines

    v = -r(v = 0) / a        (exact, because r is linear in v),

and, taken in BLT order, that expression only involves states, parameters,
inputs and variables solved before it, so it can be substituted into every
later equation (this is the causalization of Elmqvist's Dymola and of
OpenModelica's backend; here the remaining system stays implicit).

Why dividing by a is safe: the Jacobian of the index-1 system is block
triangular along the BLT, so its determinant is the product of the blocks'
determinants; a = 0 would make the whole system singular, the case the
solver could not handle either.

The eliminated variables become output expressions (as aliases do), so
results still show every name, and events, asserts and `when` clauses see
them through the alias mapping. Substitution is skipped where it would blow
expressions up (`MAX_OPERATIONS`) and for the equations and candidates of
the state-selection groups the runtime monitors (their rows are Jacobian
rows it reads).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import symengine as se

from ..flat import FlatEquation
from .alias import Alias, substitute
from .blt import Block
from .reassemble import partial_derivative
from .structured import InitProblem, Layout, StructuredDAE

MAX_OPERATIONS = 40
"""Largest substituted expression (symengine operation count) eliminated; larger ones stay unknowns,
so a long causal chain (a + b + c + ...) does not grow quadratically."""


@dataclass(frozen=True)
class Solved:
    """One eliminated unknown: `symbol = value`, from `equation` of the structure stage."""

    symbol: se.Symbol
    value: se.Basic
    """Over states, derivatives, parameters, inputs, time and the unknowns left."""
    equation: FlatEquation


def eliminate_explicit(structured: StructuredDAE, keep_equations=(), keep_symbols=()) -> StructuredDAE:
    """`structured` without its explicitly solvable algebraic unknowns (see module docstring).

    `keep_equations` (indices) and `keep_symbols` stay in the system whatever their form.
    """
    solved = _solve_in_blt_order(structured, set(keep_equations), set(keep_symbols))
    if not solved:
        return structured
    eliminated_rows = {row for row, _ in solved.values()}
    mapping = {symbol: value for symbol, (_, value) in solved.items()}
    kept_rows = [e for e in range(len(structured.equations)) if e not in eliminated_rows]
    new_row = {e: k for k, e in enumerate(kept_rows)}
    equations = tuple(_substituted(structured.equations[e], mapping) for e in kept_rows)
    layout = _reduced_layout(structured.layout, mapping, new_row)
    return replace(
        structured,
        aliases=_extended_aliases(structured, mapping),
        equations=equations,
        layout=layout,
        blocks=tuple(_remapped_blocks(structured, mapping, new_row, layout)),
        block_kinds=_remapped_kinds(structured, mapping),
        torn=(),
        init=_substituted_init(structured.init, mapping),
        state_groups=tuple(replace(g, eqs=tuple(new_row[e] for e in g.eqs)) for g in structured.state_groups
                           if all(e in new_row for e in g.eqs)),
        explicit=tuple(Solved(symbol, value, structured.equations[row]) for symbol, (row, value) in solved.items()),
    )


def _solve_in_blt_order(structured: StructuredDAE, keep_equations: set, keep_symbols: set) -> dict:
    """Eliminated symbol -> (its equation's row, its expression), in BLT order."""
    layout = structured.layout
    solve_for = layout.solved_symbols()
    n_algebraic = len(layout.algebraics)
    unknowns = set(solve_for)
    solved: dict = {}
    mapping: dict = {}  # the same solutions, symbol -> value, for substitution
    for block in structured.blocks:
        if len(block.eqs) != 1 or block.vars[0] >= n_algebraic:
            continue  # loops stay implicit; state derivatives are y' of the solver
        row, symbol = block.eqs[0], solve_for[block.vars[0]]
        if row in keep_equations or symbol in keep_symbols:
            continue
        value = _explicit_value(substitute(structured.equations[row].residual, mapping), symbol, unknowns)
        if value is not None:
            solved[symbol] = (row, value)
            mapping[symbol] = value
            unknowns.discard(symbol)
    return solved


def _explicit_value(residual, symbol, unknowns: set):
    """-r(v = 0) / (dr/dv), or None when r is not linear in v with a coefficient free of unknowns,
    or the result is too large."""
    coefficient = partial_derivative(residual, symbol)
    if coefficient == 0 or not coefficient.free_symbols.isdisjoint(unknowns):
        return None
    value = -residual.xreplace({symbol: se.Integer(0)})
    if coefficient != 1:
        value = value / coefficient
    if symbol in value.free_symbols or se.count_ops(value) > MAX_OPERATIONS:
        return None
    return value


def _substituted(eq: FlatEquation, mapping: dict) -> FlatEquation:
    residual = substitute(eq.residual, mapping)
    return eq if residual is eq.residual else FlatEquation(residual, eq.origin, eq.span, eq.text)


def _reduced_layout(layout: Layout, mapping: dict, new_row: dict) -> Layout:
    """y without the eliminated algebraics; states and state-set members keep their indices (they
    come first); the state sets' rows renumbered (they are never eliminated)."""
    keep = [k for k, symbol in enumerate(layout.y) if symbol not in mapping]
    sets = tuple(replace(spec, levels=tuple(tuple(new_row[e] for e in level) for level in spec.levels))
                 for spec in layout.state_sets)
    return Layout(tuple(layout.y[k] for k in keep), tuple(layout.differential[k] for k in keep),
                  dict(layout.derivative_index),
                  tuple(s for s in layout.dummy_derivatives if s not in mapping), sets)


def _remapped_blocks(structured: StructuredDAE, mapping: dict, new_row: dict, layout: Layout):
    """The BLT blocks left, over the reduced equations and unknowns (still in BLT order: only
    variables solved earlier were substituted)."""
    old = structured.layout.solved_symbols()
    new_var = {symbol: k for k, symbol in enumerate(layout.solved_symbols())}
    for block in structured.blocks:
        if any(old[v] in mapping for v in block.vars):
            continue
        yield Block(tuple(new_row[e] for e in block.eqs), tuple(new_var[old[v]] for v in block.vars))


def _remapped_kinds(structured: StructuredDAE, mapping: dict) -> tuple[str, ...]:
    """The kinds of the blocks `_remapped_blocks` keeps."""
    old = structured.layout.solved_symbols()
    return tuple(kind for block, kind in zip(structured.blocks, structured.block_kinds)
                 if not any(old[v] in mapping for v in block.vars))


def _extended_aliases(structured: StructuredDAE, mapping: dict) -> dict:
    """Aliases with eliminated targets substituted, plus one known-expression alias per eliminated
    flat variable (dummy derivatives are no flat variables: they have no name in results)."""
    aliases = {}
    for name, alias in structured.aliases.items():
        value = alias.expression()
        substituted = substitute(value, mapping)
        aliases[name] = alias if substituted is value else Alias(name, None, value=substituted)
    for symbol, value in mapping.items():
        if symbol.name in structured.flat.variables:
            aliases[symbol.name] = Alias(symbol.name, None, value=value)
    return aliases


def _substituted_init(init: InitProblem, mapping: dict) -> InitProblem:
    return replace(init, equations=tuple(_substituted(eq, mapping) for eq in init.equations))


def solver_system(structured: StructuredDAE, explicit: bool = True) -> StructuredDAE:
    """The system the code computes: `structured` without its closed-form algebraics
    (`eliminate_explicit`, skipped without `explicit`), the rows and members of its state sets kept
    as they are.

    Nothing in those rows is substituted, so the run-time test of a choice (the conditioning
    of d rows / d candidates) reads the same matrix the structure stage chose from; with
    closed-form values substituted it would judge other, total derivatives.
    """
    if not explicit:
        return structured
    sets = structured.layout.state_sets
    rows = {row for spec in sets for level in spec.levels for row in level}
    symbols = structured.layout.set_members()
    unknown = set(structured.layout.y) | set(structured.layout.derivative_index)
    symbols.update(s for row in rows for s in structured.equations[row].residual.free_symbols & unknown)
    return eliminate_explicit(structured, rows, symbols)
