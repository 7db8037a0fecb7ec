"""`analyze(flat) -> StructuredDAE`: the structure stage end to end.

Steps, each a separate module:
1. `alias.eliminate_aliases` removes `a = +-b` and `a = known`.
2. The bipartite equation-variable graph is built over the remaining
   unknowns and their derivative symbols (`graph.BipartiteGraph`); a model
   without a perfect matching once derivatives are merged into their
   variables, or with potentials that only appear as differences (a circuit
   without ground), is reported by `diagnose` in the user's terms.
3. `pantelides.pantelides` decides which equations to differentiate;
   `reassemble.differentiate` applies that to the symbolic residuals.
4. `dummy.select_dummy_derivatives` chooses states and dummy derivatives
   (Mattsson & Soederlind 1993) by numeric rank at the start values.
5. `reassemble.layout` orders y = (states, algebraics) and maps the
   derivative symbols of states to y'.
6. `blt.sort_blt` and `tearing.tear` on the index-1 system, for the report
   and initialization.
7. `init.initial_problem` applies SPEC §1.7.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ...lang.diagnostics import Note, error
from ..flat import FlatModel
from . import blt, diagnose, dm, dummy, graph, init, pantelides, reassemble, statesets, tearing
from .alias import eliminate_aliases
from .discrete import eliminate_discrete_definitions
from .reassemble import partial_derivative
from .structured import StructuredDAE

STATE_PRIORITY = {"never": -2, "avoid": -1, "default": 0, "prefer": 1, "always": 2}
"""stateSelect as the integer priority the dummy-derivative selection uses."""


def analyze(flat: FlatModel) -> StructuredDAE:
    """Reduce `flat` to an index-1 DAE with states, dummy derivatives and BLT blocks."""
    continuous, definitions = eliminate_discrete_definitions(flat)
    aliases = eliminate_aliases(continuous)
    aliases = replace(aliases, aliases={**definitions, **aliases.aliases})
    space = reassemble.VariableSpace.build(flat, aliases)
    equations = list(aliases.equations)
    bigraph = space.graph([eq.residual for eq in equations])
    _check_regular(bigraph, space, continuous)
    diagnose.check_references(continuous, aliases)
    try:
        reduction = pantelides.pantelides(bigraph, list(space.var_to_diff))
    except pantelides.StructurallySingularError as exc:
        raise _singular_error(exc, space, equations) from None
    equations = reassemble.differentiate(equations, reduction, space)
    values = reassemble.start_point(flat, aliases, space)
    priority = [STATE_PRIORITY.get(space.state_select(v), 0) for v in range(len(space.symbols))]
    context = SelectionContext(flat, aliases, space, reduction, tuple(equations), priority)
    return _with_selection(context, values)


@dataclass(frozen=True)
class SelectionContext:
    """Everything fixed by index reduction; only the dummy-derivative choice depends on the point."""

    flat: FlatModel
    aliases: object
    space: object
    reduction: object
    equations: tuple
    priority: list


def _with_selection(context: SelectionContext, values: dict, unless: tuple | None = None) -> StructuredDAE | None:
    """The index-1 system with dummies chosen by the Jacobian at `values` (symbol -> float);
    None when the dummies chosen are `unless` (the sorting and initial problem are not redone)."""
    flat, aliases, space, reduction, equations = (context.flat, context.aliases, context.space,
                                                  context.reduction, list(context.equations))
    selection = dummy.select_dummy_derivatives(
        reduction, jacobian=reassemble.numeric_jacobian(equations, space, values), priority=context.priority)
    sets = statesets.state_sets(equations, selection.groups, space, dummy._Orders(reduction, context.priority),
                                _parameters(flat))
    layout = reassemble.layout(space, reduction, selection, sets)
    if layout.dummy_derivatives == unless:
        return None
    blocks, torn = _sort_and_tear(equations, layout, space)
    initial = init.initial_problem(flat, aliases, layout, space)
    return StructuredDAE(
        flat=flat, aliases=aliases.aliases, variables=aliases.variables,
        equations=tuple(equations), layout=layout, index=_index(reduction, aliases),
        differentiated=tuple(reassemble.differentiation_report(reduction, equations, aliases)),
        blocks=tuple(blocks), torn=tuple(torn), init=initial,
        state_groups=tuple(selection.groups), selection_context=context,
    )


def _parameters(flat: FlatModel) -> frozenset:
    """Symbols of the parameters and constants (no time derivative, not even at events)."""
    from .. import symbolic

    return frozenset(symbolic.var(v.name) for v in flat.parameters())


def _index(reduction, aliases) -> int:
    """Pantelides' index, or higher when alias elimination differentiated equations implicitly."""
    implicit = max((times for _, times in aliases.differentiated), default=0)
    return max(reduction.index, 1 + implicit) if implicit else reduction.index


