"""`build(structured) -> SolveIR`: the causalised system, as pure data, between structure and code generation.

The SolveIR is the seam between compile time and run time: everything a
back end prints, and nothing a back end must decide. It holds

- typed vectors: the solver's unknowns y (states, state-set members,
  algebraics) and which derivative symbol is which y'; parameters (with
  bindings), discrete variables, held relations (the relation memory) and
  external inputs;
- the residual rows F(t, y, y', p, u) = 0 and their exact sparse Jacobians
  dF/dy, dF/dy' and dF/dp (symbolic derivatives, fixed patterns; dF/dp for
  forward sensitivities), the same for the initialization's extra equations
  and (dF/dy, dF/dy') for the homotopy start system; the structural
  parameters, whose values the model was built with;
- ordered blocks along the BLT: explicit assignments (the algebraic
  unknowns solved in closed form, computed as outputs), linear blocks,
  torn nonlinear blocks (tearing unknowns, residual equations, inner causal
  assignments) and untorn nonlinear blocks;
- state sets (the dummy derivatives the runtime chooses, runtime/system.py
  `StateSet`), event indicators, time events, `when` branches and asserts
  as tables; messages that format values (`String(x)`) as their parts;
- the user functions kept as code (`flat.FlatFunction`: interface and
  checked `lang.ast` statements, printed by `funcgen`), the call signatures
  the expressions apply (`KeptCall`) and the `delay` table.

Expressions are symengine values over flat names; `to_json` writes them as
trees (`{"o": kind, "a": [...]}`), with `SCHEMA_VERSION`, and `from_json`
reads them back, so a back end in another language needs no symbolic
engine. The Python back end (`codegen`) prints a SolveIR; the runtime's
`DAESystem` is its realisation. Numbering: rows index `equations`, y
indices index `unknowns`, parameter indices index `parameters`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, fields, is_dataclass

import symengine as se

from ..lang import ast
from ..lang.diagnostics import error
from ..lang.source import Span
from . import symbolic
from . import symengine_api as api
from .domains import domain_guards, guard_asserts
from .events import alias_mapping, plan_events, relation_descriptions
from .flat import FlatFunction, FunctionVariable, Variability
from .parameters import dependency_order, evaluate, numeric_parameters, parameter_values
from .structure import tearing
from .structure.alias import substitute
from .structure.explicit import solver_system
from .structure.structured import StructuredDAE

SCHEMA_VERSION = 2
"""Raised whenever a field changes meaning; `from_json` refuses other versions."""


@dataclass(frozen=True)
class Unknown:
    """One component of y."""

    name: str
    """Flat name, or `der(x)` for a derivative that is an unknown of its own."""
    differential: bool
    """Its derivative is y'[i] of the solver (a state, at the start choice for state-set members)."""
    start: object
    """Start value: an expression of parameters (a guess for algebraic unknowns)."""
    nominal: float
    """Typical magnitude, for error weights."""


@dataclass(frozen=True)
class Parameter:
    """One parameter or constant, in dependency order."""

    name: str
    value: float
    """Default value (NaN when only computable from its binding)."""
    binding: object = None
    """Expression of earlier parameters it is recomputed from when those change, or None."""


@dataclass(frozen=True)
class Discrete:
    """A discrete variable: changed only at events."""

    name: str
    start: float


@dataclass(frozen=True)
class HeldRelation:
    """A relation of the equations (or an `initial()` call) whose value is held between events."""

    expression: object
    """The relation (`a < b`, ...) or the call `initial()`."""


@dataclass(frozen=True)
class Input:
    """A top-level input of the model."""

    name: str
    default: float


@dataclass(frozen=True)
class Equation:
    """One residual row."""

    residual: object
    description: str = ""
    """The equation as written, with its `file:line:col`."""


@dataclass(frozen=True)
class Jacobian:
    """Exact sparse derivatives of some rows: values[k] is d row[k] / d (y or y')[col[k]]."""

    y_rows: tuple
    y_cols: tuple
    y_values: tuple
    yp_rows: tuple
    yp_cols: tuple
    yp_values: tuple


@dataclass(frozen=True)
class ParameterJacobian:
    """Exact sparse derivatives of some rows by the parameters: values[k] is d row[rows[k]] / d
    parameters[cols[k]] (discrete variables, which change only at events, have no column).

    The forward sensitivity equations F_y s + F_y' s' + F_p = 0 (`runtime.analysis.sensitivity`)
    read them."""

    rows: tuple
    cols: tuple
    values: tuple


