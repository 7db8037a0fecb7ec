"""The virtual connection graph of overdetermined connectors (MLS 9.4).

An overdetermined type or record (one declaring `equalityConstraint`, e.g. an orientation matrix or
a reference angle) has more variables than its connections may equate: a loop of connections
equating them would over-determine the model. Its instances are the nodes of a graph whose edges
are `Connections.branch(a, b)` (a component's own relation between two of them: never broken)
and the `connect`s between connectors holding them (breakable). Each connected part gets one
root: a `Connections.root(a)` node, else the `Connections.potentialRoot(a, priority)` node of the
lowest priority number (the first such in declaration order on a tie). A spanning tree from the
roots keeps every branch and as many connects as close no loop; a connect left out is *broken*:
instead of equating the overdetermined variables it contributes `0 = equalityConstraint(a, b)`
(fewer residues). `Connections.isRoot(a)` is whether `a` was chosen as a root;
`Connections.rooted(a)` whether `a` is closer to its root than the other end of its branch.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field

from ..lang.diagnostics import Diagnostic
from ..lang.source import Span


@dataclass
class ConnectionGraph:
    """What the equations say about the overdetermined instances (paths), in writing order."""

    branches: list[tuple[str, str, Span | None]] = field(default_factory=list)
    roots: list[tuple[str, Span | None]] = field(default_factory=list)
    potential_roots: list[tuple[str, int, Span | None]] = field(default_factory=list)
    connects: list[tuple[str, str, int]] = field(default_factory=list)
    """(node a, node b, index of the connect record) for each overdetermined pair a connect joins."""

    @property
    def empty(self) -> bool:
        """Whether the model has no overdetermined connections at all."""
        return not (self.branches or self.roots or self.potential_roots or self.connects)


@dataclass
class SpanningTree:
    """The roots chosen, the connects broken, and each node's distance from its root."""

    roots: set[str]
    broken: set[tuple[str, str, int]]
    """Connects (as in `ConnectionGraph.connects`) that close a loop: equalityConstraint instead."""
    depth: dict[str, int]
    errors: list[Diagnostic]


def spanning_tree(graph: ConnectionGraph) -> SpanningTree:
    """Roots, broken connects and depths of `graph` (MLS 9.4.2), with EF024 for a loop of branches
    and for two definite roots in one connected part.

    Kruskal's construction: every branch joins the tree first (a branch closing a loop of branches
    is an error), then each connect in writing order joins it unless it closes a loop (broken)."""
    errors: list[Diagnostic] = []
    parent: dict[str, str] = {}

    def find(node: str) -> str:
        parent.setdefault(node, node)
        while parent[node] != node:
            parent[node] = parent[parent[node]]
            node = parent[node]
        return node

    adjacency: dict[str, list[str]] = {}

    def join(a: str, b: str) -> bool:
        if find(a) == find(b):
            return False
        parent[find(b)] = find(a)
        adjacency.setdefault(a, []).append(b)
        adjacency.setdefault(b, []).append(a)
        return True

    for a, b, span in graph.branches:
        if not join(a, b):
            errors.append(Diagnostic("EF024", f"`Connections.branch({a}, {b})` closes a loop of branches, which "
                                     "no connect can break (MLS 9.4.2)", span))
    broken = {edge for edge in graph.connects if not join(edge[0], edge[1])}
    chosen = _choose_roots(graph, find, errors)
    depth: dict[str, int] = {}
    for start in list(chosen.values()) + sorted(parent):
        if start in depth:
            continue
        depth[start] = 0
        queue = deque([start])
        while queue:
            node = queue.popleft()
            for other in adjacency.get(node, ()):
                if other not in depth:
                    depth[other] = depth[node] + 1
                    queue.append(other)
    return SpanningTree(set(chosen.values()), broken, depth, errors)


def _choose_roots(graph: ConnectionGraph, find, errors: list[Diagnostic]) -> dict[str, str]:
    """Part representative -> its root: the definite one, else the potential one of lowest priority."""
    chosen: dict[str, str] = {}
    for path, span in graph.roots:
        part = find(path)
        if part in chosen and chosen[part] != path:
            errors.append(Diagnostic("EF024", f"`{path}` and `{chosen[part]}` are both `Connections.root` of one "
                                     "connected set of overdetermined connectors (MLS 9.4.2)", span))
        chosen.setdefault(part, path)
    ranked = sorted(enumerate(graph.potential_roots), key=lambda item: (item[1][1], item[0]))
    for _order, (path, _priority, _span) in ranked:
        chosen.setdefault(find(path), path)
    return chosen


def is_rooted(tree: SpanningTree, graph: ConnectionGraph, node: str) -> bool:
    """`Connections.rooted(node)`: whether `node` is closer to its root than the other end of its branch."""
    for a, b, _span in graph.branches:
        if node in (a, b):
            other = b if node == a else a
            return tree.depth.get(node, 0) < tree.depth.get(other, 0)
    return node in tree.roots
