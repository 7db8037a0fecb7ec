"""Singular models explained in the user's terms: which equations, which variables, which connector.

Two checks, both only reporting:
- `singular_error`: the Dulmage-Mendelsohn decomposition (Pothen & Fan 1990)
  of the flat equations before alias elimination, so that every equation the
  user wrote (or a connection made) is named with its source line. A part
  that involves the zero flow of an unconnected connector is reported as
  that connector left open.
- `check_references`: connector potentials (the non-flow variables of a
  connector with a flow) that only appear as differences, e.g. the pin
  voltages of a circuit without a ground. The equations are then invariant
  under adding one constant to all of them, so the Jacobian is singular at
  every point although the graph has a perfect matching.
"""

from __future__ import annotations

import re

import symengine as se

from ...lang.diagnostics import CompileError, Diagnostic, Note
from ...lang.source import Span, lookup
from .. import symbolic
from ..flat import FlatModel, OriginKind, Variability
from . import dm, graph

MAX_LISTED = 12


def _continuous_unknowns(flat: FlatModel) -> list[str]:
    return [v.name for v in flat.variables.values() if v.variability == Variability.CONTINUOUS
            and not (v.top_level and v.causality == "input")]


def singular_error(flat: FlatModel) -> CompileError:
    """The error for a structurally singular model (`flat`: discrete definitions already removed).

    Math: each derivative is merged into its variable (Pryce's structural
    criterion: a regular DAE has a perfect matching there); the coarse DM
    decomposition then gives the over-determined equations and the
    under-determined variables, independent of the matching chosen.
    """
    names = _continuous_unknowns(flat)
    index = {name: i for i, name in enumerate(names)}
    eq_vars = [tuple(sorted({index[n] for n in _base_names(eq.residual) if n in index})) for eq in flat.equations]
    parts = dm.dulmage_mendelsohn(graph.BipartiteGraph.from_incidence(len(names), eq_vars))
    over = [flat.equations[e] for e in parts.over_eqs]
    under_eqs = [flat.equations[e] for e in parts.under_eqs]
    under = [flat.variables[names[v]] for v in parts.under_vars]
    open_connectors = _open_connectors(over + under_eqs, under, flat)
    diagnostics = []
    if open_connectors:
        diagnostics.append(_open_connector_diagnostic(open_connectors, over, under, flat))
    else:
        if over:
            diagnostics.append(_over_diagnostic(over, [flat.variables[names[v]] for v in parts.over_vars], flat))
        if under:
            diagnostics.append(_under_diagnostic(under, under_eqs, flat))
    return CompileError(diagnostics)


def balance_notes(flat: FlatModel) -> list[Note]:
    """Notes for a model with more or fewer equations than unknowns (EF009), from the
    Dulmage-Mendelsohn parts of its flat equations over all its unknowns (continuous and
    discrete; a `when` clause counts one equation per variable its first branch assigns): the
    variables no equation determines, and the equations in excess, each with its location."""
    names = [v.name for v in flat.unknowns()]
    index = {name: i for i, name in enumerate(names)}
    rows = [tuple({index[n] for n in _base_names(eq.residual) if n in index}) for eq in flat.equations]
    assigned = [a.target for w in flat.whens if w.branches for a in w.branches[0][1] if a.kind == "assign"]
    rows += [(index[t],) for t in dict.fromkeys(assigned) if t in index]
    parts = dm.dulmage_mendelsohn(graph.BipartiteGraph.from_incidence(len(names), rows))
    under = [flat.variables[names[v]] for v in parts.under_vars]
    over = [flat.equations[e] for e in parts.over_eqs if e < len(flat.equations)]
    notes = []
    if under:
        shown = ", ".join(_variable_phrase(v) for v in under[:20])
        counted = f" ({len(parts.under_eqs)} equations for {len(under)} variables)" if parts.under_eqs else ""
        notes.append(Note(f"no equation determines {shown}{counted}"))
        home = flat.span.file if flat.span else None  # the library's declarations would only repeat the names
        notes += [Note(f"`{v.name}` is declared here", v.span) for v in under[:MAX_LISTED]
                  if v.span is not None and v.span.file == home]
    if over:
        decided = ", ".join(f"`{names[v]}`" for v in parts.over_vars[:20]) or "no unknowns at all"
        notes.append(Note(f"these {len(parts.over_eqs)} equations determine only {len(parts.over_vars)} "
                          f"variables ({decided}): one of them is in excess"))
        notes += [_equation_note(eq) for eq in over[:MAX_LISTED]]
    return notes


