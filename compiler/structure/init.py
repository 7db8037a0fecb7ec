"""The initialization problem (SPEC §1.7).

The index-1 system F = 0 has n equations in n unknowns y plus the
derivatives y'_s of the n_s states: n_s more conditions are needed. They
come from, in order of priority: `initial equation`s, `fixed = true` start
values of states (held at their start), `fixed = true` start values of
non-states (the equation `v = start`), then — when that is not enough —
states with a `start` value, fixed to it (reported), and finally states
without one, fixed at 0 (warned).

Which conditions count is decided on the bipartite graph of F and the
conditions over (y, y'_s), not by counting: each condition is kept when it
enlarges a matching (`matching.GreedyMatcher`), so the kept ones are the
highest-priority set that can hold independently. A condition left out is
structurally redundant: `fixed = true` on every current of a cut set of
inductors, or on both coordinates of a pendulum whose length is a constraint.
The redundant ones live in the over-determined Dulmage-Mendelsohn part of the
problem, which is self-contained; `consistency.check_redundant` solves that
part without them and evaluates them there. Consistent ones are dropped with a
warning naming them (as OpenModelica does); an inconsistent one is an error
naming the conditions and equations that disagree.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import symengine as se

from ...lang.diagnostics import Diagnostic, Note, error
from .. import symbolic
from ..flat import FlatEquation, Origin, OriginKind, Variability
from . import consistency, dm, reassemble
from .alias import substitute
from .graph import BipartiteGraph
from .matching import GreedyMatcher, Matching, maximum_matching
from .structured import InitProblem

log = logging.getLogger(__name__)
MAX_LISTED = 12


@dataclass(frozen=True)
class Condition:
    """One initial condition: an equation, or a state held at its start value."""

    equation: FlatEquation
    """As a residual (`x - start` for a held state)."""
    state: int = -1
    """Index into y of the state it holds, or -1 for an equation."""


def initial_problem(flat, aliases, layout, space, equations) -> InitProblem:
    """Choose the initial conditions of the index-1 system `equations` (see module docstring)."""
    state_index = {s.name: i for i, (s, d) in enumerate(zip(layout.y, layout.differential)) if d}
    conditions = _conditions(flat, aliases, state_index)
    graph, n_rows = _graph(equations, conditions, layout, state_index)
    matcher = GreedyMatcher(graph, _padded(maximum_matching(_first_rows(graph, n_rows)), graph))
    redundant, over = _redundant(graph, n_rows, len(equations), matcher)
    if redundant:
        problem = _OverPart(flat, aliases, space, layout, equations, conditions)
        problem.check(over, redundant)
    dropped = set(redundant)
    kept = [c for k, c in enumerate(conditions) if len(equations) + k not in dropped]
    held = {c.state for c in kept if c.state >= 0}
    chosen, zero = _choose_states(matcher, n_rows, held, state_index, aliases.variables)
    guessed = tuple(s.name for s, d in zip(layout.y, layout.differential)
                    if not d and aliases.variables.get(s.name) is not None
                    and aliases.variables[s.name].start is not None)
    return InitProblem(tuple(c.equation for c in kept if c.state < 0),
                       tuple(sorted(held | {state_index[n] for n in chosen + zero})), tuple(chosen), tuple(zero),
                       guessed, tuple(describe_condition(conditions[r - len(equations)].equation) for r in redundant))


def _conditions(flat, aliases, state_index) -> list[Condition]:
    """Initial equations, then fixed states, then fixed non-states (`v = start`): priority order."""
    substitution = aliases.substitution
    found = [Condition(_substituted(eq, substitution)) for eq in flat.initial_equations]
    held, starts = [], []
    for variable in aliases.variables.values():
        if not variable.fixed or variable.variability != Variability.CONTINUOUS or variable.start is None:
            continue
        if variable.name in aliases.aliases or (variable.top_level and variable.causality == "input"):
            continue
        residual = symbolic.var(variable.name) - variable.start
        equation = FlatEquation(residual, Origin(OriginKind.START, variable.component), variable.span,
                                f"{variable.name} = start")
        if variable.name in state_index:
            held.append(Condition(equation, state_index[variable.name]))
        else:
            starts.append(Condition(equation))
    return found + held + starts


def _substituted(eq: FlatEquation, substitution: dict) -> FlatEquation:
    """`eq` with the aliases replaced, on both sides too (so it prints as `lhs = rhs`)."""
    residual = substitute(eq.residual, substitution)
    if residual is eq.residual:
        return eq
    sides = [substitute(side, substitution) if isinstance(side, se.Basic) else side for side in (eq.lhs, eq.rhs)]
    return FlatEquation(residual, eq.origin, eq.span, eq.text, *sides)


def _graph(equations, conditions, layout, state_index) -> tuple[BipartiteGraph, int]:
    """Rows: F, the conditions, then one candidate `x = start` per state; columns: y, then y'_s.
    Also the number of rows before the candidates."""
    column = {s: j for j, s in enumerate(unknown_symbols(layout))}
    residuals = [eq.residual for eq in equations] + [c.equation.residual for c in conditions]
    rows = [[column[s] for s in r.free_symbols if s in column] for r in residuals]
    rows += [[i] for i in sorted(state_index.values())]
    return BipartiteGraph.from_incidence(len(column), rows), len(residuals)


def unknown_symbols(layout) -> list:
    """The unknowns of the initial problem: y, then the derivatives of the states (by state).
    A derivative that is a state itself (x and der(x) both states) is one unknown: the
    generated code ties its y and y' entries by an equation of its own."""
    in_y = set(layout.y)
    derivatives = sorted(layout.derivative_index, key=layout.derivative_index.get)
    return list(layout.y) + [d for d in derivatives if d not in in_y]


