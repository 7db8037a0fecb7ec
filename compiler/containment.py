"""Bounds on the instance tree: containment cycles, nesting depth and the number of elements.

`model M  M m; end M;` would instantiate forever, and `Real a[1000000000]` would ask for
gigabytes before anything else is checked; both get a located error naming the declaration
(and, for a cycle, the chain of classes) before anything is built. The numbers are those of
`lang.limits`.
"""

from __future__ import annotations

from math import prod

from ..lang import ast, limits
from ..lang.diagnostics import Note
from ..lang.limits import element_count_text


def check_nesting(nodes: dict, node, comp: ast.Component, cls) -> None:
    """Refuse component `comp` (of class `cls`) inside instance `node` when a class would contain
    itself (EI010, the chain named) or components nest deeper than the limit (EI011)."""
    from .instantiate import StructuralError

    if cls.is_builtin:
        return
    chain = _ancestors(nodes, node)
    for position, ancestor in enumerate(chain):
        if not ancestor.cls.is_builtin and ancestor.cls.full_name == cls.full_name:
            raise StructuralError("EI010", "containment cycle: " + _cycle_text(chain[position:], comp, cls),
                                  comp.span, (Note("a class cannot contain a component of its own class, "
                                                   "directly or through other components"),))
    depth = limits.current().instance_depth
    if len(chain) > depth:
        raise StructuralError("EI011", f"components are nested more than {depth} levels deep "
                              f"(`{_path(node, comp)}`)", comp.span,
                              (Note("MPH_MAX_INSTANCE_DEPTH raises the limit"),))


def _ancestors(nodes: dict, node) -> list:
    """`node` and its enclosing instances, outermost first (array elements' parents are components)."""
    chain = []
    current = node
    while current is not None:
        chain.append(current)
        current = nodes.get(current.parent) if current.parent is not None else None
    chain.reverse()
    return chain


def _cycle_text(chain: list, comp: ast.Component, cls) -> str:
    """`A` contains `b` of class `B`, which contains `a` of class `A`."""
    steps = [f"`{_last_name(inner.path)}` of class `{inner.cls.full_name}`" for inner in chain[1:]]
    steps.append(f"`{comp.name}` of class `{cls.full_name}`")
    text = f"`{chain[0].cls.full_name}` contains {steps[0]}"
    for step in steps[1:]:
        text += f", which contains {step}"
    return text


def _last_name(path: str) -> str:
    return path.rsplit(".", 1)[-1]


def _path(node, comp: ast.Component) -> str:
    return f"{node.path}.{comp.name}" if node.path else comp.name


class SizeBudget:
    """Scalar instances of one model against the element limit (each array checked on its own too)."""

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.spent = 0
        self.exhausted = False
        self.largest = (0, "")
        """(elements, name) of the largest declaration so far, for the message."""

    def spend(self, dims: tuple[int, ...], comp: ast.Component) -> None:
        """Count the instances of declaration `comp` with sizes `dims` (`()` for one); EI012 past the limit."""
        from .instantiate import AlreadyReported, StructuralError

        count = prod(dims) if dims else 1
        if count > self.limit:
            raise StructuralError("EI012", f"`{comp.name}` would have {element_count_text(count)} elements; "
                                  f"the limit is {element_count_text(self.limit)}", comp.span,
                                  (Note("MPH_MAX_ELEMENTS or --max-elements raises the limit"),))
        if self.exhausted:
            raise AlreadyReported(comp.name)
        self.spent += count
        self.largest = max(self.largest, (count, comp.name))
        if self.spent > self.limit:
            self.exhausted = True
            biggest = f" (`{self.largest[1]}` alone has {element_count_text(self.largest[0])})" \
                if self.largest[0] > 1 and self.largest[1] != comp.name else ""
            raise StructuralError("EI012", f"the model has more than {element_count_text(self.limit)} "
                                  f"components and variables{biggest}; `{comp.name}` passes the limit", comp.span,
                                  (Note("MPH_MAX_ELEMENTS or --max-elements raises the limit"),))