@dataclass(frozen=True)
class Block:
    """One block of the BLT of F solved for (algebraic unknowns, y' of the states), in order."""

    kind: str
    """`linear` (linear in its unknowns), `torn` (nonlinear, torn) or `nonlinear` (nonlinear, not torn)."""
    equations: tuple
    """Rows of `equations`."""
    unknowns: tuple
    """Its unknowns, each ("y", index) or ("yp", index)."""
    tearing: tuple = ()
    """torn: the tearing unknowns (positions in `unknowns`) Newton iterates on."""
    residuals: tuple = ()
    """torn: the rows whose residuals decide the tearing unknowns."""
    inner: tuple = ()
    """torn: (row, position in `unknowns`) pairs solved causally in this order from the tearing unknowns."""


@dataclass(frozen=True)
class Assignment:
    """An algebraic unknown solved in closed form: computed from `value`, never iterated on."""

    name: str
    value: object
    """Over y, y', parameters, inputs, time and earlier assignments (substituted)."""
    description: str = ""


@dataclass(frozen=True)
class Output:
    """A named quantity that is not a component of y: an alias, an assignment or an input."""

    name: str
    value: object
    """Over y, y', parameters, inputs and time."""


@dataclass(frozen=True)
class StateSetIR:
    """A state set (runtime/system.py `StateSet`) in y indices and rows."""

    pairs: tuple
    """(y index of w, y index of der(w)) per pair."""
    levels: tuple
    """Per level of the selection: the rows of `equations` whose Jacobian decides (len(rows) dummies)."""
    candidates: tuple
    """Pair indices of the level-1 candidates."""
    below: tuple
    """Per pair (w, der(w)): the index of the pair (v, w) with der(v) = w, or -1."""
    rank: tuple
    """Per pair: its class (stateSelect tier, derivative order, priority); lower classes become dummies first."""
    dummies: tuple
    """Pair indices chosen as dummies at the start values."""


@dataclass(frozen=True)
class Indicator:
    """A zero-crossing function g: an event when its sign changes."""

    expression: object
    description: str
    """The relation as written (`h < 0`)."""
    location: str = ""


@dataclass(frozen=True)
class TimeEvent:
    """A scheduled instant (an expression of parameters), repeated every `interval` for `sample`."""

    instant: object
    interval: object
    description: str
    location: str = ""


@dataclass(frozen=True)
class Action:
    """What a `when` branch does when it fires."""

    kind: str
    """`assign` (discrete variable := value), `reinit` (state := value) or `terminate`."""
    target: str = ""
    value: object = None
    message: str = ""
    location: str = ""
    text: tuple = ()
    """terminate: the message when it formats values (`Assert.text`), else ()."""


@dataclass(frozen=True)
class WhenBranch:
    """One `when`/`elsewhen` branch: its actions run when `condition` becomes true."""

    clause: int
    """Index of its `when` (elsewhen branches share it; earlier branches have priority)."""
    condition: object
    actions: tuple
    location: str = ""


@dataclass(frozen=True)
class Assert:
    """`assert(condition, message)`, or a domain guard of the compiler (`compiler.domains`):
    checked along the solution."""

    condition: object
    """A Boolean that must hold; for `kind` `sign`, a denominator that must keep its sign."""
    message: str
    location: str = ""
    kind: str = "assert"
    """`assert` (the model's), `domain` (a function's argument inside its domain, MLS §3.7) or
    `sign` (a denominator: the run fails where it changes sign, a pole)."""
    text: tuple = ()
    """The message when it formats values (`String(x)`): `str` and `Formatted` parts, else ()."""


@dataclass(frozen=True)
class Formatted:
    """`String(value, name = option, ...)` in a message (MLS 3.7.1.2), formatted where it is evaluated."""

    value: object
    options: tuple = ()
    """(named argument, expression or str) pairs."""


@dataclass(frozen=True)
class KeptCall:
    """One call signature of a kept function (`flat.FunctionCall`): the equations apply `key`."""

    key: str
    """The name of its applications: `key(k, flat arguments...)` is the k-th flattened output."""
    function: str
    """The `functions` entry it calls."""
    input_shapes: tuple
    output_shapes: tuple


@dataclass(frozen=True)
class Delay:
    """`delay(expression, delay, max_delay)`; the equations hold it as `delay(k, delay, time)`."""

    expression: object
    delay: object
    max_delay: object


