"""Alias elimination: remove `a = b`, `a = -b`, `a = k` (k known) before matching.

Connections produce most of a component model's equations as aliases
(`r1.n.v = c.p.v`, `r1.n.i + c.p.i = 0`); removing them before the graph
algorithms shrinks the system two- to three-fold. Each alias set keeps one
*representative*, chosen by preference: a variable that appears
differentiated (a state candidate), then the shortest name by number of
dots (top-level names first), then by length, then alphabetically (not
declaration order, so that reordering a model does not rename unknowns). Every removed name
stays available as `sign * representative` or a known expression, so
results show it.

Known quantities (parameters, constants, top-level inputs, `time`) may
appear in a constant alias `a = p`; derivative and `pre` symbols are never
eliminated (the index reduction needs them), nor are discrete variables.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import symengine as se

from .. import symbolic
from ..flat import FlatEquation, FlatModel, FlatVariable, Variability
from .. import symengine_api as api


@dataclass(frozen=True)
class Alias:
    """One eliminated variable: `name = sign * target` or `name = value`."""

    name: str
    target: str | None
    """Representative kept in the system, or None for a known value."""
    sign: int = 1
    value: object = None
    """symengine expression over known quantities when `target` is None."""

    def expression(self) -> se.Basic:
        """The eliminated variable as an expression of what remains."""
        if self.target is not None:
            return self.sign * symbolic.var(self.target)
        return self.value


@dataclass(frozen=True)
class AliasResult:
    """What alias elimination removed and the equations left."""

    aliases: dict[str, Alias]
    """Eliminated name -> how to compute it."""
    equations: tuple[FlatEquation, ...]
    """The remaining equations with aliases substituted."""
    variables: dict[str, FlatVariable]
    """The model's variables with start/fixed/nominal moved to representatives."""
    differentiated: tuple[tuple[FlatEquation, int], ...] = ()
    """Alias equations between differentiated variables (or fixing one to a known value):
    eliminating them differentiates them implicitly, which raises the index."""
    substitution: dict = field(default_factory=dict)
    """Symbol -> replacement used on the equations (derivatives included); for other expressions."""


class _SignedUnionFind:
    """Union-find where each element relates to its root by a sign: x = sign * root."""

    def __init__(self) -> None:
        self.parent: dict[str, tuple[str, int]] = {}

    def find(self, x: str) -> tuple[str, int]:
        path = []
        sign = 1
        node = x
        while node in self.parent:
            parent, s = self.parent[node]
            path.append((node, sign))
            sign *= s
            node = parent
        for member, member_sign in path:  # path compression: member = (sign / member_sign) * root
            self.parent[member] = (node, sign * member_sign)
        return node, sign

    def union(self, a: str, b: str, sign: int) -> bool:
        """Record a = sign * b; False when they are already related (a redundant or conflicting equation)."""
        root_a, sign_a = self.find(a)
        root_b, sign_b = self.find(b)
        if root_a == root_b:
            return False
        self.parent[root_a] = (root_b, sign_a * sign * sign_b)
        return True


def _classify(residual: se.Basic, unknown: set[se.Symbol], known: set[se.Symbol]):
    """('pair', a, b, sign) for a = sign*b; ('known', a, value) for a = known expr; else None."""
    terms = residual.args if api.kind(residual) == api.ADD else (residual,)
    unknown_terms, rest = [], []
    for term in terms:
        symbols = term.free_symbols
        if not symbols & unknown:
            if symbols <= known:
                rest.append(term)
                continue
            return None
        coeff, symbol = _unit_term(term, unknown)
        if symbol is None:
            return None
        unknown_terms.append((coeff, symbol))
    if len(unknown_terms) == 2 and not rest:
        (ca, a), (cb, b) = unknown_terms
        return ("pair", a, b, -ca * cb)  # ca*a + cb*b = 0  ->  a = -ca*cb * b  (ca, cb = +-1)
    if len(unknown_terms) == 1:
        ca, a = unknown_terms[0]
        return ("known", a, -ca * se.Add(*rest) if rest else se.Integer(0))
    return None


def _unit_term(term: se.Basic, unknown: set[se.Symbol]) -> tuple[int, se.Symbol | None]:
    """(+-1, symbol) when `term` is `symbol` or `-symbol`, else (0, None)."""
    if api.kind(term) == api.SYMBOL and term in unknown:
        return 1, term
    if api.kind(term) == api.MUL and len(term.args) == 2:
        coeff, symbol = term.args
        if api.kind(symbol) == api.SYMBOL and symbol in unknown and coeff in (1, -1):
            return int(coeff), symbol
    return 0, None


