"""`StructuredDAE.pretty()`: the structure stage's decisions as text, one renderer for the
golden files, `mph check --format structure` and reviewers' diffs.

Every list is in the stage's own deterministic order (declaration order, BLT order), so a
change of choice (another state, another dummy, a block split or torn differently) shows as a
changed line.
"""

from __future__ import annotations

from ..symbolic import to_modelica
from .init import describe_condition


def render(structured) -> str:
    """The text of `StructuredDAE.pretty`."""
    layout = structured.layout
    lines = [f"model {structured.flat.name}",
             f"index: {structured.index}",
             f"states ({len(layout.states)}): {_names(layout.states)}",
             f"algebraic unknowns: {len(layout.algebraics)}",
             f"dummy derivatives ({len(layout.dummy_derivatives)}): {_names(layout.dummy_derivatives)}"]
    lines += [f"differentiated: {d.times}x {d.equation.equation_text()}" for d in structured.differentiated]
    lines += _groups(structured)
    lines += _state_sets(structured)
    lines += _blocks(structured)
    lines += _closed_form(structured)
    lines += _initialization(structured.init, layout)
    return "\n".join(lines) + "\n"


def _names(symbols) -> str:
    return ", ".join(_name(s) for s in symbols) or "none"


def _groups(structured) -> list[str]:
    """Each state-selection group: its equations, candidates and the initial choice of dummies."""
    context = structured.selection_context
    groups = structured.state_groups
    lines = [f"state selection groups ({len(groups)}):" if groups else "state selection groups: none"]
    if context is None:
        return lines
    symbols = context.space.symbols
    for number, group in enumerate(groups, 1):
        how = "numerically" if group.numeric else "structurally"
        lines.append(f"  group {number}: block {group.block + 1}, level {group.level}, "
                     f"{len(group.chosen)} of {len(group.candidates)} chosen {how}")
        lines += [f"    equation: {_equation(structured, e)}" for e in group.eqs]
        lines.append(f"    candidates: {_names(symbols[v] for v in group.candidates)}")
        lines.append(f"    dummies: {_names(symbols[v] for v in group.chosen)}")
    return lines


def _state_sets(structured) -> list[str]:
    """Each state set the runtime chooses in: its pairs (w, der(w)) with their rank (the class of
    der(w), 0 = made a dummy first), the level-1 candidates, and the choice at the start values."""
    sets = structured.layout.state_sets
    lines = [f"state sets ({len(sets)}):" if sets else "state sets: none"]
    for number, spec in enumerate(sets, 1):
        levels = ", ".join(str(len(rows)) for rows in spec.levels)
        lines.append(f"  set {number}: {len(spec.pairs)} pairs, dummies per level {levels}, "
                     f"{spec.n_links} states")
        lines.append("    pairs (rank): " + ", ".join(f"{_name(w)}/{_name(d)} ({r})"
                                                      for (w, d), r in zip(spec.pairs, spec.rank)))
        lines.append(f"    candidates: {_names(spec.pairs[q][1] for q in spec.candidates)}")
        lines.append(f"    start dummies: {_names(spec.pairs[q][1] for q in spec.dummies)}")
        lines.append(f"    start states: {_names(w for q, (w, _) in enumerate(spec.pairs) if q not in spec.dummies)}")
    return lines


def _closed_form(structured) -> list[str]:
    """The algebraic unknowns the solver's system computes in closed form (`explicit.solver_system`)."""
    from .explicit import solver_system

    solved = solver_system(structured).explicit
    return [f"closed form ({len(solved)}): {_names(s.symbol for s in solved)}"]


def _name(symbol) -> str:
    return getattr(symbol, "name", str(symbol))


def _equation(structured, row: int) -> str:
    """Equation `row` of the index-1 system in a canonical form: `lhs = rhs` as written, or
    `0 = residual` once aliases were substituted; a differentiated one as its original and
    the number of times (the texts kept for messages follow symengine's own term order)."""
    context = structured.selection_context
    original, times = context.reduction.eq_origin(row) if context is not None else (row, 0)
    equation = structured.equations[original]
    text = equation.equation_text() if equation.lhs is not None else f"0 = {to_modelica(equation.residual)}"
    return f"{text}   (differentiated {times}x)" if times else text


def _blocks(structured) -> list[str]:
    """One line per BLT block: number, kind, size, the unknowns it solves for; tearing below."""
    solved = structured.layout.solved_symbols()
    kinds = structured.block_kinds or ("?",) * len(structured.blocks)
    torn = {tuple(sorted(t.residual_eqs + tuple(e for e, _ in t.causal))): t for t in structured.torn}
    counts: dict[str, int] = {}
    for kind in kinds:
        counts[kind] = counts.get(kind, 0) + 1
    summary = ", ".join(f"{n} {kind}" for kind, n in sorted(counts.items()))
    lines = [f"blocks ({len(structured.blocks)}{': ' + summary if summary else ''}):"]
    for number, (block, kind) in enumerate(zip(structured.blocks, kinds), 1):
        lines.append(f"  {number:>3} {kind} {len(block.eqs)}: {_names(solved[v] for v in block.vars)}")
        tearing = torn.get(tuple(sorted(block.eqs)))
        if tearing is not None:
            lines.append(f"      tearing variables: {_names(solved[v] for v in tearing.tearing_vars)}; "
                         f"{len(tearing.residual_eqs)} residuals, {len(tearing.causal)} solved in order")
    return lines


def _initialization(init, layout) -> list[str]:
    lines = [f"initialization: fixed {_names(layout.y[i] for i in init.fixed)}"]
    if init.chosen:
        lines.append(f"  fixed to their start values (under-determined otherwise): {', '.join(init.chosen)}")
    if init.zero_start:
        lines.append(f"  no start value, starting at 0: {', '.join(init.zero_start)}")
    lines += [f"  initial condition: {describe_condition(eq)}" for eq in init.equations]
    lines += [f"  redundant, left out: {text}" for text in init.redundant]
    return lines
