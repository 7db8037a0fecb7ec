"""Small rewrites and queries of AST expressions: iterator substitution and implicit ranges.

An iterator of a comprehension or a reduction (`{x[i]^2 for i in 1:n}`) is
bound by substituting each of its values into the expression as a literal,
so every resolver downstream (subscripts, sizes, constants) sees a number
and needs no notion of iterators. `index_uses` finds where an iterator
stands alone as a subscript, the uses an implicit range (`for i loop`) is
deduced from (MLS 10.3.4.2 and 11.2.2.2).
"""

from __future__ import annotations

from dataclasses import dataclass, fields, replace

from ..lang import ast


@dataclass(frozen=True)
class Bound(ast.Node):
    """An iterator value that is not a number (an element of `x` in `{2*v for v in x}`): the
    converted value itself, which `symbolic.to_symbolic` returns as it is. Never parsed or printed."""

    value: object


def literal(value, span=None) -> ast.Expr:
    """An AST literal for a number or a Boolean; any other value (a symbol) as `Bound`."""
    if isinstance(value, bool):
        return ast.Boolean(value, span=span)
    try:
        number = float(value)
    except (TypeError, RuntimeError, ValueError):
        return Bound(value, span=span)
    if number.is_integer() and _is_integral(value):
        return ast.Number(int(number), True, span=span)
    return ast.Number(number, False, span=span)


def _is_integral(value) -> bool:
    """Integers stay Integer literals (`for i in 1:3` iterates Integers); 1.0 stays Real."""
    if isinstance(value, int):
        return True
    return bool(getattr(value, "is_Integer", False))


def is_name(node, name: str) -> bool:
    """Whether `node` is the plain reference `name` (no dots, no subscripts, not global)."""
    return isinstance(node, ast.ComponentRef) and not node.is_global and len(node.parts) == 1 \
        and node.parts[0].name == name and not node.parts[0].subscripts


def substitute(node, name: str, value: ast.Expr):
    """`node` with every plain reference `name` replaced by `value` (inner iterators of the
    same name shadow it)."""
    if is_name(node, name):
        return value
    if isinstance(node, ast.Comprehension):
        indices, shadowed = [], False
        for index in node.indices:  # each range sees the outer binding, as in the unrolled loops
            rng = substitute(index.range, name, value) if index.range is not None else None
            indices.append(replace(index, range=rng))
            shadowed = shadowed or index.name == name
        body = node.value if shadowed else substitute(node.value, name, value)
        return replace(node, value=body, indices=tuple(indices))
    return map_children(node, lambda child: substitute(child, name, value))


def map_children(node, fn):
    """`node` rebuilt with `fn` applied to every child node (tuples walked, other fields kept)."""
    if not isinstance(node, ast.Node):
        return node
    changes = {}
    for f in fields(node):
        if f.name == "span":
            continue
        old = getattr(node, f.name)
        new = _map_value(old, fn)
        if new is not old:
            changes[f.name] = new
    return replace(node, **changes) if changes else node


def _map_value(value, fn):
    if isinstance(value, ast.Node):
        return fn(value)
    if isinstance(value, tuple):
        mapped = tuple(_map_value(v, fn) for v in value)
        return value if all(a is b for a, b in zip(mapped, value)) else mapped
    return value


def index_uses(node, name: str) -> list[tuple[ast.ComponentRef, int]]:
    """(array reference, 0-based dimension) of every subscript that is exactly `name`:
    `x[i]` gives (`x`, 0), `a.b[1, i]` gives (`a.b`, 1), `m[i].s` gives (`m`, 0)."""
    found: list[tuple[ast.ComponentRef, int]] = []
    for item in _flatten(node):  # a node or a tuple of them (a loop body)
        _collect_uses(item, name, found)
    return found


def _collect_uses(node, name: str, found: list) -> None:
    if isinstance(node, ast.ComponentRef):
        for k, part in enumerate(node.parts):
            for position, sub in enumerate(part.subscripts):
                if is_name(sub, name):
                    prefix = node.parts[:k] + (replace(part, subscripts=()),)
                    found.append((ast.ComponentRef(prefix, node.is_global, span=node.span), position))
    if isinstance(node, ast.Comprehension) and any(i.name == name for i in node.indices):
        return  # shadowed inside
    for child in _children(node):
        _collect_uses(child, name, found)


def _children(node):
    if isinstance(node, ast.Node):
        for f in fields(node):
            if f.name != "span":
                yield from _flatten(getattr(node, f.name))


def _flatten(value):
    if isinstance(value, ast.Node):
        yield value
    elif isinstance(value, tuple):
        for item in value:
            yield from _flatten(item)