@dataclass(frozen=True)
class Initialization:
    """The extra conditions of the initial problem (SPEC §1.7)."""

    equations: tuple
    """`Equation`s: initial equations and fixed starts of non-states."""
    jacobian: Jacobian | None
    fixed: tuple
    """y indices held at their start value."""


@dataclass(frozen=True)
class Homotopy:
    """The start system of the initialization's continuation: every `homotopy(actual, simplified)`
    replaced by `simplified` (Modelica §3.7.4.4); same unknowns and rows. A part without
    homotopy is None: the actual equations serve."""

    equations: tuple | None
    jacobian: Jacobian | None
    init_equations: tuple | None
    init_jacobian: Jacobian | None


@dataclass(frozen=True)
class SolveIR:
    """A model ready to print (see the module docstring)."""

    model: str
    experiment: dict
    unknowns: tuple
    """`Unknown`s: y."""
    derivatives: tuple
    """(derivative symbol name, y index) of each state whose derivative is y'[index]."""
    parameters: tuple
    discrete: tuple
    relations: tuple
    """`HeldRelation`s: the relation memory."""
    inputs: tuple
    equations: tuple
    """`Equation`s: F, without the rows of the state sets' choice (the runtime appends those)."""
    jacobian: Jacobian
    blocks: tuple
    """Ordered `Block`s of the implicit part (the explicit part is `assignments`)."""
    assignments: tuple
    """`Assignment`s in BLT order."""
    outputs: tuple
    """`Output`s: every named quantity not in y (aliases, assignments, inputs), in declaration order."""
    output_signals: tuple
    """Top-level `output`s (the outputs of a linearization)."""
    state_sets: tuple
    initialization: Initialization
    homotopy: Homotopy | None
    indicators: tuple
    """`Indicator`s: zero crossings."""
    time_events: tuple
    """`TimeEvent`s: scheduled instants."""
    whens: tuple
    """`WhenBranch`es of the `when` clauses, in priority order."""
    asserts: tuple
    consistent_linear: bool
    """F is linear in (y' of the states, algebraic y) with a matrix of parameters only."""
    parameter_jacobian: ParameterJacobian | None = None
    """dF/dp of `equations`."""
    init_parameter_jacobian: ParameterJacobian | None = None
    """d/dp of the initialization's `equations` (None without them)."""
    structural: tuple = ()
    """(name, what needed its value) of the parameters built into the model while flattening (array
    sizes, `if` conditions, ...): a new value of one needs a new compile."""
    functions: tuple = ()
    """`flat.FlatFunction`s kept as code: interfaces and checked bodies (`lang.ast` statements)."""
    calls: tuple = ()
    """`KeptCall`s: the call signatures the expressions apply."""
    delays: tuple = ()
    """`Delay`s, by the index k of their applications."""
    schema_version: int = SCHEMA_VERSION

    def to_json(self) -> str:
        """The IR as JSON (expressions as trees)."""
        return json.dumps(_encode(self), separators=(",", ":"))

    def pretty(self) -> str:
        """A readable summary: vectors, blocks, state sets, events."""
        return _pretty(self)

    def __str__(self) -> str:
        return self.pretty()


# ---------------------------------------------------------------- building


def build(structured: StructuredDAE, explicit: bool = True) -> SolveIR:
    """Causalise `structured`: closed-form unknowns as assignments (`explicit.solver_system`; with
    `explicit` False none), the rest as ordered blocks."""
    return build_reduced(solver_system(structured, explicit), structured)


