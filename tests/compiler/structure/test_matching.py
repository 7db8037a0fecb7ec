"""Maximum matching: scipy's Hopcroft-Karp against networkx as the oracle."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from structure_strategies import bipartite_graphs

from mphlang.compiler.structure.graph import BipartiteGraph
from mphlang.compiler.structure.matching import Matching, maximum_matching, networkx_maximum_matching


def _is_consistent(matching: Matching, graph: BipartiteGraph) -> bool:
    for eq, var in enumerate(matching.eq_to_var):
        if var >= 0 and matching.var_to_eq[var] != eq:
            return False
    return matching.is_valid_for(graph) and matching.size == int(np.count_nonzero(matching.var_to_eq >= 0))


def test_three_equations_one_over_determined():
    graph = BipartiteGraph.from_incidence(3, [(0, 1), (1, 2), (0, 2), (2,)])
    matching = maximum_matching(graph)
    assert matching.size == 3
    assert len(matching.unmatched_eqs()) == 1


def test_var_mask_forbids_columns():
    graph = BipartiteGraph.from_incidence(2, [(0, 1), (0,)])
    matching = maximum_matching(graph, var_mask=np.array([False, True]))
    assert matching.eq_to_var.tolist() == [1, -1]


def test_a_chain_of_100000_equations_is_perfectly_matched():
    n = 100_000
    rows = [(i,) if i == 0 else (i - 1, i) for i in range(n)]
    matching = maximum_matching(BipartiteGraph.from_incidence(n, rows))
    assert matching.eq_to_var.tolist() == list(range(n))


@settings(max_examples=200, deadline=None)
@given(bipartite_graphs())
def test_matching_is_maximum_as_networkx(graph):
    ours, oracle = maximum_matching(graph), networkx_maximum_matching(graph)
    assert _is_consistent(ours, graph) and _is_consistent(oracle, graph)
    assert ours.size == oracle.size


@settings(max_examples=100, deadline=None)
@given(bipartite_graphs(), st.data())
def test_matching_size_is_invariant_under_shuffling(graph, data):
    eq_order = data.draw(st.permutations(range(graph.n_eqs)))
    var_order = data.draw(st.permutations(range(graph.n_vars)))
    assert maximum_matching(graph.relabel(eq_order, var_order)).size == maximum_matching(graph).size


@settings(max_examples=100, deadline=None)
@given(bipartite_graphs(), st.data())
def test_masked_matching_is_maximum_as_networkx(graph, data):
    mask = np.array(data.draw(st.lists(st.booleans(), min_size=graph.n_vars, max_size=graph.n_vars)), dtype=bool)
    ours = maximum_matching(graph, var_mask=mask)
    assert all(mask[v] for _, v in ours.pairs())
    assert ours.size == networkx_maximum_matching(graph, var_mask=mask).size


@settings(max_examples=200, deadline=None)
@given(bipartite_graphs(), st.randoms(use_true_random=False))
def test_greedy_matcher_keeps_an_equation_exactly_when_it_raises_the_maximum_matching(graph, rng):
    """Matroid greedy: equation k is kept iff the maximum matching of rows 0..k is larger than
    that of rows 0..k-1 (networkx as the oracle), whatever matching the search starts from."""
    from mphlang.compiler.structure.matching import GreedyMatcher

    order = list(range(graph.n_eqs))
    rng.shuffle(order)
    matcher = GreedyMatcher(graph)
    kept = [eq for eq in order if matcher.add(eq)]
    previous = 0
    for k, eq in enumerate(order):
        prefix = BipartiteGraph.from_incidence(graph.n_vars, [graph.eq_vars[e] for e in order[:k + 1]])
        size = networkx_maximum_matching(prefix).size
        assert (eq in kept) == (size > previous)
        previous = size
    result = matcher.matching()
    assert result.is_valid_for(graph) and np.flatnonzero(result.eq_to_var >= 0).tolist() == sorted(kept)


def test_greedy_matcher_rematches_after_unmatch():
    from mphlang.compiler.structure.matching import GreedyMatcher

    graph = BipartiteGraph.from_incidence(2, [(0,), (0, 1), (1,)])
    matcher = GreedyMatcher(graph)
    assert matcher.add(0) and matcher.add(1) and not matcher.add(2)
    matcher.unmatch([0, 1])
    assert matcher.add(2) and matcher.add(1) and not matcher.add(0)
