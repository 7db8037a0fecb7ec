"""`analyze(flat) -> StructuredDAE`: the structure stage end to end.

Steps, each a separate module:
1. `alias.eliminate_aliases` removes `a = +-b` and `a = known`.
   (`discrete` first removes discrete variables defined by an equation.)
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

A kept user function in an equation that index reduction differentiates
needs exact derivatives, from its `derivative` annotation (MLS 12.7.1), as
many levels deep as the equation is differentiated: ES011 otherwise (the
finite differences that serve the Jacobian would leave the constraint drifting).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from ...lang.diagnostics import Note, error
from .. import symbolic
from .. import symengine_api as api
from ..flat import FlatModel, OriginKind
from . import blt, diagnose, dm, dummy, graph, init, pantelides, reassemble, statesets, tearing
from .alias import eliminate_aliases, substitute
from .discrete import eliminate_discrete_definitions
from .structured import StructuredDAE

STATE_PRIORITY = {"never": -2, "avoid": -1, "default": 0, "prefer": 1, "always": 2}
"""stateSelect as the integer priority the dummy-derivative selection uses."""


def analyze(flat: FlatModel, timer=None) -> StructuredDAE:
    """Reduce `flat` to an index-1 DAE with states, dummy derivatives and BLT blocks.

    `timer(step, fn, *args)`, when given, runs each step (`STEPS`) and returns its value
    (benchmarks/structure_scaling.py times them so)."""
    step = timer or _run
    continuous, definitions = step("discrete", eliminate_discrete_definitions, flat)
    aliases = step("alias", eliminate_aliases, continuous)
    # a definition may name a variable that alias elimination removed after it (`Integer n = f(x)`
    # with `Real x = time`): its value is written in what remains
    definitions = {name: replace(definition, value=substitute(definition.value, aliases.substitution))
                   for name, definition in definitions.items()}
    aliases = replace(aliases, aliases={**definitions, **aliases.aliases})
    space, bigraph = step("graph", _variable_graph, flat, aliases)
    step("regularity", _check_regular, bigraph, space, continuous, aliases)
    step("references", diagnose.check_references, continuous, aliases)
    equations = list(aliases.equations)
    reduction = step("pantelides", _reduce_index, bigraph, space, equations)
    equations = step("differentiate", reassemble.differentiate, equations, reduction, space)
    _check_kept_derivatives(equations, flat)
    values = step("start_point", reassemble.start_point, flat, aliases, space)
    priority = [STATE_PRIORITY.get(space.state_select(v), 0) for v in range(len(space.symbols))]
    context = SelectionContext(flat, aliases, space, reduction, tuple(equations), priority)
    structured = _with_selection(context, values, step=step)
    _check_state_select(structured)
    return structured


def _check_state_select(structured: StructuredDAE) -> None:
    """ES013 where a variable's stateSelect cannot be honoured (MLS 4.8.7.1): `never` on a variable
    that the structure makes a state with no alternative, `always` on one that is not a state.
    (A member of a state set may be either at run time: the runtime's pivoting honours priorities.)"""
    layout = structured.layout
    states = {symbol.name for symbol in layout.states}
    candidates = {symbol.name for symbol in layout.set_members()}
    for name, variable in structured.flat.variables.items():
        if variable.state_select not in ("never", "always"):
            continue
        alias = structured.aliases.get(name)
        kept = alias.target if alias is not None else name
        if kept in candidates:
            continue
        if variable.state_select == "never" and kept in states:
            raise error("ES013", f"`{name}` has stateSelect = StateSelect.never, but it must be a state: its "
                                 "derivative is in the model and no other variable can take its place (MLS 4.8.7.1)",
                        variable.span)
        if variable.state_select == "always" and kept not in states:
            reason = ("it is known from the other variables without integration" if alias is not None
                      and alias.target is None else "the index-1 system keeps it algebraic (its derivative "
                      "is not needed, or is a dummy derivative)")
            raise error("ES013", f"`{name}` has stateSelect = StateSelect.always, but it cannot be a state: "
                                 f"{reason} (MLS 4.8.7.1)", variable.span)


STEPS = ("discrete", "alias", "graph", "regularity", "references", "pantelides", "differentiate", "start_point",
         "dummy_derivatives", "state_sets", "matching", "blt", "tearing", "init_analysis")
"""The steps of `analyze`, in order, as its `timer` sees them."""


def _run(_step: str, fn, *args):
    return fn(*args)


def _variable_graph(flat, aliases):
    """The variable space of the alias-reduced unknowns and the bipartite graph of the equations."""
    space = reassemble.VariableSpace.build(flat, aliases)
    return space, space.graph([eq.residual for eq in aliases.equations])


def _reduce_index(bigraph, space, equations):
    """Pantelides' algorithm, its failure reported in terms of the equations (ES002)."""
    try:
        return pantelides.pantelides(bigraph, list(space.var_to_diff))
    except pantelides.StructurallySingularError as exc:
        raise _singular_error(exc, space, equations) from None


def _check_kept_derivatives(equations, flat: FlatModel) -> None:
    """ES011 for a differentiated equation holding a partial derivative of a kept function that
    its chain of `derivative` annotations does not give exactly."""
    for eq in equations:
        if eq.origin.kind != OriginKind.DIFFERENTIATED:
            continue
        found: list = []
        api.any_call(eq.residual, lambda node, found=found: _kept_partial_too_deep(node, flat, found))
        if found:
            name, order = found[0]
            missing = "no `derivative` annotation" if order == 1 else f"no derivative of order {order}"
            raise error("ES011", f"index reduction differentiates this equation, which calls `{name}`, but "
                        f"`{name}` has {missing} (MLS 12.7.1)", eq.span,
                        Note(f"add `annotation(derivative = {name.rsplit('.', 1)[-1]}_der)` with a function "
                             "computing its derivative, or write it with assignments and `if` only so that it "
                             "is inlined"),
                        Note(f"the differentiated equation: {symbolic.to_modelica(eq.residual)} = 0"))


def _kept_partial_too_deep(node, flat: FlatModel, found: list) -> bool:
    parts = symbolic.kept_call_parts(node.get_name()) if api.kind(node) == api.CALL else None
    if parts is None or not parts[1]:
        return False
    call = flat.function_calls.get(parts[0])
    if call is None or _derivative_depth(flat, call.function) >= parts[1]:
        return False
    found.append((call.function, parts[1]))
    return True


def _derivative_depth(flat: FlatModel, name: str) -> int:
    """How many times the `derivative` annotations of function `name` chain."""
    depth, seen = 0, {name}
    function = flat.functions.get(name)
    while function is not None and function.derivative is not None and function.derivative not in seen:
        depth += 1
        seen.add(function.derivative)
        function = flat.functions.get(function.derivative)
    return depth


@dataclass(frozen=True)
class SelectionContext:
    """Everything fixed by index reduction; only the dummy-derivative choice depends on the point."""

    flat: FlatModel
    aliases: object
    space: object
    reduction: object
    equations: tuple
    priority: list


def _with_selection(context: SelectionContext, values: dict, unless: tuple | None = None,
                    step=_run) -> StructuredDAE | None:
    """The index-1 system with dummies chosen by the Jacobian at `values` (symbol -> float);
    None when the dummies chosen are `unless` (the sorting and initial problem are not redone)."""
    flat, aliases, space, reduction, equations = (context.flat, context.aliases, context.space,
                                                  context.reduction, list(context.equations))
    selection, layout = _select(context, values, step)
    if layout.dummy_derivatives == unless:
        return None
    blocks, torn, kinds = _sort_and_tear(equations, layout, step)
    initial = step("init_analysis", init.initial_problem, flat, aliases, layout, space, equations)
    return StructuredDAE(
        flat=flat, aliases=aliases.aliases, variables=aliases.variables,
        equations=tuple(equations), layout=layout, index=_index(reduction, aliases),
        differentiated=tuple(reassemble.differentiation_report(reduction, equations, aliases)),
        blocks=tuple(blocks), torn=tuple(torn), init=initial,
        state_groups=tuple(selection.groups), selection_context=context, block_kinds=tuple(kinds),
    )


def _select(context: SelectionContext, values: dict, step=_run):
    """Dummy derivatives by the numeric Jacobian at `values`, the state sets of the groups the
    runtime chooses in, and the y/y' layout they give."""
    selection = step("dummy_derivatives", _dummy_derivatives, context, values)
    sets = step("state_sets", statesets.state_sets, list(context.equations), selection.groups, context.space,
                dummy._Orders(context.reduction, context.priority), _parameters(context.flat))
    return selection, reassemble.layout(context.space, context.reduction, selection, sets)


def _dummy_derivatives(context: SelectionContext, values: dict):
    """Mattsson-Soederlind's choice by the numeric Jacobian of the reduced equations at `values`."""
    jacobian = reassemble.numeric_jacobian(list(context.equations), context.space, values)
    return dummy.select_dummy_derivatives(context.reduction, jacobian=jacobian, priority=context.priority)


def _parameters(flat: FlatModel) -> frozenset:
    """Symbols of the parameters and constants (no time derivative, not even at events)."""
    from .. import symbolic

    return frozenset(symbolic.var(v.name) for v in flat.parameters())


def _index(reduction, aliases) -> int:
    """Pantelides' index, or higher when alias elimination differentiated equations implicitly."""
    implicit = max((times for _, times in aliases.differentiated), default=0)
    return max(reduction.index, 1 + implicit) if implicit else reduction.index


def _is_regular(base, space) -> bool:
    from .matching import maximum_matching

    return base.n_eqs == space.n_base and maximum_matching(base).size == space.n_base


def _reduced_singular_error(base, space, equations, flat: FlatModel):
    """ES001 from the DM parts of the alias-reduced equations (each derivative merged into its variable),
    located at the first over-determined equation in the user's file (else the first, else the model)."""
    parts = dm.dulmage_mendelsohn(base)
    notes = [Note(f"over-determined: {equations[e].equation_text()} [{equations[e].origin.describe()}]",
                  equations[e].span) for e in parts.over_eqs[:12]]
    free = [space.base_name(v) for v in parts.under_vars]
    if free:
        notes.append(Note("under-determined variables (no equation decides them): " + ", ".join(free[:20])))
    span = diagnose.user_first([equations[e].span for e in parts.over_eqs], flat)
    return error("ES001", f"the model is structurally singular: {base.n_eqs} equations for {space.n_base} "
                          "unknowns", span, *notes)


def _check_regular(bigraph, space, continuous, aliases) -> None:
    """Each equation must match one unknown, each derivative chain counted once (Pryce's criterion).

    A circuit without ground is often singular twice over: a redundant node law and floating
    potentials; the missing reference (ES004) explains it best, so it is looked for first. When
    the flat equations are regular but alias elimination made them singular (a loop of aliases
    closes into `0 = 0`), the reduced equations are reported.
    """
    base = space.base_graph(bigraph)
    if _is_regular(base, space):
        return
    diagnose.check_references(continuous, aliases)
    found = diagnose.singular_error(continuous)
    raise found if found.diagnostics else _reduced_singular_error(base, space, list(aliases.equations), continuous)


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
        coefficients = reassemble.partial_derivatives(eq.residual, [solve_for[v] for v in incident])
        solvable.update((e, v) for v, coefficient in zip(incident, coefficients)
                        if reassemble.is_solvable_coefficient(coefficient, index))
    system_graph = graph.BipartiteGraph.from_incidence(len(solve_for), eq_vars, solvable)
    return system_graph, _matching(system_graph, equations, solve_for)


def _sort_and_tear(equations, layout, step=_run):
    """BLT of the index-1 system solved for (algebraics, state derivatives); tear nonlinear loops.
    Also each block's kind (`StructuredDAE.block_kinds`)."""
    solve_for = layout.solved_symbols()
    system_graph, matching_ = step("matching", system_matching, equations, layout)
    blocks = step("blt", blt.sort_blt, system_graph, matching_)
    return (blocks, *step("tearing", _tear, system_graph, blocks, equations, solve_for))


def _tear(system_graph, blocks, equations, solve_for):
    """(the tearing of every nonlinear loop, the kind of every block)."""
    kinds = [block_kind(system_graph, b, equations, solve_for) for b in blocks]
    return [tearing.tear(system_graph, block) for block, kind in zip(blocks, kinds) if kind == TORN], kinds


EXPLICIT, NONLINEAR, LINEAR, TORN = "explicit", "nonlinear", "linear", "torn"
"""Block kinds: one equation linear in its unknown with a coefficient free of unknowns; one
equation solved by iteration; a linear system of several equations; a nonlinear loop, torn."""


def block_kind(system_graph, block, equations, solve_for) -> str:
    """The kind of `block` (see EXPLICIT ... TORN)."""
    if len(block.eqs) == 1:
        return EXPLICIT if system_graph.is_solvable(block.eqs[0], block.vars[0]) else NONLINEAR
    return LINEAR if _linear_block(block, equations, solve_for) else TORN


def _matching(system_graph, equations, solve_for):
    from .matching import maximum_matching

    result = maximum_matching(system_graph)
    unmatched = [e for e in range(system_graph.n_eqs) if result.eq_to_var[e] < 0]
    if unmatched:
        notes = [Note(f"{equations[e].text or equations[e].residual} [{equations[e].origin.describe()}]",
                      equations[e].span) for e in unmatched[:12]]
        raise error("ES003", "after index reduction the system is still singular: these equations "
                             "have no variable left to determine", equations[unmatched[0]].span, *notes)
    return result


def _linear_block(block, equations, solve_for) -> bool:
    """Whether every equation of the block is linear in the block's unknowns."""
    symbols = {solve_for[v] for v in block.vars}
    for e in block.eqs:
        residual = equations[e].residual
        present = sorted(residual.free_symbols & symbols, key=lambda s: s.name)  # an absent unknown: 0
        if any(d.free_symbols & symbols for d in reassemble.partial_derivatives(residual, present)):
            return False
    return True