def eliminate_aliases(flat: FlatModel) -> AliasResult:
    """Remove alias equations of `flat` and substitute them into the others.

    Math: an equation `s_a*a + s_b*b = 0` with `s_a, s_b` in {+1, -1} merges
    a and b into one set with `a = -s_a*s_b * b`; `s_a*a + k = 0` with `k`
    known fixes the whole set of `a` to `-s_a*k`.
    """
    unknown_vars = [v for v in flat.variables.values() if v.variability == Variability.CONTINUOUS
                    and not (v.top_level and v.causality == "input")]
    unknown = {symbolic.var(v.name) for v in unknown_vars}
    known = {symbolic.var(v.name) for v in flat.variables.values() if symbolic.var(v.name) not in unknown}
    known.add(symbolic.TIME)
    differentiated = _differentiated_names(flat.equations)

    sets = _SignedUnionFind()
    set_value: dict[str, se.Basic] = {}
    kept: list[FlatEquation] = []
    absorbed: list[tuple[FlatEquation, tuple[str, ...]]] = []
    for eq in flat.equations:
        members = _absorb(eq, sets, set_value, unknown, known)
        if members is None:
            kept.append(eq)
        else:
            absorbed.append((eq, members))
    aliases = _choose_representatives(sets, set_value, differentiated)
    constants = known  # `time` among them is fine: time_derivative never treats it as constant
    substitution = substitution_map(aliases, constants)
    equations = tuple(_substitute(eq, substitution) for eq in kept)
    variables = _share_select(_move_attributes(flat.variables, aliases), _offset_pairs(equations, unknown, known))
    implicit = tuple((eq, min(differentiated[m] for m in members)) for eq, members in absorbed
                     if all(m in differentiated for m in members))
    return AliasResult(aliases, equations, variables, implicit, substitution)


def _absorb(eq, sets, set_value, unknown, known) -> tuple[str, ...] | None:
    """Merge an alias equation into `sets`: the unknowns it relates, or None to keep the equation."""
    found = _classify(eq.residual, unknown, known)
    if found is None:
        return None
    if found[0] == "pair":
        _, a, b, sign = found
        root_a, sign_a = sets.find(a.name)
        root_b, _ = sets.find(b.name)
        if root_a == root_b or (root_a in set_value and root_b in set_value):
            return None
        value_a = set_value.pop(root_a, None)
        sets.union(a.name, b.name, sign)
        if value_a is not None:
            new_root, new_sign = sets.find(root_a)  # root_a = new_sign * new_root
            set_value[new_root] = value_a * new_sign
        return (a.name, b.name)
    _, a, value = found
    root, sign = sets.find(a.name)
    if root in set_value:
        return None
    set_value[root] = value * sign  # a = sign*root = value  ->  root = value*sign
    return (a.name,)


def _differentiated_names(equations) -> dict[str, int]:
    """Variable name -> highest derivative order it appears with."""
    orders: dict[str, int] = {}
    for eq in equations:
        for symbol in eq.residual.free_symbols:
            if symbolic.is_der(symbol):
                name, order = symbolic.underlying(symbol)
                orders[name] = max(order, orders.get(name, 0))
    return orders


def _choose_representatives(sets, set_value, differentiated) -> dict[str, Alias]:
    """For each alias set pick the representative and express every other member by it."""
    members: dict[str, list[tuple[str, int]]] = {}
    for name in list(sets.parent):
        root, sign = sets.find(name)
        members.setdefault(root, [(root, 1)]).append((name, sign))
    for root in set_value:
        members.setdefault(root, [(root, 1)])
    aliases: dict[str, Alias] = {}
    for root, group in members.items():
        if root in set_value:
            for name, sign in group:
                aliases[name] = Alias(name, None, value=sign * set_value[root])
            continue
        # the name itself breaks ties, not declaration order: reordering a model's
        # declarations must not rename its unknowns
        best, best_sign = min(group, key=lambda m: (m[0] not in differentiated, m[0].count("."),
                                                     len(m[0]), m[0]))
        for name, sign in group:
            if name != best:
                # name = sign*root, best = best_sign*root -> name = sign*best_sign * best
                aliases[name] = Alias(name, best, sign * best_sign)
    return aliases


def substitution_map(aliases: dict[str, Alias], constants=()) -> dict[se.Symbol, se.Basic]:
    """Symbol -> replacement, with first and second derivatives (der(a) = sign*der(b); der(k) = dk/dt).

    `constants` are the known symbols with zero time derivative (parameters, discrete variables).
    """
    constants = set(constants)
    mapping: dict[se.Symbol, se.Basic] = {}
    for alias in aliases.values():
        symbol = symbolic.var(alias.name)
        value = alias.expression()
        mapping[symbol] = value
        for _ in range(2):
            symbol = symbolic.der(symbol)
            try:
                value = _alias_derivative(value, constants)
            except symbolic.NotDifferentiable:
                break  # (a delay): its derivative stays unknown, an error only where it is used
            mapping[symbol] = value
    return mapping


def _plain_variable(symbol: se.Symbol) -> bool:
    """A variable whose derivative is its `der` symbol (not `time`, not `pre(x)`)."""
    return symbol != symbolic.TIME and not symbolic.is_pre(symbol)