def _base_names(residual) -> set[str]:
    """Names of the variables in `residual`, derivatives counted as their variable."""
    found = set()
    for symbol in residual.free_symbols:
        if symbolic.is_der(symbol):
            found.add(symbolic.underlying(symbol)[0])
        elif not symbolic.is_pre(symbol):
            found.add(symbol.name)
    return found


def _equation_note(eq) -> Note:
    return Note(f"{eq.equation_text()}   [{eq.origin.describe()}]", eq.span)


def _variable_phrase(variable) -> str:
    owner = f" of {variable.component}" if variable.component else ""
    return f"`{variable.name}`{owner}"


def user_first(spans, flat: FlatModel) -> Span | None:
    """The first span in the user's model file, else the first at all."""
    spans = [s for s in spans if s is not None]
    home = flat.span.file if flat.span else None
    mine = sorted((s for s in spans if s.file == home), key=lambda s: (s.line, s.col))
    return mine[0] if mine else (spans[0] if spans else flat.span)


def _over_diagnostic(over, over_vars, flat) -> Diagnostic:
    variables = ", ".join(f"`{v.name}`" for v in over_vars[:20]) or "no unknowns at all"
    message = (f"over-determined: these {len(over)} equations determine only {len(over_vars)} "
               f"variables ({variables})")
    span = user_first([eq.span for eq in over], flat)
    notes = [_equation_note(eq) for eq in over[:MAX_LISTED] if eq.span != span or eq is not over[0]]
    notes.append(Note("remove one of them or add the unknown it should determine"))
    return Diagnostic("ES001", message, span, tuple(notes))


def _under_diagnostic(under, under_eqs, flat) -> Diagnostic:
    listed = ", ".join(_variable_phrase(v) for v in under[:20])
    counts = f" ({len(under_eqs)} equations for {len(under)} variables)" if under_eqs else ""
    message = f"under-determined: no equation is left to determine {listed}{counts}"
    span = user_first([v.span for v in under], flat)
    notes = [Note(f"`{v.name}` is declared here", v.span) for v in under[:MAX_LISTED] if v.span != span]
    notes += [_equation_note(eq) for eq in under_eqs[:MAX_LISTED]]
    return Diagnostic("ES006", message, span, tuple(notes))


def _open_connectors(equations, under, flat) -> list[str]:
    """Connectors whose zero flow (unconnected) takes part in the singular parts, sorted."""
    def unconnected(eqs) -> set[str]:
        return {eq.origin.detail.removesuffix(" is not connected") for eq in eqs
                if eq.origin.kind == OriginKind.UNCONNECTED_FLOW}

    found = unconnected(equations)
    found |= {c for c in unconnected(flat.equations) for v in under if v.name.startswith(c + ".")}
    return sorted(found)


def _open_connector_diagnostic(connectors, over, under, flat) -> Diagnostic:
    owners = [c.rsplit(".", 1)[0] if "." in c else c for c in connectors]
    listed = ", ".join(f"`{c}`" for c in connectors)
    message = (f"the connector {listed} is not connected: its flow is set to 0, which leaves the model "
               f"singular ({len(over)} equations over-determined, {len(under)} variables undetermined)")
    notes = [_equation_note(eq) for eq in over[:MAX_LISTED]]
    notes += [Note(f"undetermined: {_variable_phrase(v)}", v.span) for v in under[:MAX_LISTED]]
    notes.append(Note(f"connect {listed} (or remove component `{owners[0]}`)"))
    span = _declaration_span(owners[0], flat) or user_first([eq.span for eq in over], flat)
    return Diagnostic("ES005", message, span, tuple(notes))


def _declaration_span(component: str, flat: FlatModel) -> Span | None:
    """The line of the user's model that declares top-level component `component` (a text search)."""
    if flat.span is None or lookup(flat.span.file) is None:
        return None
    top = component.split(".", 1)[0].split("[", 1)[0]
    source = lookup(flat.span.file)
    pattern = re.compile(rf"^\s*[\w.]+(\s*\[[^\]]*\])?\s+{re.escape(top)}\b")
    for number in range(flat.span.line, flat.span.end_line + 1):
        text = source.line(number)
        if pattern.match(text):
            return Span(flat.span.file, number, text.index(top) + 1, number, text.index(top) + 1 + len(top))
    return None


# ---------------------------------------------------------------- potentials without a reference

def connector_potentials(flat: FlatModel, removed) -> dict[str, str]:
    """Potential variable -> its connector, for connectors that have a flow (not removed as aliases)."""
    with_flow = {v.name.rsplit(".", 1)[0] for v in flat.variables.values() if v.flow and "." in v.name}
    potentials = {}
    for v in flat.variables.values():
        if v.flow or v.variability != Variability.CONTINUOUS or "." not in v.name or v.name in removed:
            continue
        connector = v.name.rsplit(".", 1)[0]
        if connector in with_flow:
            potentials[v.name] = connector
    return potentials