def build_reduced(reduced: StructuredDAE, structured: StructuredDAE) -> SolveIR:
    """The SolveIR of `reduced`, the closed-form reduction of `structured` (`explicit.solver_system`)."""
    layout = reduced.layout
    params = dependency_order(numeric_parameters(reduced.flat))
    discrete = [v for v in reduced.variables.values() if v.variability == Variability.DISCRETE
                and v.name not in reduced.aliases]
    known = {symbolic.var(v.name) for v in params}
    solved = {s.symbol: s.value for s in reduced.explicit}
    events = plan_events(reduced, known, relation_descriptions(structured, solved) if solved else None)
    columns = _columns(layout)
    equations = tuple(Equation(eq.residual, _describe(eq)) for eq in reduced.equations) + _state_links(layout)
    residuals = jacobian([eq.residual for eq in equations], columns)
    init_rows = [eq.residual for eq in reduced.init.equations]
    defaults = parameter_values(reduced.flat)
    return SolveIR(
        model=reduced.flat.name, experiment=dict(reduced.flat.experiment),
        unknowns=_unknowns(reduced, defaults),
        derivatives=tuple((s.name, i) for s, i in layout.derivative_index.items()),
        parameters=_parameters(params, defaults),
        discrete=tuple(Discrete(v.name, float(evaluate(v.start, defaults, 0.0))) for v in discrete),
        relations=tuple(HeldRelation(r) for r in events.frozen),
        inputs=tuple(Input(v.name, float(evaluate(v.start, defaults, 0.0))) for v in reduced.flat.inputs()),
        equations=equations, jacobian=residuals,
        blocks=tuple(_blocks(reduced)), assignments=tuple(_assignments(reduced)),
        outputs=tuple(_outputs(reduced)), output_signals=tuple(
            v.name for v in reduced.flat.variables.values() if v.top_level and v.causality == "output"),
        state_sets=tuple(_state_sets(layout)),
        initialization=Initialization(tuple(Equation(eq.residual, _describe(eq)) for eq in reduced.init.equations),
                                      jacobian(init_rows, columns) if init_rows else None, tuple(reduced.init.fixed)),
        homotopy=_homotopy(equations, init_rows, columns),
        indicators=tuple(Indicator(i.expression, i.description, i.location) for i in events.indicators),
        time_events=tuple(TimeEvent(e.instant, e.interval, e.description, e.location) for e in events.time_events),
        whens=tuple(_branch(b, reduced, {v.name for v in params + discrete}) for b in events.branches),
        asserts=tuple(_asserts(reduced, params + discrete)),
        consistent_linear=_constant_in_solved(residuals, {i for _, i in layout.derivative_index.items()}, known),
        parameter_jacobian=parameter_jacobian([eq.residual for eq in equations], params),
        init_parameter_jacobian=parameter_jacobian(init_rows, params) if init_rows else None,
        structural=tuple(sorted(reduced.flat.structural.items())),
        functions=tuple(reduced.flat.functions.values()),
        calls=tuple(KeptCall(key, c.function, tuple(map(tuple, c.input_shapes)), tuple(map(tuple, c.output_shapes)))
                    for key, c in reduced.flat.function_calls.items()),
        delays=tuple(_delays(reduced)),
    )


def _branch(branch, reduced, in_p: set) -> WhenBranch:
    mapping = alias_mapping(reduced) if any(a.kind == "terminate" for a in branch.actions) else {}
    actions = tuple(Action(a.kind, _action_target(a, reduced, in_p) if a.kind != "terminate" else "",
                           None if a.value is None else se.sympify(a.value), str(a.message),
                           str(a.span) if a.span is not None else "", message_parts(a.message, mapping))
                    for a in branch.actions)
    return WhenBranch(branch.clause, branch.condition, actions, branch.location)


def message_parts(message, mapping) -> tuple:
    """The parts of a message that formats values at run time (`symbolic.Text`), the eliminated
    variables of its values replaced by `mapping`; () for a plain string."""
    if not isinstance(message, symbolic.Text):
        return ()
    return tuple(part if isinstance(part, str) else
                 Formatted(substitute(se.sympify(part[0]), mapping),
                           tuple((k, v if isinstance(v, str) else se.sympify(v)) for k, v in part[1]))
                 for part in message.parts)


def _delays(reduced):
    mapping = alias_mapping(reduced) if reduced.flat.delays else {}
    for d in reduced.flat.delays:
        yield Delay(substitute(se.sympify(d.expression), mapping), se.sympify(d.delay), se.sympify(d.max_delay))


def _action_target(action, reduced, in_p: set) -> str:
    """The flat name an action writes (through a `+` alias): a state for reinit, a discrete
    variable for an assignment; anything else is a located error."""
    name = action.target
    alias = reduced.aliases.get(name)
    if alias is not None and alias.target is not None and alias.sign == 1:
        name = alias.target
    if action.kind == "reinit":
        states = {s.name for s, d in zip(reduced.layout.y, reduced.layout.differential) if d}
        if name not in states:
            raise error("EC010", f"`reinit({action.target}, ...)` needs `{action.target}` to be a state, "
                                 "but index reduction made it algebraic", action.span)
    elif name not in in_p:
        raise error("EC011", f"`{action.target}` is assigned in a `when` clause but is not a discrete "
                             "variable", action.span)
    return name


def _describe(eq) -> str:
    text = eq.text or symbolic.to_modelica(eq.residual)
    return f"{text}  ({eq.span})" if eq.span is not None else text