def _alias_derivative(value: se.Basic, constants: set) -> se.Basic:
    """d/dt of an alias value; `+-b` and constant values without the chain rule (most aliases)."""
    present = value.free_symbols
    if symbolic.TIME not in present and present <= constants:
        return se.Integer(0)
    if api.kind(value) == api.SYMBOL and _plain_variable(value):
        return symbolic.der(value)
    if api.kind(value) == api.MUL and len(value.args) == 2 and value.args[0] in (1, -1) \
            and api.kind(value.args[1]) == api.SYMBOL and _plain_variable(value.args[1]):
        return value.args[0] * symbolic.der(value.args[1])
    return symbolic.time_derivative(value, constants)


def substitute(expr: se.Basic, mapping: dict) -> se.Basic:
    """`expr` with the symbols of `mapping` replaced (only those it contains)."""
    local = {s: mapping[s] for s in expr.free_symbols if s in mapping}
    return expr.xreplace(local) if local else expr


def _substitute(eq: FlatEquation, mapping) -> FlatEquation:
    residual = substitute(eq.residual, mapping)
    return eq if residual is eq.residual else FlatEquation(residual, eq.origin, eq.span, eq.text)


_SELECT_ORDER = ("never", "avoid", "default", "prefer", "always")
"""stateSelect from weakest to strongest wish to be a state."""


def _move_attributes(variables: dict[str, FlatVariable], aliases: dict[str, Alias]) -> dict[str, FlatVariable]:
    """Give a representative the start/fixed of an eliminated member it lacks (sign-adjusted), and
    the strongest stateSelect of its alias set: the members are one quantity, and a joint angle
    declared `prefer` must not lose to the `avoid` of the body angle it equals."""
    result = dict(variables)
    for alias in aliases.values():
        if alias.target is None:
            continue
        source, target = variables[alias.name], result[alias.target]
        strongest = max(target.state_select, source.state_select, key=_select_rank)
        if strongest != target.state_select:
            result[alias.target] = target = _replace(target, state_select=strongest)
        if source.start is None or (target.start is not None and not (source.fixed and not target.fixed)):
            continue
        result[alias.target] = _replace(target, start=alias.sign * source.start,
                                        fixed=source.fixed if source.fixed is not None else target.fixed)
    return result


def _offset_pairs(equations, unknown: set, known: set) -> list[tuple[str, str]]:
    """Pairs (a, b) of unknowns tied by `a = +-b + k` with k known and not zero: a joint angle
    and the body angle it equals up to a fixed frame's angle. Not eliminated (k would follow a
    every time it is read), but one quantity for state selection (`_share_select`)."""
    pairs = []
    for eq in equations:
        if len(eq.residual.free_symbols & unknown) != 2:
            continue
        residual = se.expand(eq.residual)  # `a - (k + b)` as written by a connection of frames
        terms = residual.args if api.kind(residual) == api.ADD else ()
        unit = [_unit_term(term, unknown) for term in terms]
        named = [symbol for _, symbol in unit if symbol is not None]
        rest = [term for term, (_, symbol) in zip(terms, unit) if symbol is None]
        if len(named) == 2 and rest and all(term.free_symbols <= known for term in rest):
            pairs.append((named[0].name, named[1].name))
    rates = _rates(equations, unknown)
    return pairs + [(rates[a], rates[b]) for a, b in pairs if a in rates and b in rates]


def _rates(equations, unknown: set) -> dict[str, str]:
    """x -> w for the equations `w = der(x)` (a joint's `w = der(phi)`): the rates of offset pairs
    are one quantity too."""
    rates = {}
    for eq in equations:
        terms = eq.residual.args if api.kind(eq.residual) == api.ADD else ()
        if len(terms) != 2:
            continue
        unit = [_unit_term(term, unknown | {x for x in term.free_symbols if symbolic.is_der(x)}) for term in terms]
        symbols = [symbol for _, symbol in unit]
        # `is None`, not `None in`: comparing a symengine value with None imports sympy (0.5 s)
        if any(symbol is None for symbol in symbols) or unit[0][0] != -unit[1][0]:
            continue
        plain = [x for x in symbols if not symbolic.is_der(x)]
        derivative = [x for x in symbols if symbolic.is_der(x)]
        if len(plain) == 1 and len(derivative) == 1:
            name, order = symbolic.underlying(derivative[0])
            if order == 1:
                rates[name] = plain[0].name
    return rates


def _share_select(variables: dict[str, FlatVariable], pairs) -> dict[str, FlatVariable]:
    """Both members of each offset pair get the stronger stateSelect of the two (a joint angle
    declared `prefer` lifts the `avoid` of the body angle that the index reduction keeps)."""
    result = dict(variables)
    for a, b in pairs:
        strongest = max(result[a].state_select, result[b].state_select, key=_select_rank)
        for name in (a, b):
            if result[name].state_select != strongest:
                result[name] = _replace(result[name], state_select=strongest)
    return result


def _select_rank(state_select) -> int:
    return _SELECT_ORDER.index(state_select) if state_select in _SELECT_ORDER else _SELECT_ORDER.index("default")


def _replace(variable: FlatVariable, **changes) -> FlatVariable:
    from dataclasses import replace
    return replace(variable, **changes)
