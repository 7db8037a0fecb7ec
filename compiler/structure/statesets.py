"""State sets: the dummy-derivative groups whose choice the runtime makes (and remakes).

Mattsson & Soederlind's choice of dummies (dummy.py) is valid while the
chosen columns of each group's matrix H = dG/dz stay nonsingular. Where H
is constant (a linear constraint of parameters only) the choice made at the
start values holds for ever. Every other BLT block of the highest-order
equations becomes a *state set*: all its candidates w, at every level, and
their derivatives der(w) are unknowns of the system, F reads der(w) from y,
and the runtime adds y[der(w)] - y'[w] = 0 for the pairs whose derivative is
not a dummy now (runtime/system.py, `StateSet`). OpenModelica's backend does
the same with its state sets (Mattsson, Olsson, Elmqvist, "Dynamic
selection of states in Dymola", Modelica Workshop 2000).

`state_sets` decides which blocks are watched and builds, per block, the
pairs, levels and candidate order the runtime needs; `reassemble.layout`
puts every pair's symbols into y.
"""

from __future__ import annotations

from dataclasses import dataclass

from .. import symbolic
from .reassemble import partial_derivative


@dataclass(frozen=True)
class StateSetSpec:
    """One state set in symbols and equation rows (the compiler's side of `runtime.system.StateSet`)."""

    pairs: tuple
    """(w, der(w)) symbols, ordered by the index of der(w)."""
    levels: tuple
    """Per level of the selection: the equation rows G_k (len(rows) dummies are chosen there)."""
    candidates: tuple
    """Pair indices of the level-1 candidates (the block's highest derivatives)."""
    below: tuple
    """Per pair (w, der(w)): the index of the pair (v, w) with der(v) = w, or -1."""
    rank: tuple
    """Per pair: the class of der(w) (stateSelect tier, derivative order, priority), 0 = first dummy."""
    dummies: tuple
    """Pair indices chosen as dummies at the start values."""

    @property
    def n_links(self) -> int:
        """Rows the runtime adds to F for this set: its pairs that are not dummies (any choice)."""
        return len(self.pairs) - sum(len(level) for level in self.levels)


def state_sets(equations, groups, space, orders, known) -> tuple[StateSetSpec, ...]:
    """The state sets of the groups of `dummy.select_dummy_derivatives` (see module docstring).

    `orders` is the selection's `dummy._Orders` (derivative links and stateSelect classes);
    `known` are the symbols with zero time derivative between events (parameters, constants).
    """
    by_block: dict[int, list] = {}
    for group in groups:
        by_block.setdefault(group.block, []).append(group)
    result = []
    for block in sorted(by_block):
        levels = sorted(by_block[block], key=lambda g: g.level)
        if all(_constant(equations, g, space, known) for g in levels):
            continue  # a linear constraint never degrades: the start choice stands
        result.append(_spec(levels, space, orders))
    return tuple(result)


def _constant(equations, group, space, known) -> bool:
    """Whether dG/dz of the group is a matrix of parameters only."""
    for row in group.eqs:
        residual = equations[row].residual
        for v in group.candidates:
            entry = partial_derivative(residual, space.symbols[v])
            if not entry.free_symbols <= known or symbolic.TIME in entry.free_symbols:
                return False
    return True


def _spec(levels, space, orders) -> StateSetSpec:
    """Pairs of every variable that can become a candidate at some level under some choice:
    the level-1 candidates and, below each, the chain of variables they are derivatives of."""
    derivatives: set[int] = set()
    for v in levels[0].candidates:
        while orders.pred[v] >= 0:
            derivatives.add(v)
            v = orders.pred[v]
    order = sorted(derivatives)
    pair_of = {v: q for q, v in enumerate(order)}
    pairs = tuple((space.symbols[orders.pred[v]], space.symbols[v]) for v in order)
    below = tuple(pair_of.get(orders.pred[v], -1) for v in order)
    keys = sorted({orders.dummy_key(v)[:3] for v in order})
    rank = tuple(keys.index(orders.dummy_key(v)[:3]) for v in order)
    dummies = tuple(sorted(pair_of[v] for g in levels for v in g.chosen))
    return StateSetSpec(pairs, tuple(tuple(g.eqs) for g in levels),
                        tuple(pair_of[v] for v in levels[0].candidates), below, rank, dummies)