def check_references(flat: FlatModel, aliases) -> None:
    """Raise ES004 when some connected potentials only appear as differences (see module docstring).

    An equation whose partial derivatives with respect to the potentials it
    contains sum to zero is unchanged by a common shift of them: it joins
    those potentials into one group. Any other equation anchors the groups
    it touches. A group with no anchor (and no potential differentiated) is
    determined only up to a constant.
    """
    potentials = connector_potentials(flat, aliases.aliases)
    if not potentials:
        return
    symbols = {symbolic.var(name): name for name in potentials}
    groups = _Groups()
    anchored: set[str] = set()
    for eq in aliases.equations:
        _classify_equation(eq.residual, symbols, groups, anchored)
    floating = _floating_groups(groups, anchored)
    if floating:
        raise CompileError([_reference_diagnostic(group, flat, aliases) for group in floating[:3]])


class _Groups:
    """Union-find over potential names."""

    def __init__(self) -> None:
        self.parent: dict[str, str] = {}

    def find(self, x: str) -> str:
        root = x
        while self.parent.get(root, root) != root:
            root = self.parent[root]
        while x != root:
            self.parent[x], x = root, self.parent.get(x, x)
        self.parent.setdefault(root, root)
        return root

    def union(self, names) -> None:
        roots = sorted({self.find(n) for n in names})
        for other in roots[1:]:
            self.parent[other] = roots[0]


def _classify_equation(residual, symbols, groups, anchored) -> None:
    """Join the potentials of `residual` (also through their derivatives) into one group, and
    anchor it unless the residual is invariant under p -> p + c(t) for all of them: the partial
    derivatives by the potentials sum to zero (a constant shift) and so do those by their
    derivative symbols (a shift that moves in time). `C*der(port.p) = port.q` anchors: the
    pressure is a state, its level comes from the initial values (a start value, `fixed`, or an
    initial equation), while `C*der(p.v - n.v) = i` does not."""
    present, derivatives = [], []
    for symbol in residual.free_symbols:
        if symbol in symbols:
            present.append(symbol)
        elif symbolic.is_der(symbol) and symbolic.var(symbolic.underlying(symbol)[0]) in symbols:
            derivatives.append(symbol)
    members = [symbols[s] for s in present] + [symbols[symbolic.var(symbolic.underlying(d)[0])] for d in derivatives]
    if not members:
        return
    groups.union(members)
    partials = symbolic.partials(residual, present + derivatives)
    level, rate = se.Add(*partials[:len(present)]), se.Add(*partials[len(present):])
    if se.expand(level) != 0 or se.expand(rate) != 0:
        anchored.add(members[0])


def _floating_groups(groups, anchored) -> list[list[str]]:
    anchored_roots = {groups.find(n) for n in anchored}
    members: dict[str, list[str]] = {}
    for name in list(groups.parent):
        root = groups.find(name)
        if root not in anchored_roots:
            members.setdefault(root, []).append(name)
    return sorted((sorted(group) for group in members.values()), key=lambda g: g[0])


def _reference_diagnostic(group: list[str], flat: FlatModel, aliases) -> Diagnostic:
    members = set(group) | {n for n, a in aliases.aliases.items() if a.target in group}
    components = sorted({flat.variables[n].component or n.rsplit(".", 2)[0] for n in members})
    components = sorted({c.rsplit(".", 1)[0] if _is_connector(c, flat) else c for c in components})
    connections = [eq for eq in flat.equations if eq.origin.kind == OriginKind.CONNECTION
                   and {s.name for s in eq.residual.free_symbols} & members]
    span = user_first([eq.span for eq in connections], flat)
    listed = ", ".join(components[:20])
    shown = ", ".join(f"`{n}`" for n in group[:12])
    if all(n.endswith(".v") for n in group):
        message = (f"the circuit of {listed} has no ground: potentials are undetermined "
                   f"(only voltages across components are decided)")
        hint = "connect one of its pins to an `Electrical.Ground`"
    else:
        message = (f"the connected components {listed} have no reference: their potentials are determined "
                   f"only up to a common constant")
        hint = "connect one of their connectors to a fixed reference"
    notes = (Note(f"potentials that only appear as differences: {shown}"), Note(hint))
    return Diagnostic("ES004", message, span, notes)


def _is_connector(name: str, flat: FlatModel) -> bool:
    prefix = name + "."
    return any(v.flow and v.name.startswith(prefix) for v in flat.variables.values())
