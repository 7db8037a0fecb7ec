"""Maximum bipartite matching of equations to variables.

The scaling path is scipy's compiled Hopcroft-Karp
(`scipy.sparse.csgraph.maximum_bipartite_matching`); networkx's version
recurses past Python's limit near 10,000 nodes and is slow at 100,000, so it
only serves as the test oracle (`networkx_maximum_matching`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.sparse.csgraph import maximum_bipartite_matching

from .graph import BipartiteGraph


@dataclass(frozen=True)
class Matching:
    """A matching: `eq_to_var[eq]` and `var_to_eq[var]`, -1 where unmatched (mutual inverses)."""

    eq_to_var: np.ndarray
    """Per equation, the variable it is matched to (solved for), or -1."""
    var_to_eq: np.ndarray
    """Per variable, the equation it is matched to, or -1."""

    @classmethod
    def from_eq_to_var(cls, eq_to_var, n_vars: int) -> Matching:
        """Build both arrays from `eq_to_var` (checked to be a matching)."""
        eq_to_var = np.asarray(eq_to_var, dtype=np.int64).copy()
        var_to_eq = np.full(n_vars, -1, dtype=np.int64)
        matched = np.flatnonzero(eq_to_var >= 0)
        var_to_eq[eq_to_var[matched]] = matched
        if np.count_nonzero(var_to_eq >= 0) != len(matched):
            raise ValueError("eq_to_var matches a variable to two equations")
        return cls(eq_to_var, var_to_eq)

    @property
    def size(self) -> int:
        """Number of matched pairs."""
        return int(np.count_nonzero(self.eq_to_var >= 0))

    def unmatched_eqs(self) -> np.ndarray:
        return np.flatnonzero(self.eq_to_var < 0)

    def unmatched_vars(self) -> np.ndarray:
        return np.flatnonzero(self.var_to_eq < 0)

    def pairs(self) -> list[tuple[int, int]]:
        """The matched `(eq, var)` pairs, by equation."""
        return [(int(e), int(v)) for e, v in enumerate(self.eq_to_var) if v >= 0]

    def is_valid_for(self, graph: BipartiteGraph) -> bool:
        """Every matched pair is an edge of `graph`."""
        return all(var in graph.eq_vars[eq] for eq, var in self.pairs())


def maximum_matching(graph: BipartiteGraph, var_mask=None) -> Matching:
    """A maximum matching (Hopcroft & Karp 1973, compiled in scipy); O(E sqrt(V)).

    With `var_mask` (bool per variable), only variables where it is true may
    be matched (Pantelides matches the highest derivatives only).
    """
    if graph.n_eqs == 0:
        return Matching(np.empty(0, dtype=np.int64), np.full(graph.n_vars, -1, dtype=np.int64))
    csr = graph.to_csr(var_mask)
    eq_to_var = maximum_bipartite_matching(csr, perm_type="column")
    return Matching.from_eq_to_var(eq_to_var, graph.n_vars)


def networkx_maximum_matching(graph: BipartiteGraph, var_mask=None) -> Matching:
    """The same with networkx's Hopcroft-Karp: the test oracle, for small graphs only."""
    import networkx as nx

    nxg = nx.Graph()
    eq_nodes = [("e", eq) for eq in range(graph.n_eqs)]
    nxg.add_nodes_from(eq_nodes)
    nxg.add_nodes_from(("v", var) for var in range(graph.n_vars))
    for eq, vars_ in enumerate(graph.eq_vars):
        nxg.add_edges_from((("e", eq), ("v", v)) for v in vars_ if var_mask is None or var_mask[v])
    pairs = nx.bipartite.hopcroft_karp_matching(nxg, top_nodes=eq_nodes)
    eq_to_var = np.full(graph.n_eqs, -1, dtype=np.int64)
    for (side, eq), (_, var) in pairs.items():
        if side == "e":
            eq_to_var[eq] = var
    return Matching.from_eq_to_var(eq_to_var, graph.n_vars)


class GreedyMatcher:
    """A matching grown one equation at a time: `add(eq)` keeps `eq` when an augmenting path
    (Berge 1957) reaches an unmatched variable, else leaves it out.

    Trying equations in priority order gives a greedy basis of the transversal matroid: the
    kept equations are the highest-priority set that can be matched at all (Edmonds 1971),
    the ones left out are structurally redundant given those before them. Variables visited by
    a failed search cannot reach a free variable until some search succeeds, so marks are
    reset only after a success (Kuhn's algorithm with persistent marks): between two successes
    every edge is scanned once. The search is an explicit stack.
    """

    def __init__(self, graph: BipartiteGraph, matching: Matching | None = None):
        self.eq_vars = graph.eq_vars
        if matching is None:
            self.eq_to_var, self.var_to_eq = [-1] * graph.n_eqs, [-1] * graph.n_vars
        else:
            self.eq_to_var, self.var_to_eq = matching.eq_to_var.tolist(), matching.var_to_eq.tolist()
        self._mark = [0] * graph.n_vars
        self._stamp = 1

    def unmatch(self, eqs) -> None:
        """Free the equations `eqs` and their variables (to match them again in another order)."""
        for eq in eqs:
            var = self.eq_to_var[eq]
            if var >= 0:
                self.var_to_eq[var] = -1
                self.eq_to_var[eq] = -1
        self._stamp += 1  # a freed variable may end a path a failed search gave up on

    def add(self, eq: int) -> bool:
        """Match `eq` (unmatched so far) by an augmenting path; False when none exists."""
        path = self._augmenting_path(eq)
        if path is None:
            return False
        for e, v in path:
            self.eq_to_var[e], self.var_to_eq[v] = v, e
        self._stamp += 1
        return True

    def _augmenting_path(self, root: int):
        """The (eq, var) pairs to match along an alternating path from `root` to a free variable."""
        mark, stamp = self._mark, self._stamp
        stack = [(root, 0)]
        chosen: list[int] = []
        while stack:
            eq, pos = stack[-1]
            vars_ = self.eq_vars[eq]
            while pos < len(vars_) and mark[vars_[pos]] == stamp:
                pos += 1
            if pos == len(vars_):
                stack.pop()
                if chosen:
                    chosen.pop()
                continue
            var = vars_[pos]
            mark[var] = stamp
            stack[-1] = (eq, pos + 1)
            chosen.append(var)
            if self.var_to_eq[var] < 0:
                return [(e, v) for (e, _), v in zip(stack, chosen)]
            stack.append((self.var_to_eq[var], 0))
        return None

    def matching(self) -> Matching:
        """The current matching."""
        return Matching.from_eq_to_var(self.eq_to_var, len(self.var_to_eq))
