"""Events of a structured model: zero-crossing indicators, time events, `when` branches, asserts.

- Every relation `a < b` (also <=, >, >=) in an `if` expression of an
  equation, or in a `when` condition, becomes an indicator g = a - b; an
  event is a sign change of g. Relations inside `noEvent(...)` do not
  (Modelica §8.5), nor inside `smooth(n, ...)` with n >= 1 (§3.7.4.2), nor
  do relations of parameters only.
- A relation of `time` and parameters that is linear in `time` is a *time
  event*: its instant t* = time - g/(dg/dtime) is scheduled and hit
  exactly, with no root finding; so are the instants of `sample(start,
  interval)`.
- `when` branches keep their Modelica priority (`elsewhen` after `when`).
- `initial()` in an equation or initial equation is held like a relation
  (`EventPlan.frozen`): the runtime sets it true for the initialization
  and false from the initial event on.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import symengine as se

from . import symbolic
from . import symengine_api as api
from .structure.alias import substitute


@dataclass(frozen=True)
class Indicator:
    """A state-event indicator g(t, y, y', p, u)."""

    expression: se.Basic
    description: str
    location: str


@dataclass(frozen=True)
class TimeEvent:
    """A time event at `instant` (an expression of parameters); `interval` for `sample`."""

    instant: se.Basic
    interval: se.Basic | None
    description: str
    location: str = ""


@dataclass(frozen=True)
class Branch:
    """One `when`/`elsewhen` branch: fires when `condition` becomes true."""

    clause: int
    condition: se.Basic
    actions: tuple
    location: str


@dataclass(frozen=True)
class EventPlan:
    indicators: tuple[Indicator, ...]
    time_events: tuple[TimeEvent, ...]
    branches: tuple[Branch, ...]
    frozen: tuple = ()
    """Relations of the equations that change only at events: between events the generated
    residual reads their value (1.0 or 0.0) from p instead of evaluating them, so a solver
    step never sees a discontinuity (Modelica's relation semantics, §8.5). The `initial()`
    calls of the equations and initial equations are held the same way (true during the
    initialization, false after it)."""


_EVENT_RELATIONS = frozenset({api.LT, api.LE})
"""Relations that make events (`==` and `<>` of Reals do not cross; §3.5 warns against them)."""


def _relations(expr, found: list, initials: dict | None = None) -> None:
    """Append the relational subexpressions of `expr` that are not inside `noEvent` or `smooth(n >= 1, ...)`;
    with `initials`, add its `initial()` calls there too (a dict used as an ordered set) in the same walk.

    Depth first, arguments left to right (the order of `found` numbers the held relations);
    iterative (expression depth is the user's), because this scans every equation of the model.
    """
    pending = [(expr, True)]  # (node, whether its relations make events)
    while pending:
        node, events = pending.pop()
        kind = api.kind(node)
        if kind in api.LEAVES:
            continue
        if kind == api.CALL:
            name = node.get_name()
            if name == "initial":
                if initials is not None:
                    initials.setdefault(node, None)
                continue
            if name == "noEvent" or _is_smooth(node):
                if initials is None:
                    continue
                events = False
        elif kind in _EVENT_RELATIONS and events:
            if any(_is_no_event(arg) for arg in node.args):
                events = False  # noEvent(a < b) is stored as noEvent(a) < noEvent(b)
            else:
                found.append(node)
        pending.extend((arg, events) for arg in reversed(node.args))


def _is_smooth(expr) -> bool:
    """`smooth(n, e)` with a literal n >= 1: e is continuously differentiable, so its relations
    need no events (Modelica §3.7.4.2 leaves that to the tool); a kink of smooth(0, e) keeps them."""
    if expr.get_name() != "smooth" or len(expr.args) != 2:
        return False
    order = expr.args[0]
    return api.is_number(order) and float(order) >= 1


def _is_no_event(expr) -> bool:
    return api.is_call(expr, "noEvent")


def _calls_named(expr, name: str, found: list) -> None:
    """Append the applications of `name` in `expr`, depth first, left to right (not below one another)."""
    pending = [expr]
    while pending:
        node = pending.pop()
        kind = api.kind(node)
        if kind in api.LEAVES:
            continue
        if kind == api.CALL and node.get_name() == name:
            found.append(node)
            continue
        pending.extend(reversed(node.args))


def _samples(expr, found: list) -> None:
    _calls_named(expr, "sample", found)


def plan_events(structured, known: set, descriptions: dict | None = None) -> EventPlan:
    """Indicators, time events and branches of `structured`; `known` are the parameter symbols.

    `descriptions` maps relations to the text users wrote (`relation_descriptions`), for
    relations whose variables were substituted after the structure stage.
    """
    indicators: dict = {}
    time_events: dict = {}
    # relations of equations solved in closed form are held like those of the system; they come
    # first so an indicator is located where its relation was written, not where it was substituted
    sources = [(solved.symbol - solved.value, _where(solved.equation.span)) for solved in structured.explicit]
    sources += [(eq.residual, _where(eq.span)) for eq in structured.equations]
    # a variable of time and parameters only (`r = if time > 0.5 then 1 else 0`) was removed as
    # an alias with a known value: its relations are held and scheduled like the equations'
    sources += [(symbolic.var(name) - alias.value, "") for name, alias in structured.aliases.items()
                if alias.target is None and name in structured.flat.variables]
    n_equations = len(sources)
    branches = []
    mapping = alias_mapping(structured) if structured.flat.whens else {}
    for clause, when in enumerate(structured.flat.whens):
        for condition, actions in when.branches:
            condition = substitute(condition, mapping)
            actions = [replace(a, value=substitute(se.sympify(a.value), mapping)) if a.value is not None else a
                       for a in actions]
            sources.append((condition, _where(when.span)))
            branches.append(Branch(clause, condition, tuple(actions), _where(when.span)))
    for expr, where in sources:  # sample() in when conditions and in equations alike (MLS 3.7.5)
        samples: list = []
        _samples(expr, samples)
        for call in samples:
            start, interval = call.args[0], call.args[1]
            time_events.setdefault(("sample", start, interval), TimeEvent(
                start, interval, f"sample({symbolic.to_modelica(start)}, {symbolic.to_modelica(interval)})", where))
    frozen: dict = {}
    for number, (expr, where) in enumerate(sources):
        found: list = []
        initials: dict = {}
        _relations(expr, found, initials)
        for relation in found:
            description = (descriptions or {}).get(relation) or symbolic.to_modelica(relation)
            _classify(relation, where, known, indicators, time_events, description)
            if number < n_equations and not relation.free_symbols <= known:
                frozen.setdefault(relation, None)
        if number < n_equations:
            frozen.update(initials)
    for eq in structured.init.equations:  # initial() there is true: held, so the code reads it from p
        initials = {}
        _relations(eq.residual, [], initials)
        frozen.update(initials)
    return EventPlan(tuple(indicators.values()), tuple(time_events.values()), tuple(branches), tuple(frozen))


def _classify(relation, where, known, indicators, time_events, description) -> None:
    left, right = relation.args
    g = left - right
    symbols = g.free_symbols
    if symbols <= known:
        return
    if symbols <= known | {symbolic.TIME}:
        slope = g.diff(symbolic.TIME)
        if slope != 0 and not slope.free_symbols - known:
            instant = se.expand(symbolic.TIME - g / slope)
            if not instant.free_symbols - known:
                time_events.setdefault(("at", instant), TimeEvent(instant, None, description, where))
                return
    key = se.expand(g)
    if key not in indicators and se.expand(-g) not in indicators:
        indicators[key] = Indicator(g, description, where)


def relation_descriptions(structured, mapping: dict) -> dict:
    """Relation with `mapping` substituted -> its text in the equations of `structured`."""
    found: list = []
    for eq in structured.equations:
        _relations(eq.residual, found)
    return {substitute(relation, mapping): symbolic.to_modelica(relation) for relation in found}


def alias_mapping(structured) -> dict:
    """Eliminated symbol -> its expression, `pre` symbols included, for event expressions."""
    mapping = {}
    for name, alias in structured.aliases.items():
        symbol, value = symbolic.var(name), alias.expression()
        mapping[symbol] = value
        mapping[symbolic.pre(symbol)] = value.xreplace({s: symbolic.pre(s) for s in value.free_symbols
                                                        if s != symbolic.TIME and not symbolic.is_pre(s)})
    return mapping


def _where(span) -> str:
    return str(span) if span is not None else ""