def _first_rows(graph: BipartiteGraph, n_rows: int) -> BipartiteGraph:
    return BipartiteGraph(graph.n_vars, graph.eq_vars[:n_rows])


def _padded(matching, graph: BipartiteGraph):
    """`matching` of the first rows, extended with unmatched rows to all of `graph`'s."""
    eq_to_var = list(matching.eq_to_var.tolist()) + [-1] * (graph.n_eqs - len(matching.eq_to_var))
    return Matching.from_eq_to_var(eq_to_var, graph.n_vars)


def _redundant(graph, n_rows: int, n_system: int, matcher: GreedyMatcher):
    """Condition rows left out (rows of `graph`) and the over-determined part they belong to:
    that part is matched again, system equations first, then the conditions by priority."""
    current = matcher.matching()
    if all(current.eq_to_var[r] >= 0 for r in range(n_rows)):
        return [], None  # every condition holds independently: the usual case, no search
    first = Matching.from_eq_to_var(current.eq_to_var[:n_rows], graph.n_vars)
    parts = dm.dulmage_mendelsohn(_first_rows(graph, n_rows), first)
    matcher.unmatch(parts.over_eqs)
    for row in (r for r in parts.over_eqs if r < n_system):
        assert matcher.add(row), "the index-1 system alone is structurally regular"
    return [row for row in parts.over_eqs if row >= n_system and not matcher.add(row)], parts


def _choose_states(matcher: GreedyMatcher, n_rows: int, held: set, state_index, variables):
    """States fixed to their start because the conditions leave them free: those with a start
    value first (declaration order), then the rest at 0. A state the conditions determine
    already is skipped: its candidate row `x = start` finds no augmenting path."""
    free = [name for name, i in state_index.items() if i not in held]
    has_start = {n for n in free if variables.get(n) is not None and variables[n].start is not None}
    candidate = {state: n_rows + k for k, state in enumerate(sorted(state_index.values()))}
    needed = matcher.var_to_eq.count(-1)
    chosen, zero = [], []
    for group, names in ((chosen, [n for n in free if n in has_start]), (zero, [n for n in free if n not in has_start])):
        for name in names:
            if needed and matcher.add(candidate[state_index[name]]):
                group.append(name)
                needed -= 1
    for name in zero:
        log.warning("state %s has no start value; it starts at 0", name)
    return chosen, zero


