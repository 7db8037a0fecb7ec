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
    lines += _blocks(structured)
    lines += _initialization(structured.init, layout)
    return "\n".join(lines) + "\n"


def _names(symbols) -> str:
    return ", ".join(getattr(s, "name", str(s)) for s in symbols) or "none"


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