def _columns(layout) -> tuple:
    """symbol -> y column, symbol -> y' column (a state's derivative symbol is y', see `_state_links`)."""
    y_columns = {}
    for j, symbol in enumerate(layout.y):
        y_columns[_as_state(symbol) if symbol in layout.derivative_index else symbol] = j
    return y_columns, dict(layout.derivative_index)


def _as_state(symbol):
    """The symbol of y_j for a state that is also the derivative of another state (`_state_links`)."""
    return se.Symbol(f"{symbol.name}#y")


def _state_links(layout) -> tuple:
    """One row per state that is the derivative of another state: y'_x - y_{der(x)} = 0.

    When der(der(x)) appears and neither derivative is a dummy, x and der(x) are both states:
    the symbol der(x) is y'_x (the equations read it there) and also a component y_j of its
    own, whose derivative is der(der(x)). Nothing else ties y_j to y'_x, so F would have one
    row fewer than y has components (a structurally singular Newton matrix); this row is that
    missing equation, the usual reduction to first order.
    """
    return tuple(Equation(symbol - _as_state(symbol), f"{symbol.name} is the derivative of a state")
                 for symbol in layout.y if symbol in layout.derivative_index)


def jacobian(residuals, columns, derivatives: dict | None = None) -> Jacobian:
    """dF/dy and dF/dy' of `residuals`: each incident symbol differentiated once (`symbolic.partials`),
    entries by row, then by symbol name. `derivatives` collects every (residual, symbol) ->
    derivative, zeros included."""
    y_columns, yp_columns = columns
    entries = {"y": ([], [], []), "yp": ([], [], [])}
    for i, residual in enumerate(residuals):
        incident = []
        for symbol in sorted(residual.free_symbols, key=lambda s: s.name):
            if symbol in y_columns:
                incident.append(("y", y_columns[symbol], symbol))
            elif symbol in yp_columns:
                incident.append(("yp", yp_columns[symbol], symbol))
        for (kind, j, symbol), value in zip(incident, symbolic.partials(residual, [s for _, _, s in incident])):
            if derivatives is not None:
                derivatives[residual, symbol] = value
            if value == 0:
                continue
            rows, cols, values = entries[kind]
            rows.append(i)
            cols.append(j)
            values.append(value)
    (ry, cy, vy), (rp, cp, vp) = entries["y"], entries["yp"]
    return Jacobian(tuple(ry), tuple(cy), tuple(vy), tuple(rp), tuple(cp), tuple(vp))


def parameter_jacobian(residuals, params) -> ParameterJacobian:
    """dF/dp of `residuals` by the (non-discrete) parameters `params`, entries by row, then by name."""
    columns = {symbolic.var(v.name): k for k, v in enumerate(params) if v.variability != Variability.DISCRETE}
    rows, cols, values = [], [], []
    for i, residual in enumerate(residuals):
        incident = sorted((s for s in residual.free_symbols if s in columns), key=lambda s: s.name)
        for symbol, value in zip(incident, symbolic.partials(residual, incident)):
            if value != 0:
                rows.append(i)
                cols.append(columns[symbol])
                values.append(value)
    return ParameterJacobian(tuple(rows), tuple(cols), tuple(values))


def _unknowns(reduced, defaults) -> tuple:
    result = []
    for symbol, differential in zip(reduced.layout.y, reduced.layout.differential):
        variable = reduced.variables.get(symbol.name)
        start = variable.start if variable is not None and variable.start is not None else 0
        nominal = evaluate(variable.nominal, defaults, 1.0) if variable is not None else 1.0
        result.append(Unknown(symbol.name, bool(differential), se.sympify(start), abs(nominal) if nominal else 1.0))
    return tuple(result)


def _parameters(params, defaults) -> tuple:
    result = []
    for variable in params:
        bound = isinstance(variable.binding, se.Basic) and (
            variable.binding.free_symbols or symbolic.has_kept_call(variable.binding))
        binding = variable.binding if bound else None
        value = defaults.get(symbolic.var(variable.name), float("nan"))
        if value != value:
            value = evaluate(variable.start, defaults, 0.0)
        result.append(Parameter(variable.name, float(value), binding))
    return tuple(result)