def _check_square(bigraph, space, equations) -> None:
    """The regularity check for callers without the flat model (benchmarks/measure.py): the
    Dulmage-Mendelsohn parts of the alias-reduced `equations`, named by their source lines."""
    from .matching import maximum_matching

    base = space.base_graph(bigraph)
    if base.n_eqs == space.n_base and maximum_matching(base).size == space.n_base:
        return
    parts = dm.dulmage_mendelsohn(base)
    notes = [Note(f"over-determined: {equations[e].equation_text()} [{equations[e].origin.describe()}]",
                  equations[e].span) for e in parts.over_eqs[:12]]
    free = [space.base_name(v) for v in parts.under_vars]
    if free:
        notes.append(Note("under-determined variables (no equation decides them): " + ", ".join(free[:20])))
    raise error("ES001", f"the model is structurally singular: {base.n_eqs} equations for {space.n_base} "
                         "unknowns", None, *notes)


def _check_regular(bigraph, space, continuous) -> None:
    """Each equation must match one unknown, each derivative chain counted once (Pryce's criterion)."""
    from .matching import maximum_matching

    base = space.base_graph(bigraph)
    if base.n_eqs == space.n_base and maximum_matching(base).size == space.n_base:
        return
    raise diagnose.singular_error(continuous)


def _singular_error(exc, space, equations):
    notes = [Note(f"{equations[e].text or equations[e].residual} [{equations[e].origin.describe()}]",
                  equations[e].span) for e in list(exc.over_eqs + exc.under_eqs)[:12] if e < len(equations)]
    names = ", ".join(sorted({space.base_name(v) for v in exc.over_vars + exc.under_vars
                              if v < len(space.base_of)})[:20])
    if names:
        notes.append(Note(f"variables involved: {names}"))
    return error("ES002", "index reduction failed: the equations below cannot be solved for their "
                          "variables however often they are differentiated (structurally singular)",
                 None, *notes)


def system_matching(equations, layout):
    """The bipartite graph of the index-1 system solved for (algebraics, state derivatives),
    with solvable edges marked, and its maximum matching (ES003 if it is not perfect)."""
    solve_for = layout.solved_symbols()
    index = {symbol: i for i, symbol in enumerate(solve_for)}
    eq_vars, solvable = [], set()
    for e, eq in enumerate(equations):
        incident = sorted(index[s] for s in eq.residual.free_symbols if s in index)
        eq_vars.append(tuple(incident))
        for v in incident:
            if reassemble.is_solvable(eq.residual, solve_for[v], index):
                solvable.add((e, v))
    system_graph = graph.BipartiteGraph.from_incidence(len(solve_for), eq_vars, solvable)
    return system_graph, _matching(system_graph, equations, solve_for)


def _sort_and_tear(equations, layout, space):
    """BLT of the index-1 system solved for (algebraics, state derivatives); tear nonlinear loops."""
    solve_for = layout.solved_symbols()
    system_graph, matching_ = system_matching(equations, layout)
    blocks = blt.sort_blt(system_graph, matching_)
    torn = [tearing.tear(system_graph, block) for block in blocks
            if len(block.eqs) > 1 and not _linear_block(block, equations, solve_for)]
    return blocks, torn


def _matching(system_graph, equations, solve_for):
    from .matching import maximum_matching

    result = maximum_matching(system_graph)
    unmatched = [e for e in range(system_graph.n_eqs) if result.eq_to_var[e] < 0]
    if unmatched:
        notes = [Note(f"{equations[e].text or equations[e].residual} [{equations[e].origin.describe()}]",
                      equations[e].span) for e in unmatched[:12]]
        raise error("ES003", "after index reduction the system is still singular: these equations "
                             "have no variable left to determine", None, *notes)
    return result


def _linear_block(block, equations, solve_for) -> bool:
    """Whether every equation of the block is linear in the block's unknowns."""
    symbols = {solve_for[v] for v in block.vars}
    for e in block.eqs:
        residual = equations[e].residual
        for s in residual.free_symbols & symbols:  # an absent unknown has derivative 0
            if partial_derivative(residual, s).free_symbols & symbols:
                return False
    return True