def describe_condition(equation: FlatEquation) -> str:
    """A condition as reports list it: `x = 2 (initial equation)`, `x = 1 (start, fixed = true)`."""
    if equation.origin.kind == OriginKind.START:
        name = equation.text.removesuffix(" = start")
        start = se.expand(symbolic.var(name) - equation.residual)
        return f"{name} = {symbolic.to_modelica(start)} (start, fixed = true)"
    return f"{equation.equation_text()} [{equation.origin.describe()}]"


class _OverPart:
    """The over-determined part of the initial problem, checked for consistency (module docstring)."""

    def __init__(self, flat, aliases, space, layout, equations, conditions):
        self.flat, self.aliases, self.space, self.layout = flat, aliases, space, layout
        self.equations, self.conditions = equations, conditions
        self.symbols = unknown_symbols(layout)

    def row(self, r: int) -> FlatEquation:
        n = len(self.equations)
        return self.equations[r] if r < n else self.conditions[r - n].equation

    def check(self, parts, redundant: list[int]) -> None:
        """Warn about the consistent redundant conditions; raise ES020 for inconsistent ones."""
        dropped = set(redundant)
        kept = [r for r in parts.over_eqs if r not in dropped]
        values = reassemble.start_point(self.flat, self.aliases, self.space)
        verdict = consistency.check_redundant([self.row(r).residual for r in kept],
                                              [self.symbols[v] for v in parts.over_vars],
                                              [self.row(r).residual for r in redundant], values)
        determined = _names(dict.fromkeys(self.space.base_name(self.space.index[self.symbols[v]])
                                          for v in parts.over_vars))
        if verdict.solved and not all(verdict.consistent):
            raise self._inconsistent(kept, redundant, verdict, determined)
        checked = "consistent with the others" if verdict.solved else "not checked: the others could not be solved"
        rows = [self.row(r) for r in redundant]
        notes = [Note(f"also left out: {describe_condition(eq)}", eq.span) for eq in rows[1:MAX_LISTED]]
        plural = "s" if len(rows) > 1 else ""
        warning = Diagnostic("ES021", f"redundant initial condition{plural} left out: {describe_condition(rows[0])}"
                                      f"{f' and {len(rows) - 1} more' if plural else ''}; the other conditions "
                                      f"already determine {determined} ({checked})",
                             rows[0].span, tuple(notes), "warning")
        log.warning("%s", warning.render())

    def _inconsistent(self, kept, redundant, verdict, determined: str):
        """ES020 at the condition of highest priority involved, naming every one of them."""
        bad = [(r, value) for r, value, ok in zip(redundant, verdict.residuals, verdict.consistent) if not ok]
        involved = [r for r in kept if r >= len(self.equations)] + [r for r, _ in bad]
        main = self.row(involved[0])
        listed = " and ".join(describe_condition(self.row(r)) for r in involved[:3]) + (", ..." if len(involved) > 3 else "")
        notes = [Note(f"{describe_condition(self.row(r))} is off by {value:.6g} where the others hold", self.row(r).span)
                 for r, value in bad]
        notes += [Note(f"also involved: {describe_condition(self.row(r))}", self.row(r).span) for r in involved[1:]
                  if r not in dict(bad)][:MAX_LISTED]
        notes += [Note(f"through the model equation {describe_condition(self.row(r))}", self.row(r).span)
                  for r in kept if r < len(self.equations)][:MAX_LISTED]
        return error("ES020", f"inconsistent initial conditions for {determined}: {listed} cannot "
                              f"{'both' if len(involved) == 2 else 'all'} hold", main.span, *notes)


def _names(names) -> str:
    names = list(names)
    return ", ".join(names[:20]) + (f", ... ({len(names) - 20} more)" if len(names) > 20 else "")
