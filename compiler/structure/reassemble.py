"""Apply the integer decisions of the graph algorithms to the symbolic equations.

`VariableSpace` numbers the unknowns and their derivative symbols for the
graph algorithms (`var_to_diff[v]` is the index of der(v), or -1);
`differentiate` builds the equations Pantelides appended; `layout` turns
the dummy-derivative selection into the solver's y/y' layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import symengine as se

from ...lang.diagnostics import Note, error
from .. import symbolic
from ..flat import FlatEquation, FlatModel, Origin, OriginKind, Variability
from ..parameters import evaluate, parameter_values
from .graph import BipartiteGraph
from .structured import Differentiation, Layout


@dataclass
class VariableSpace:
    """Unknown symbols by index, with derivative links; grows as Pantelides adds derivatives."""

    symbols: list[se.Symbol]
    """Index -> symbol; base unknowns first, then derivative symbols."""
    var_to_diff: list[int]
    """Index -> index of its derivative symbol, or -1."""
    base_of: list[int]
    """Index -> index of the base (underived) variable of its chain."""
    n_base: int
    """Number of base unknowns (each derivative chain counts once)."""
    index: dict[se.Symbol, int]
    known: frozenset
    """Parameters, constants, inputs, discrete variables and `time`."""
    attributes: dict[str, object]
    """Base name -> FlatVariable (after alias attribute moves)."""

    @classmethod
    def build(cls, flat: FlatModel, aliases) -> "VariableSpace":
        variables = aliases.variables
        base = [v for v in variables.values() if v.variability == Variability.CONTINUOUS
                and not (v.top_level and v.causality == "input") and v.name not in aliases.aliases]
        symbols = [symbolic.var(v.name) for v in base]
        space = cls(symbols, [-1] * len(symbols), list(range(len(symbols))), len(symbols),
                    {s: i for i, s in enumerate(symbols)}, frozenset(), {v.name: v for v in base})
        space.known = frozenset(symbolic.var(v.name) for v in variables.values()
                                if symbolic.var(v.name) not in space.index) | {symbolic.TIME}
        for eq in aliases.equations:
            for symbol in sorted(eq.residual.free_symbols, key=lambda s: s.name):
                if symbolic.is_der(symbol):
                    space._add_chain(symbol, eq)
        return space

    def _add_chain(self, symbol: se.Symbol, eq: FlatEquation) -> None:
        name, order = symbolic.underlying(symbol)
        base = self.index.get(symbolic.var(name))
        if base is None:
            raise error("ES010", f"`der({name})` is used but `{name}` is not a continuous unknown "
                                 "(a parameter, an input or a discrete variable cannot be differentiated here)",
                        eq.span)
        current = base
        for _ in range(order):
            if self.var_to_diff[current] < 0:
                self.var_to_diff[current] = self.add_derivative(current)
            current = self.var_to_diff[current]

    def add_derivative(self, of: int) -> int:
        """Append the symbol der(symbols[of]) and return its index."""
        symbol = symbolic.der(self.symbols[of])
        self.symbols.append(symbol)
        self.var_to_diff.append(-1)
        self.base_of.append(self.base_of[of])
        self.index[symbol] = len(self.symbols) - 1
        return len(self.symbols) - 1

    def graph(self, residuals) -> BipartiteGraph:
        """The bipartite graph of `residuals` over the indexed unknowns."""
        eq_vars = [tuple(sorted(self.index[s] for s in r.free_symbols if s in self.index)) for r in residuals]
        return BipartiteGraph.from_incidence(len(self.symbols), eq_vars)

    def base_graph(self, bigraph: BipartiteGraph) -> BipartiteGraph:
        """The graph with each derivative merged into its base variable (for balance diagnostics)."""
        eq_vars = [tuple(sorted({self.base_of[v] for v in vs})) for vs in bigraph.eq_vars]
        return BipartiteGraph.from_incidence(self.n_base, eq_vars)

    def base_name(self, var: int) -> str:
        return self.symbols[self.base_of[var]].name

    def state_select(self, var: int) -> str:
        attribute = self.attributes.get(self.base_name(var))
        return attribute.state_select if attribute is not None else "default"


def differentiate(equations: list[FlatEquation], reduction, space: VariableSpace) -> list[FlatEquation]:
    """The equation list extended by the derivatives Pantelides asked for (eq_to_diff)."""
    _grow_space(space, reduction.var_to_diff)
    result: list[FlatEquation | None] = list(equations) + [None] * (len(reduction.eq_to_diff) - len(equations))
    for e, target in enumerate(reduction.eq_to_diff):
        if target < 0:
            continue
        source = result[e]
        try:
            residual = symbolic.time_derivative(source.residual, space.known)
        except symbolic.NotDifferentiable as exc:
            raise error("ES012", f"index reduction must differentiate this equation, but {exc}", source.span,
                        Note("a model whose constraints need this equation differentiated cannot use that "
                             "function here")) from None
        times = _times(source) + 1
        root = source.origin.detail.split(" of ", 1)[-1] if times > 1 else (source.text or symbolic.to_modelica(source.residual))
        origin = Origin(OriginKind.DIFFERENTIATED, source.origin.component, f"d^{times}/dt^{times} of {root}")
        result[target] = FlatEquation(residual, origin, source.span, f"der({source.text or symbolic.to_modelica(source.residual)})")
    missing = [i for i, eq in enumerate(result) if eq is None]
    assert not missing, f"index reduction left equations {missing} undefined"
    return result


def _grow_space(space: VariableSpace, var_to_diff: list[int]) -> None:
    """Create the derivative symbols Pantelides appended, in index (creation) order."""
    parent = {d: v for v, d in enumerate(var_to_diff) if d >= 0}
    for k in range(len(space.symbols), len(var_to_diff)):
        created = space.add_derivative(parent[k])
        assert created == k, "derivative variables are numbered in creation order"
        space.var_to_diff[parent[k]] = k


def _times(eq: FlatEquation) -> int:
    if eq.origin.kind != OriginKind.DIFFERENTIATED:
        return 0
    return int(eq.origin.detail.split("^", 1)[1].split("/", 1)[0])


def differentiation_report(reduction, equations, aliases) -> list[Differentiation]:
    """(original equation, times differentiated) for each differentiated original equation.

    Alias equations that alias elimination differentiated implicitly come first.
    """
    report = [Differentiation(eq, times) for eq, times in aliases.differentiated]
    for e, times in reduction.differentiated:
        report.append(Differentiation(equations[e], times))
    return report


def start_point(flat: FlatModel, aliases, space: VariableSpace) -> dict[se.Symbol, float]:
    """Numeric values of parameters and unknowns (start or 0) for rank decisions."""
    values = parameter_values(flat)
    for symbol in space.symbols:
        attribute = space.attributes.get(symbol.name)
        values[symbol] = evaluate(attribute.start if attribute else None, values, 0.0)
    for symbol in space.known:
        values.setdefault(symbol, 0.0)
    return values


def numeric_jacobian(equations, space: VariableSpace, values):
    """A callback (eqs, vars) -> dense matrix of d residual / d symbol at `values`."""
    def jacobian(eqs, vars_) -> np.ndarray:
        matrix = np.zeros((len(eqs), len(vars_)))
        symbols = [space.symbols[v] for v in vars_]
        for i, e in enumerate(eqs):
            residual = equations[e].residual
            free = residual.free_symbols
            present = [j for j, s in enumerate(symbols) if s in free]
            partials = partial_derivatives(residual, [symbols[j] for j in present])
            for j, partial in zip(present, partials):
                matrix[i, j] = evaluate(partial, values, 0.0)
        return np.nan_to_num(matrix)
    return jacobian


def layout(space: VariableSpace, reduction, selection, state_sets=()) -> Layout:
    """y = states, then the symbols of the state sets, then algebraics; a non-dummy derivative of
    a variable outside the state sets is that variable's y'.

    Math (Mattsson & Soederlind 1993, sec. 3): after dummy derivatives are
    made algebraic, variable v is a state exactly when der(v) is in the
    system and is not a dummy; der(v) is then no unknown of its own but y'_v.
    In a state set (`statesets.py`) every w and der(w) is a component of y
    whatever the choice: w is a state (differential) when der(w) is not a
    dummy of the start choice, and the runtime ties y'_w to y[der(w)].
    """
    dummies = {space.symbols[v] for v in selection.dummies}
    in_sets = [symbol for spec in state_sets for pair in spec.pairs for symbol in pair]
    tower = set(in_sets)
    is_state = [False] * len(space.symbols)
    is_derivative = [False] * len(space.symbols)
    for v, d in enumerate(space.var_to_diff):
        if d >= 0 and space.symbols[d] not in dummies and space.symbols[d] not in tower:
            is_state[v], is_derivative[d] = True, True
    states = [v for v in range(len(space.symbols)) if is_state[v]]
    set_members = sorted({space.index[symbol] for symbol in in_sets})
    algebraics = [v for v in range(len(space.symbols))
                  if not is_state[v] and not is_derivative[v] and space.symbols[v] not in tower]
    set_states = {w for spec in state_sets for q, (w, _) in enumerate(spec.pairs) if q not in spec.dummies}
    y = [space.symbols[v] for v in states + set_members + algebraics]
    differential = [True] * len(states) + [space.symbols[v] in set_states for v in set_members] + \
        [False] * len(algebraics)
    derivative_index = {space.symbols[space.var_to_diff[v]]: i for i, v in enumerate(states)}
    return Layout(tuple(y), tuple(differential), derivative_index,
                  tuple(sorted(dummies, key=lambda s: space.index[s])), tuple(state_sets))


def is_solvable_coefficient(coefficient, index) -> bool:
    """The residual is linear in a symbol whose coefficient (d residual / d symbol) is nonzero and
    free of the unknowns in `index`."""
    if coefficient == 0:
        return False
    return not any(s in index for s in coefficient.free_symbols)


def partial_derivative(residual, symbol):
    """d residual / d symbol; a call without a derivative counts as a nonlinear dependence."""
    try:
        return symbolic.differentiate(residual, symbol)
    except symbolic.NotDifferentiable:
        return residual


def partial_derivatives(residual, symbols) -> list:
    """`[partial_derivative(residual, s) for s in symbols]` in time linear in the residual's size
    (`symbolic.partials`): a flow sum over n connectors has n unknowns."""
    try:
        return symbolic.partials(residual, symbols)
    except symbolic.NotDifferentiable:
        return [residual] * len(symbols)
