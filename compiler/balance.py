"""Balance: equations against unknowns, and where a model that does not add up breaks the local rule.

Counting (Modelica §4.7): unknowns are the continuous and discrete variables
that are not top-level inputs; equations are the flat equations plus, for
each `when` clause, the variables its first branch assigns.

The local balance rule says every component provides exactly as many
equations as it has unknowns, less those its surroundings provide: its own
`input`s and the flow variables of its connectors (their equations come from
the connection sets one level up). So for a component `c` with direct
sub-components `s`:

    needed(c) = unknowns declared in c - inputs(c) - flows(c) + sum over s of (inputs(s) + flows(s))

and it contributes the equations whose origin is `c` (its equations,
bindings, the connection equations it writes, the zero flows of its
sub-components' unconnected connectors). The model itself has no inputs or
flows to subtract. When the totals differ, every component whose `needed`
differs from what it contributes is an EF010 error; the free or
over-constrained variables are named in notes, from the Dulmage-Mendelsohn
decomposition of the structure stage (`structure.diagnose.balance_notes`).
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass

from ..lang.diagnostics import CompileError, Diagnostic, Note
from .flat import FlatModel
from .instantiate import Instance, InstanceTree


@dataclass(frozen=True)
class LocalBalance:
    """What one component needs and contributes."""

    component: str
    """Instance path (`""` for the model itself)."""
    class_name: str
    needed: int
    contributed: int


def count_equations(flat: FlatModel) -> int:
    """Flat equations plus the variables assigned by each `when` clause's first branch."""
    return len(flat.equations) + sum(_when_count(w) for w in flat.whens)


def _when_count(when) -> int:
    if not when.branches:
        return 0
    return len({a.target for a in when.branches[0][1] if a.kind == "assign"})


def local_balances(flat: FlatModel, tree: InstanceTree) -> list[LocalBalance]:
    """Needed and contributed equations of every component, in declaration order."""
    unknown_names = {v.name for v in flat.unknowns()}
    declared, provided = Counter(), Counter()
    for variable in flat.variables.values():
        if variable.name not in unknown_names:
            continue
        declared[variable.component] += 1
        if variable.component and (variable.flow or variable.causality == "input"):
            provided[variable.component] += 1
    contributed = Counter(eq.origin.component for eq in flat.equations)
    for when in flat.whens:
        contributed[when.component] += _when_count(when)
    components = _components(tree)
    needed = {path: declared[path] - provided[path] for path in components}
    for path, parent in components.items():
        if parent is not None:
            needed[parent] += provided[path]
    return [LocalBalance(path, tree.nodes[path].cls.full_name, needed[path], contributed[path])
            for path in components]


def _components(tree: InstanceTree) -> dict[str, str | None]:
    """Component path -> path of the enclosing component (None for the model), declaration order."""
    out: dict[str, str | None] = {"": None}
    stack: list[tuple[Instance, str]] = [(child, "") for child in reversed(list(tree.root.children.values()))]
    while stack:
        node, parent = stack.pop()
        if node.is_array:
            stack += [(e, parent) for e in reversed(list(node.elements.values()))]
            continue
        if node.cls.is_builtin or node.in_connector:
            continue
        out[node.path] = parent
        stack += [(child, node.path) for child in reversed(list(node.children.values()))
                  if child.parent == node.path]  # an `outer` component is counted where its inner is
    return out


def check_balance(flat: FlatModel, tree: InstanceTree) -> None:
    """Raise EF009 (and EF010 per offending component) when equations and unknowns differ."""
    unknowns, equations = len(flat.unknowns()), count_equations(flat)
    if unknowns == equations:
        return
    word = "few" if equations < unknowns else "many"
    from .structure.diagnose import balance_notes

    diagnostics = [Diagnostic(
        "EF009", f"the model `{flat.name}` has {equations} equations for {unknowns} unknowns "
                 f"(too {word} equations)", flat.span,
        (*balance_notes(flat), Note("top-level inputs are known and do not count as unknowns")))]
    for local in local_balances(flat, tree):
        if local.needed == local.contributed:
            continue
        node = tree.nodes[local.component]
        who = f"component `{local.component}` ({local.class_name})" if local.component else \
            f"the model `{local.class_name}` itself"
        diagnostics.append(Diagnostic(
            "EF010", f"{who} declares {local.needed} unknowns but contributes {local.contributed} equations",
            node.span if local.component else flat.span,
            (Note("its own inputs and connector flows are not counted: the enclosing model provides them"),)))
    raise CompileError(diagnostics)
