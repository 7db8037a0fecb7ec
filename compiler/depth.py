"""Depth and size of symbolic expressions, bounded by `limits.expression_depth` and `expression_size`.

Inlining a function substitutes its arguments into its body, so nested calls multiply depth:
`f2(u) = f1(f1(u))`, `f3(u) = f2(f2(u))`, ... give an expression 2^k levels deep from a few
lines. Every later stage walks expressions (differentiation, printing) and the generated Python
has a nesting limit of its own (200 parentheses), so a too-deep result is refused where it is
built, with the call in the message, instead of failing later as an internal error. The tree
size (nodes counted with repetition) grows faster still: a body that uses its argument twice
gives 2^(2^k) leaves, which no walk that does not share subtrees (printing, differentiation)
finishes.

The depth is the number of nodes on the longest path from the root to a leaf (a symbol or a
number has depth 1). Inlined expressions share subtrees, so depths are memoised per node: the
walk costs one visit per distinct node, iteratively (no recursion on the depth it measures).
"""

from __future__ import annotations

import numpy as np

from ..lang import limits

_MEMO_SIZE = 200_000
"""Distinct nodes remembered before the memo starts afresh (it is only a cache)."""


class DepthMeter:
    """`meter.exceeds(expr)`: whether `expr` is deeper or larger than the limits in force; memoised."""

    def __init__(self):
        self._known: dict = {}
        self._caps = (0, 0)

    def exceeds(self, value) -> tuple[str, int] | None:
        """("depth" | "size", the limit) when `value` (an expression or an array of them) is deeper
        than `limits.expression_depth` or, as a tree, has more nodes than `limits.expression_size`."""
        caps = (limits.current().expression_depth + 1, limits.current().expression_size + 1)
        if caps != self._caps or len(self._known) > _MEMO_SIZE:
            self._known, self._caps = {}, caps
        items = value.flat if isinstance(value, np.ndarray) else (value,)
        for item in items:
            if not hasattr(item, "args"):
                continue
            depth, size = self._measure(item)
            if depth >= caps[0]:
                return "depth", caps[0] - 1
            if size >= caps[1]:
                return "size", caps[1] - 1
        return None

    def _measure(self, expr) -> tuple[int, int]:
        """(min(depth, cap), min(tree size, cap)) of `expr`: an explicit-stack post-order walk."""
        known, (depth_cap, size_cap) = self._known, self._caps
        stack = [(expr, False)]
        while stack:
            node, expanded = stack.pop()
            if node in known:
                continue
            args = node.args
            if not args:
                known[node] = (1, 1)
            elif expanded:
                measures = [known[a] for a in args]
                known[node] = (min(depth_cap, 1 + max(d for d, _ in measures)),
                               min(size_cap, 1 + sum(n for _, n in measures)))
            else:
                stack.append((node, True))
                stack += [(a, False) for a in args if a not in known]
        return known[expr]