def _blocks(reduced):
    """The BLT blocks left after the closed-form assignments, each typed, torn ones with their tearing."""
    from .structure.analyze import _linear_block, system_matching

    layout = reduced.layout
    solve_for = layout.solved_symbols()
    n_algebraic = len(layout.algebraics)
    y_index = {s: i for i, s in enumerate(layout.y)}
    graph = None
    for block in reduced.blocks:
        unknowns = tuple(("y", y_index[solve_for[v]]) if v < n_algebraic
                         else ("yp", layout.derivative_index[solve_for[v]]) for v in block.vars)
        if len(block.eqs) == 1 or _linear_block(block, reduced.equations, solve_for):
            kind = "linear" if _linear_block(block, reduced.equations, solve_for) else "nonlinear"
            yield Block(kind, tuple(block.eqs), unknowns)
            continue
        if graph is None:
            graph, _ = system_matching(reduced.equations, layout)
        torn = tearing.tear(graph, block)
        position = {v: k for k, v in enumerate(block.vars)}
        yield Block("torn", tuple(block.eqs), unknowns, tuple(position[v] for v in torn.tearing_vars),
                    tuple(torn.residual_eqs), tuple((e, position[v]) for e, v in torn.causal))


def _assignments(reduced):
    for solved in reduced.explicit:
        yield Assignment(solved.symbol.name, solved.value, _describe(solved.equation))


def _outputs(reduced):
    """(name, expression) of every flat unknown not in y, in declaration order (so results show every name)."""
    in_y = {s.name for s in reduced.layout.y}
    for variable in reduced.flat.variables.values():
        if variable.variability in (Variability.PARAMETER, Variability.CONSTANT) or variable.name in in_y:
            continue
        alias = reduced.aliases.get(variable.name)
        if alias is not None:
            yield Output(variable.name, alias.expression())
        elif variable.top_level and variable.causality == "input":
            yield Output(variable.name, symbolic.var(variable.name))


def _state_sets(layout):
    y_index = {s: i for i, s in enumerate(layout.y)}
    for spec in layout.state_sets:
        yield StateSetIR(tuple((y_index[w], y_index[d]) for w, d in spec.pairs), spec.levels, spec.candidates,
                         spec.below, spec.rank, spec.dummies)


def _homotopy(equations, init_rows, columns) -> Homotopy | None:
    residuals = [eq.residual for eq in equations]
    main, init = (any(symbolic.has_homotopy(r) for r in rows) for rows in (residuals, init_rows))
    if not (main or init):
        return None
    simplified = tuple(Equation(symbolic.homotopy_simplified(eq.residual), eq.description)
                       for eq in equations) if main else None
    simplified_init = tuple(Equation(symbolic.homotopy_simplified(r)) for r in init_rows) if init else None
    return Homotopy(simplified, jacobian([eq.residual for eq in simplified], columns) if main else None,
                    simplified_init, jacobian([eq.residual for eq in simplified_init], columns) if init else None)


def _asserts(reduced, known_variables):
    """The asserts that stop a run (a `warning` level does not), over the unknowns left; checked on
    the solution after the initialization, so initial() and terminal() are false in them. Then the
    domain guards of the compiler whose symbols all have a place in the system."""
    asserts, guards = [a for a in reduced.flat.asserts if a.level != "warning"], domain_guards(reduced.flat)
    mapping = alias_mapping(reduced) if asserts or guards else {}
    after = {symbolic.function("initial")(): se.Integer(0), symbolic.function("terminal")(): se.Integer(0)}
    for a in asserts:
        yield Assert(substitute(a.condition, mapping).xreplace(after), str(a.message),
                     str(a.span) if a.span else "", text=message_parts(a.message, mapping))
    places = {"time", *(s.name for s in reduced.layout.y), *(s.name for s in reduced.layout.derivative_index),
              *(v.name for v in known_variables), *(v.name for v in reduced.flat.inputs())}

    def has_place(name: str) -> bool:
        return name in places or (name.startswith("pre(") and name[4:-1] in places)

    for guard, value in guard_asserts(guards, mapping, has_place):
        yield Assert(value, guard.message, guard.location, guard.kind)


def _constant_in_solved(jac: Jacobian, differential: set, known: set) -> bool:
    """Whether F is linear in (y' of the states, algebraic y) with a matrix of parameters only:
    then one Newton step from any point solves F = 0 for them (`runtime.projection`)."""
    entries = [e for c, e in zip(jac.y_cols, jac.y_values) if c not in differential] + \
        [e for c, e in zip(jac.yp_cols, jac.yp_values) if c in differential]
    return all(e.free_symbols <= known for e in entries)


# ---------------------------------------------------------------- JSON

def encode_expression(expr):
    """A symengine expression as a JSON tree: {"s": name} | {"i": int} | {"f": float} | {"q": [n, d]}
    | {"c": "pi"|"e"|"inf"|"-inf"|"nan"|"true"|"false"} | {"o": kind, "a": [...]} (a call adds "n": its name).
    Iterative post-order: user expressions can be deep."""
    if not isinstance(expr, se.Basic):
        expr = se.sympify(expr)
    stack = [(expr, False)]
    values: list = []
    while stack:
        node, expanded = stack.pop()
        if api.kind(node) in api.LEAVES:
            values.append(_encode_node(node, []))
            continue
        args = node.args
        if not expanded:
            stack.append((node, True))
            stack.extend((arg, False) for arg in reversed(args))
            continue
        encoded_args = values[len(values) - len(args):] if args else []
        del values[len(values) - len(args):]
        values.append(_encode_node(node, encoded_args))
    return values[0]


def _encode_node(node, args: list):
    kind = api.kind(node)
    if kind in (api.SYMBOL, api.DUMMY):
        return {"s": node.name}
    if kind == api.INTEGER:
        return {"i": int(node)}
    if kind == api.RATIONAL:
        num, den = node.get_num_den()
        return {"q": [int(num), int(den)]}
    if kind in (api.FLOAT, api.NUMBER):
        return {"f": float(node)}
    constants = {api.PI: "pi", api.E: "e", api.INFINITY: "inf", api.NEGATIVE_INFINITY: "-inf", api.NAN: "nan",
                 api.TRUE: "true", api.FALSE: "false"}
    if kind in constants:
        return {"c": constants[kind]}
    encoded = {"o": kind, "a": args}
    if kind == api.CALL:
        encoded["n"] = node.get_name()
    return encoded


_CONSTANTS = {"pi": se.pi, "e": se.E, "inf": se.oo, "-inf": -se.oo, "nan": se.nan, "true": se.true,
              "false": se.false}
_OPERATORS = {
    api.ADD: lambda a: se.Add(*a), api.MUL: lambda a: se.Mul(*a), api.POW: lambda a: se.Pow(*a),
    api.PIECEWISE: lambda a: se.Piecewise(*zip(a[0::2], a[1::2])),
    api.LT: lambda a: se.Lt(*a), api.LE: lambda a: se.Le(*a), api.EQ: lambda a: se.Eq(*a),
    api.NE: lambda a: se.Ne(*a), api.AND: lambda a: se.And(*a), api.OR: lambda a: se.Or(*a),
    api.NOT: lambda a: se.Not(*a),
}


def decode_expression(tree):
    """The symengine expression of a tree written by `encode_expression` (iterative)."""
    stack = [(tree, False)]
    values: list = []
    while stack:
        node, expanded = stack.pop()
        if "o" not in node:
            values.append(_decode_leaf(node))
            continue
        if not expanded:
            stack.append((node, True))
            stack.extend((arg, False) for arg in reversed(node["a"]))
            continue
        n_args = len(node["a"])
        args = values[len(values) - n_args:] if n_args else []
        del values[len(values) - n_args:]
        values.append(_decode_operator(node, args))
    return values[0]


def _decode_leaf(node):
    if "s" in node:
        return se.Symbol(node["s"])
    if "i" in node:
        return se.Integer(node["i"])
    if "f" in node:
        return se.Float(node["f"])
    if "q" in node:
        return se.Rational(*node["q"])
    return _CONSTANTS[node["c"]]


def _decode_operator(node, args):
    kind = node["o"]
    if kind == api.CALL:
        return symbolic.function(node["n"])(*args)
    if kind in _OPERATORS:
        return _OPERATORS[kind](args)
    return api.MATH_FUNCTIONS[kind](*args)


_EXPRESSIONS = {"Unknown": {"start"}, "Parameter": {"binding"}, "HeldRelation": {"expression"},
                "Equation": {"residual"}, "Assignment": {"value"}, "Assert": {"condition"},
                "Indicator": {"expression"}, "TimeEvent": {"instant", "interval"}, "Action": {"value"},
                "WhenBranch": {"condition"}, "Output": {"value"}, "Formatted": {"value"},
                "Delay": {"expression", "delay", "max_delay"}}
"""Per IR class: its fields that hold one expression (or None)."""
_EXPRESSION_TUPLES = {"y_values", "yp_values", "values"}
_CLASSES = {cls.__name__: cls for cls in (SolveIR, Unknown, Parameter, Discrete, HeldRelation, Input, Equation,
                                          Jacobian, ParameterJacobian, Block, Assignment, StateSetIR, Assert,
                                          Initialization, Homotopy, Indicator, TimeEvent, Action, WhenBranch,
                                          Output, Formatted, KeptCall, Delay, FlatFunction, FunctionVariable, Span)}
_CLASSES.update({f"ast.{name}": cls for name, cls in vars(ast).items()
                 if isinstance(cls, type) and issubclass(cls, ast.Node)})  # the statements of `functions`
_TYPE_NAMES = {cls: name for name, cls in _CLASSES.items()}


def _encode(value):
    """Dataclasses as {"type": name, field: ...}; expressions as trees; tuples as lists."""
    if is_dataclass(value):
        name = _TYPE_NAMES[type(value)]
        out = {"type": name}
        for f in fields(value):
            item = getattr(value, f.name)
            if f.name in _EXPRESSIONS.get(name, ()) and item is not None:
                out[f.name] = encode_expression(item)
            elif f.name in _EXPRESSION_TUPLES:
                out[f.name] = [encode_expression(e) for e in item]
            else:
                out[f.name] = _encode(item)
        return out
    if isinstance(value, (tuple, list)):
        return [_encode(v) for v in value]
    if isinstance(value, dict):
        return {k: _encode(v) for k, v in value.items()}
    if isinstance(value, se.Basic):
        return encode_expression(value)
    return value


def from_json(text: str) -> SolveIR:
    """The SolveIR written by `SolveIR.to_json` (refuses another schema version)."""
    data = json.loads(text)
    if data.get("schema_version") != SCHEMA_VERSION:
        raise ValueError(f"SolveIR schema version {data.get('schema_version')} (this compiler reads {SCHEMA_VERSION})")
    return _decode(data)


def _decode(value, name: str = ""):
    if isinstance(value, dict) and "type" in value and value["type"] in _CLASSES:
        cls = _CLASSES[value["type"]]
        kwargs = {}
        for f in fields(cls):
            if f.name not in value:
                continue
            item = value[f.name]
            if f.name in _EXPRESSIONS.get(value["type"], ()) and isinstance(item, dict):
                kwargs[f.name] = decode_expression(item)
            elif f.name in _EXPRESSION_TUPLES:
                kwargs[f.name] = tuple(decode_expression(e) for e in item)
            elif f.name == "experiment":
                kwargs[f.name] = dict(item)
            else:
                kwargs[f.name] = _decode(item, f.name)
        return cls(**kwargs)
    if isinstance(value, list):
        return tuple(_decode(v) for v in value)
    if isinstance(value, dict) and value and value.keys() <= _TREE_KEYS:  # an expression among other values
        return decode_expression(value)
    return value


_TREE_KEYS = {"o", "a", "n", "s", "i", "f", "q", "c"}
"""The keys of an expression tree (`encode_expression`)."""


# ---------------------------------------------------------------- pretty


def _pretty(ir: SolveIR) -> str:
    states = [u.name for u in ir.unknowns if u.differential]
    lines = [f"SolveIR {ir.model} (schema {ir.schema_version})",
             f"y: {len(ir.unknowns)} unknowns ({len(states)} differential: {', '.join(states[:12])}"
             f"{' ...' if len(states) > 12 else ''})",
             f"p: {len(ir.parameters)} parameters, {len(ir.discrete)} discrete, {len(ir.relations)} held relations; "
             f"u: {len(ir.inputs)} inputs",
             f"F: {len(ir.equations)} rows, {len(ir.jacobian.y_rows)} + {len(ir.jacobian.yp_rows)} Jacobian entries",
             f"dF/dp: {len(ir.parameter_jacobian.rows) if ir.parameter_jacobian else 0} entries; structural "
             f"parameters: {', '.join(name for name, _ in ir.structural) or 'none'}",
             f"assignments (closed form): {len(ir.assignments)}",
             f"blocks: {len(ir.blocks)}"]
    for number, block in enumerate(ir.blocks):
        if block.kind == "linear" and len(block.equations) == 1:
            continue
        extra = f", tearing {len(block.tearing)}" if block.kind == "torn" else ""
        lines.append(f"  block {number}: {block.kind}, {len(block.equations)} equations{extra}")
    for number, state_set in enumerate(ir.state_sets):
        names = [ir.unknowns[w].name for w, _ in state_set.pairs]
        lines.append(f"state set {number}: {len(state_set.pairs)} candidate pairs ({', '.join(names[:8])}"
                     f"{' ...' if len(names) > 8 else ''}), dummies per level {[len(r) for r in state_set.levels]}")
    lines.append(f"events: {len(ir.indicators)} indicators, {len(ir.time_events)} time events, "
                 f"{len(ir.whens)} when branches, {len(ir.asserts)} asserts")
    return "\n".join(lines)


