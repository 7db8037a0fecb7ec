"""`generate(structured) -> CompiledModel`: Python source for F, its Jacobians and the outputs.

The generated module is standalone (numpy plus `mphlang.runtime.system`);
`mph compile` writes it to disk and the API caches it, keyed by the
model's sources. Layout of the vectors the functions take:

- `y`, `yp`: the solver's unknowns and their derivatives (`Layout`),
- `p`: every parameter and constant, then the discrete variables;
  `param_update(p)` recomputes parameters bound to other parameters,
- `u`: the top-level inputs, `t`: time.

The Jacobian is exact: each incident symbol of each residual is
differentiated symbolically; common subexpressions of all entries are
shared (symengine `cse`). Values come in the order of fixed sparsity
patterns, so the solver builds its sparse matrices without searching.

Expressions of one shape (one source equation over a component array or a
`for` loop) are evaluated by one numpy statement over slices or index
arrays (`vectorize.py`); the rest stays scalar Python with shared
subexpressions, reading only the elements it uses.
"""

from __future__ import annotations

import gc
import hashlib
import json
import linecache
from contextlib import contextmanager
from dataclasses import dataclass, field, replace

import numpy as np
import symengine as se

from ..lang.diagnostics import error
from . import symbolic
from . import symengine_api as api
from .flat import Variability
from .parameters import dependency_order, evaluate, parameter_values
from .eventcode import event_source
from .events import plan_events, relation_descriptions
from .pycode import PRELUDE, Printer, UnsupportedExpression
from .vectorize import ARRAYS_LINE, GatheredLeaves, IndexTable, group_by_shape, group_statement, needs_errstate
from .structure.explicit import eliminate_explicit
from .structure.structured import StructuredDAE


@dataclass
class CompiledModel:
    """A generated model: its source, the DAESystem built from it, and what it came from."""

    source: str
    """The generated Python module."""
    system: object
    """`runtime.system.DAESystem`."""
    structured: StructuredDAE | None = None
    """The structure stage's system (reports, state selection)."""
    timings: dict[str, float] = field(default_factory=dict)
    generated: StructuredDAE | None = None
    """The system the code computes: `structured` without its closed-form algebraics."""


@dataclass(frozen=True)
class _Plan:
    """Where every symbol lives in the generated code."""

    y: list
    yp_of: dict
    """Derivative symbol -> index into yp."""
    params: list
    """FlatVariables in p order (parameters and constants in dependency order, then discrete)."""
    inputs: list
    names: dict[str, str]
    y_columns: dict = field(default_factory=dict)
    """Symbol -> column of dF/dy (`_state_links`: not the symbol of a state that is also a y')."""
    links: tuple = ()
    """Residual rows appended to F: y'_x - y_{der(x)} for each state der(x) (`_state_links`)."""

    def code(self, name: str) -> str:
        if name in self.names:
            return self.names[name]
        if name.startswith("pre(") and name[4:-1] in self.names:
            return self.names[name[4:-1]]  # continuous time: pre(x) is x
        raise UnsupportedExpression(f"the symbol `{name}` has no place in the generated code")


def _plan(structured: StructuredDAE) -> _Plan:
    flat = structured.flat
    layout = structured.layout
    params = dependency_order(flat.parameters())
    params += [v for v in structured.variables.values() if v.variability == Variability.DISCRETE
               and v.name not in structured.aliases]
    inputs = flat.inputs()
    names = {"time": "t"}
    names.update({s.name: f"y[{i}]" for i, s in enumerate(layout.y)})
    names.update({s.name: f"yp[{i}]" for s, i in layout.derivative_index.items()})
    names.update({v.name: f"p[{k}]" for k, v in enumerate(params)})
    names.update({v.name: f"u[{k}]" for k, v in enumerate(inputs)})
    y_columns, links = _state_links(layout, names)
    return _Plan(list(layout.y), dict(layout.derivative_index), params, inputs, names, y_columns, links)


def _state_links(layout, names: dict[str, str]) -> tuple[dict, tuple]:
    """dF/dy columns, and one residual row per state that is the derivative of another state.

    When der(der(x)) appears and neither derivative is a dummy, x and der(x) are both states:
    the symbol der(x) is y'_x (the equations read it there) and also a component y_j of its
    own, whose derivative is der(der(x)). Nothing else ties y_j to y'_x, so F would have one
    row fewer than y has components (a structurally singular Newton matrix); the row
    y'_x - y_j = 0 is that missing equation, the usual reduction to first order.
    """
    y_columns, links = {}, []
    for j, symbol in enumerate(layout.y):
        if symbol not in layout.derivative_index:
            y_columns[symbol] = j
            continue
        as_state = se.Symbol(f"{symbol.name}#y")  # y_j; the symbol der(x) itself means y'_x
        names[as_state.name] = f"y[{j}]"
        y_columns[as_state] = j
        links.append(symbol - as_state)
    return y_columns, tuple(links)


def generate(structured: StructuredDAE, explicit: bool = True) -> CompiledModel:
    """Generate and load the code of `structured` (see module docstring).

    With `explicit`, algebraic unknowns solvable in closed form are first
    removed from the system and computed as outputs (`eliminate_explicit`).
    """
    with _cyclic_gc_paused():
        return _generate(structured, explicit)


@contextmanager
def _cyclic_gc_paused():
    """Python's cyclic garbage collector off for the duration (reference counting still frees).

    Generation allocates millions of short-lived objects (symengine wrappers, strings, tuples)
    and creates almost no cycles, yet each allocation burst triggered collections that walk the
    whole, growing heap: about 10% of code generation for the mass chain at N = 1000 (measured
    2026-12-12). The previous state is restored, also when generation fails.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()


def _generate(structured: StructuredDAE, explicit: bool) -> CompiledModel:
    full = structured
    structured = solver_system(structured, explicit)
    plan = _plan(structured)
    solved = {s.symbol: s.value for s in structured.explicit}
    events = plan_events(structured, {symbolic.var(v.name) for v in plan.params
                                      if v.variability != Variability.DISCRETE},
                         relation_descriptions(full, solved) if solved else None)
    offset = len(plan.params)
    printer = Printer(plan.code, frozen={rel: f"p[{offset + k}]" for k, rel in enumerate(events.frozen)})
    residuals = [eq.residual for eq in structured.equations] + list(plan.links)
    derivatives: dict = {}  # (residual, symbol) -> derivative, from the Jacobian for refine_start
    outputs = _outputs(structured, plan)  # every flat unknown not in y (aliases, closed-form algebraics)
    try:
        parts = [
            PRELUDE + "import json\n",
            _function("residual", residuals, printer),
            _jacobian_function("jacobian", residuals, plan, printer, derivatives=derivatives),
            _function("outputs", outputs[1], printer),
            _init_functions(structured, plan, printer),
            _simplified_functions(structured, plan, printer),
            _start_function(structured, plan, printer),
            _refine_function(structured, plan, printer, derivatives),
            _param_update_function(plan, printer),
            event_source(structured, plan, _function, events),
            _relation_values_function(events.frozen, plan),
            _metadata(structured, plan, len(events.frozen), outputs[0]),
            MAKE_SYSTEM,
        ]
    except (UnsupportedExpression, symbolic.NotDifferentiable) as exc:
        raise error("EC001", f"code generation failed: {exc}") from None
    source = "\n\n".join(parts)
    namespace = load_source(source, structured.flat.name)
    system = namespace["make_system"](source)
    system.reselect = reselector(lambda: full)
    return CompiledModel(source, system, full, generated=structured)


def _relation_values_function(frozen, plan: _Plan) -> str:
    """`relation_values(t, y, yp, p, u, initial=False)`: the values (1.0 or 0.0) of the held relations
    and `initial()` calls at a point; the runtime passes initial=True during the initialization."""
    calls = {r: "initial" for r in frozen if api.is_call(r)}  # printed `(initial > 0.5)`
    values = [r if r in calls else se.Piecewise((1.0, r), (0.0, True)) for r in frozen]
    source = _function("relation_values", values, Printer(plan.code, frozen=calls))
    return source.replace("def relation_values(t, y, yp, p, u):", "def relation_values(t, y, yp, p, u, initial=False):")


def reselector(get_structured):
    """The `DAESystem.reselect` callback: values by name -> the system with new dummies, or None.

    `get_structured()` gives the StructuredDAE the system was generated from
    (computed lazily for a model loaded from the code cache). Systems are
    cached per selection, so switching back and forth compiles each once.
    """
    from .structure.analyze import reselect

    systems: dict = {}

    def switch(values: dict):
        candidate = reselect(get_structured(), values)
        if candidate is None:
            return None
        key = tuple(s.name for s in candidate.layout.dummy_derivatives)
        if key not in systems:
            systems[key] = generate(candidate).system
        return systems[key]
    return switch


def solver_system(structured: StructuredDAE, explicit: bool = True) -> StructuredDAE:
    """The system the code computes: `structured` without its closed-form algebraics
    (`eliminate_explicit`, skipped without `explicit`), with only the state-selection groups the
    runtime monitors, whose rows and unknowns are kept as they are.

    Nothing in those rows is substituted, so the run-time test of a choice (the conditioning
    of d rows / d candidates) reads the same matrix the structure stage chose from; with
    closed-form values substituted it would judge other, total derivatives and keep asking
    for a choice the structure stage does not change.
    """
    context = structured.selection_context
    unknown = _unknown_symbols(context)
    watched = [g for g in (structured.state_groups if context is not None else ())
               if not _constant_block(structured, g, context, unknown)]  # a linear constraint never degrades
    reduced = structured
    if explicit:
        rows = {row for g in watched for row in g.eqs}
        symbols = {context.space.symbols[v] for g in watched for v in g.candidates}
        symbols.update(s for row in rows for s in structured.equations[row].residual.free_symbols & unknown)
        reduced = eliminate_explicit(structured, rows, symbols)
    keys = {_group_key(g) for g in watched}
    return replace(reduced, state_groups=tuple(g for g in reduced.state_groups if _group_key(g) in keys))


def _group_key(group) -> tuple:
    """A group's identity across row renumbering."""
    return group.candidates, group.level, group.block


def _state_groups(structured: StructuredDAE) -> list[dict]:
    """Dummy-derivative groups as rows and (y or yp, index) columns, for run-time monitoring."""
    context = structured.selection_context
    if context is None:
        return []
    layout = structured.layout
    y_index = {s.name: i for i, s in enumerate(layout.y)}
    yp_index = {s.name: i for s, i in layout.derivative_index.items()}
    groups = []
    for group in structured.state_groups:  # those `solver_system` keeps: every level can go singular
        names = [context.space.symbols[v].name for v in group.candidates]
        columns = [["yp", yp_index[n]] if n in yp_index else ["y", y_index[n]] for n in names]
        chosen = [k for k, v in enumerate(group.candidates) if v in group.chosen]
        groups.append({"rows": list(group.eqs), "columns": columns, "chosen": chosen})
    return groups


def _unknown_symbols(context) -> set:
    """The unknowns of the structure stage and time: what a constant block must not depend on."""
    return set(context.space.symbols) | {symbolic.TIME} if context is not None else set()


def _constant_block(structured: StructuredDAE, group, context, unknown: set) -> bool:
    """Whether d(group equations)/d(candidates) depends on parameters only (so it cannot degrade)."""
    for row in group.eqs:
        residual = structured.equations[row].residual
        for v in group.candidates:
            entry = symbolic.differentiate(residual, context.space.symbols[v])
            if entry.free_symbols & unknown or any(symbolic.is_der(s) for s in entry.free_symbols):
                return False
    return True


def load_source(source: str, model_name: str) -> dict:
    """Execute generated source (ours, never model text) under a linecache-registered filename."""
    digest = hashlib.sha1(source.encode()).hexdigest()[:12]
    filename = f"<mphlang:{model_name}:{digest}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    namespace: dict = {"__name__": f"mphlang_generated_{digest}"}
    exec(compile(source, filename, "exec"), namespace)  # noqa: S102 - generated from the checked AST only
    return namespace


def _body(exprs, printer: Printer) -> tuple[list[str], list[str]]:
    """Lines defining the common subexpressions, and the code of each reduced expression."""
    if not exprs:
        return [], []
    replacements, reduced = se.cse(list(exprs))
    local = {}

    def names(name: str) -> str:
        return local.get(name) or printer.names(name)

    inner = Printer(names, printer.calls, printer.frozen)
    lines = []
    for k, (symbol, value) in enumerate(replacements):
        lines.append(f"    _c{k} = {inner.print(value)}")
        local[symbol.name] = f"_c{k}"
    return lines, [inner.print(e) for e in reduced]


_UNPACK = "    y = y.tolist(); yp = yp.tolist(); p = p.tolist(); u = u.tolist()"


def _function(name: str, exprs, printer: Printer) -> str:
    """`def name(t, y, yp, p, u)` returning the values of `exprs` (numpy statements for large shape groups)."""
    exprs = list(exprs)
    table = IndexTable(f"_{name.upper()}_IX")
    body = _vector_body(exprs, "_out", printer, table)
    if body is None:
        lines, values = _body(exprs, printer)
        items = ",\n".join(f"        {v}" for v in values)
        body = [*lines, f"    return np.array([\n{items}\n    ], dtype=float)"] if values else ["    return np.zeros(0)"]
        return "\n".join([f"def {name}(t, y, yp, p, u):", _UNPACK, *_guarded(body, f"np.full({len(values)}, nan)")])
    body.append("    return _out")
    return "\n".join([*_table_lines(table), f"def {name}(t, y, yp, p, u):", ARRAYS_LINE,
                      *_guarded(body, f"np.full({len(exprs)}, nan)")])


def _table_lines(table: IndexTable) -> list[str]:
    return [table.source(), "", ""] if table.arrays or table.module_lines else []


def _vector_body(exprs, target: str, printer: Printer, table: IndexTable) -> list[str] | None:
    """Lines filling `target` with the values of `exprs`: one numpy statement per large shape group,
    then the other expressions as scalar code with shared subexpressions; None when nothing groups."""
    groups, scalar = group_by_shape(exprs, printer)
    if not groups:
        return None
    held_calls = [k for k in printer.frozen if not k.free_symbols]  # initial(): no symbols, yet it changes

    def is_constant(expr) -> bool:
        return not expr.free_symbols and not any(expr.has(call) for call in held_calls)
    constant = [g for g in groups if is_constant(exprs[g.positions[0]])]
    varying = [g for g in groups if not is_constant(exprs[g.positions[0]])]
    statements = [group_statement(group, target, table) for group in varying]
    if constant:  # written once into a module-level template: a copy is cheaper than refilling them
        template = f"{table.prefix}BASE"
        table.module_lines += [f"{template} = np.zeros({len(exprs)})",
                               *(group_statement(group, template, table) for group in constant)]
        lines = [f"    {target} = {template}.copy()"]
    else:
        lines = [f"    {target} = np.empty({len(exprs)})"]
    if needs_errstate(statements):  # numpy warns where scalar code raises; NaN/inf reach the solver
        lines += ["    with np.errstate(all='ignore'):", *(f"        {s}" for s in statements)]
    else:
        lines += [f"    {s}" for s in statements]
    if scalar:
        gathered = GatheredLeaves(printer)
        cse_lines, values = _body([exprs[k] for k in scalar], gathered.printer)
        lines += [*gathered.lines(table), *cse_lines]
        if len(scalar) == 1:
            lines.append(f"    {target}[{scalar[0]}] = {values[0]}")
        else:
            lines.append(f"    {target}{table.index(scalar)} = [{', '.join(values)}]")
    return lines


def _guarded(body: list[str], fallback: str) -> list[str]:
    """`body` inside try/except: a math domain error (x/0, sqrt(-1)) gives NaN, which the solvers reject."""
    return ["    try:", *("    " + line for line in body),
            "    except (ZeroDivisionError, ValueError, OverflowError):", f"        return {fallback}"]


def _jacobian_entries(residuals, rows_of, columns, derivatives: dict | None = None):
    """Per column map of `columns`: ((rows, cols) pattern, derivative expressions) of dF/d(the
    symbols it maps), entries by residual, then by symbol name. Each residual's incident symbols
    are differentiated in one `symbolic.partials` call; `derivatives` collects every
    (residual, symbol) -> derivative for later users (`_refine_function`)."""
    entries = [([], [], []) for _ in columns]
    for i, residual in enumerate(residuals):
        incident = []
        for symbol in sorted(residual.free_symbols, key=lambda s: s.name):
            for k, column in enumerate(columns):
                j = column(symbol)
                if j is not None:
                    incident.append((k, j, symbol))
                    break
        for (k, j, symbol), derivative in zip(incident, symbolic.partials(residual, [s for _, _, s in incident])):
            if derivatives is not None:
                derivatives[residual, symbol] = derivative
            if derivative == 0:
                continue
            rows, cols, exprs = entries[k]
            rows.append(rows_of(i))
            cols.append(j)
            exprs.append(derivative)
    return entries


def _jacobian_function(name: str, residuals, plan: _Plan, printer: Printer, row_offset: int = 0,
                       derivatives: dict | None = None) -> str:
    (ry, cy, ey), (rp, cp, ep) = _jacobian_entries(residuals, lambda i: i + row_offset,
                                                   (plan.y_columns.get, plan.yp_of.get), derivatives)
    table = IndexTable(f"_{name.upper()}_IX")
    body = _vector_body(ey + ep, "_v", printer, table)
    if body is None:
        lines, values = _body(ey + ep, printer)
        split = len(ey)
        body = [*lines, f"    return np.array([{', '.join(values[:split])}], dtype=float), "
                        f"np.array([{', '.join(values[split:])}], dtype=float)"]
        unpack = _UNPACK
    else:
        body.append(f"    return _v[:{len(ey)}], _v[{len(ey)}:]")
        unpack = ARRAYS_LINE
    return "\n".join([
        *_table_lines(table),
        f"{name.upper()}_Y_PATTERN = {_json_literal([ry, cy])}",
        f"{name.upper()}_YP_PATTERN = {_json_literal([rp, cp])}",
        f"{name.upper()}_CONSTANT_IN_SOLVED = {_constant_in_solved(cy, ey, cp, ep, plan)}",
        "",
        "",
        f"def {name}(t, y, yp, p, u):",
        unpack,
        *_guarded(body, f"np.full({len(ey)}, nan), np.full({len(ep)}, nan)"),
    ])


def _constant_in_solved(cy, ey, cp, ep, plan: _Plan) -> bool:
    """Whether F is linear in (y' of the states, algebraic y) with a matrix of parameters only:
    then one Newton step from any point solves F = 0 for them (`runtime.projection`)."""
    known = {symbolic.var(v.name) for v in plan.params if v.variability != Variability.DISCRETE}
    differential = set(plan.yp_of.values())
    entries = [e for c, e in zip(cy, ey) if c not in differential] + \
        [e for c, e in zip(cp, ep) if c in differential]
    return all(e.free_symbols <= known for e in entries)


def _json_literal(data) -> str:
    """Code reading `data` from one JSON string: compiling a string is much faster than list displays."""
    return f"json.loads({json.dumps(data, separators=(',', ':'))!r})"


def _outputs(structured: StructuredDAE, plan: _Plan) -> tuple[list[str], list]:
    """Names and expressions of the outputs, in declaration order: every flat unknown not in y
    (aliases, closed-form algebraics), so results show every name."""
    in_y = {s.name for s in plan.y}
    names, exprs = [], []
    for variable in structured.flat.variables.values():
        if variable.variability in (Variability.PARAMETER, Variability.CONSTANT) or variable.name in in_y:
            continue
        alias = structured.aliases.get(variable.name)
        if alias is not None:
            names.append(variable.name)
            exprs.append(alias.expression())
        elif variable.top_level and variable.causality == "input":
            names.append(variable.name)
            exprs.append(symbolic.var(variable.name))
    return names, exprs


def _init_functions(structured: StructuredDAE, plan: _Plan, printer: Printer) -> str:
    residuals = [eq.residual for eq in structured.init.equations]
    if not residuals:
        return "init_residual = None\ninit_jacobian = None\nINIT_JACOBIAN_Y_PATTERN = INIT_JACOBIAN_YP_PATTERN = None"
    return _function("init_residual", residuals, printer) + "\n\n\n" + \
        _jacobian_function("init_jacobian", residuals, plan, printer)


def _simplified_functions(structured: StructuredDAE, plan: _Plan, printer: Printer) -> str:
    """`simplified_residual`/`simplified_jacobian` and `simplified_init_*`: F and the initial
    equations with every `homotopy(actual, simplified)` replaced by `simplified`, same layout.

    Consistent initialization starts its continuation s*F_actual + (1 - s)*F_simplified
    from the solution of these (Modelica §3.7.4.4). Without homotopy they are None, and a
    group of equations without homotopy shares the actual functions; so a model without
    homotopy pays one scan of its residuals for this.
    """
    residuals = [eq.residual for eq in structured.equations] + list(plan.links)
    init = [eq.residual for eq in structured.init.equations]
    has_main, has_init = (any(symbolic.has_homotopy(r) for r in group) for group in (residuals, init))
    if not (has_main or has_init):
        return "simplified_residual = simplified_jacobian = None"
    return "\n\n\n".join([_simplified_group("", residuals, has_main, plan, printer),
                           _simplified_group("init_", init, has_init, plan, printer)])


def _simplified_group(prefix: str, residuals, has_homotopy: bool, plan: _Plan, printer: Printer) -> str:
    """`simplified_{prefix}residual` and `..._jacobian` with their patterns (aliases of the actual
    ones when `residuals` have no homotopy)."""
    name, upper = f"simplified_{prefix}", f"{prefix.upper()}JACOBIAN"
    if not has_homotopy:
        return (f"{name}residual, {name}jacobian = {prefix}residual, {prefix}jacobian\n"
                f"SIMPLIFIED_{upper}_Y_PATTERN = {upper}_Y_PATTERN\n"
                f"SIMPLIFIED_{upper}_YP_PATTERN = {upper}_YP_PATTERN")
    simplified = [symbolic.homotopy_simplified(r) for r in residuals]
    return _function(f"{name}residual", simplified, printer) + "\n\n\n" + \
        _jacobian_function(f"{name}jacobian", simplified, plan, printer)


def _start_function(structured: StructuredDAE, plan: _Plan, printer: Printer) -> str:
    """y0(p): start values of y (derivative unknowns and variables without start: 0)."""
    exprs = []
    for symbol in plan.y:
        variable = structured.variables.get(symbol.name)
        start = variable.start if variable is not None and variable.start is not None else 0
        exprs.append(se.sympify(start))
    lines, values = _body(exprs, printer)
    items = ", ".join(values)
    return "\n".join(["def start_values(p):", "    t = 0.0; y = yp = u = None; p = p.tolist()", *lines,
                      f"    return np.array([{items}], dtype=float)"])


def _refine_function(structured: StructuredDAE, plan: _Plan, printer: Printer, derivatives: dict | None = None) -> str:
    """refine_start(t, y, yp, p, u): better Newton guesses by one pass along the BLT.

    Each block of one equation that is linear in its variable (coefficient
    free of unknowns) is solved exactly, v := v - r/(dr/dv), in BLT order, so
    later guesses see earlier results (e.g. a gap computed before the
    capacitance that divides by it). Other blocks keep their start values.
    """
    solved = structured.layout.solved_symbols()
    unknowns = set(solved)  # built once: per block it made code generation quadratic in the size
    lines = ["def refine_start(t, y, yp, p, u):", _UNPACK, "    try:"]
    for block in structured.blocks:
        if len(block.eqs) != 1:
            continue
        residual = structured.equations[block.eqs[0]].residual
        symbol = solved[block.vars[0]]
        coefficient = (derivatives or {}).get((residual, symbol))
        if coefficient is None:
            coefficient = symbolic.differentiate(residual, symbol)
        if coefficient == 0 or not coefficient.free_symbols.isdisjoint(unknowns):
            continue
        target = plan.code(symbol.name)
        lines.append(f"        {target} = {target} - ({printer.print(residual)}) / ({printer.print(coefficient)})")
    if lines[-1] == "    try:":
        lines.append("        pass")
    lines += ["    except (ZeroDivisionError, ValueError, OverflowError):", "        pass",
              "    return np.array(y, dtype=float), np.array(yp, dtype=float)"]
    return "\n".join(lines)


def _param_update_function(plan: _Plan, printer: Printer) -> str:
    """p -> p with every parameter bound to other parameters recomputed, in dependency order."""
    lines = ["def param_update(p):", "    p = np.array(p, dtype=float); q = p.tolist()"]
    local = Printer(lambda name: plan.code(name).replace("p[", "q["), printer.calls)
    for k, variable in enumerate(plan.params):
        binding = variable.binding
        if isinstance(binding, se.Basic) and binding.free_symbols:
            lines.append(f"    q[{k}] = {local.print(binding)}")
    lines.append("    return np.array(q, dtype=float)")
    return "\n".join(lines)


def _metadata(structured: StructuredDAE, plan: _Plan, n_relations: int, output_names: list[str]) -> str:
    layout = structured.layout
    defaults = parameter_values(structured.flat)
    p0 = [defaults.get(symbolic.var(v.name), float("nan")) for v in plan.params]
    for k, v in enumerate(plan.params):
        if v.variability == Variability.DISCRETE or np.isnan(p0[k]):
            p0[k] = evaluate(v.start, defaults, 0.0)
    nominal = []
    for symbol in plan.y:
        variable = structured.variables.get(symbol.name)
        value = evaluate(variable.nominal, defaults, 1.0) if variable is not None else 1.0
        nominal.append(abs(value) if value else 1.0)
    meta = {
        "model": structured.flat.name,
        "names": [s.name for s in plan.y],
        "differential": list(layout.differential),
        "param_names": [v.name for v in plan.params],
        "p": p0 + [0.0] * n_relations,
        "nominal": nominal,
        "fixed": list(structured.init.fixed),
        "input_names": [v.name for v in plan.inputs],
        "output_names": output_names,
        "output_signals": [v.name for v in structured.flat.variables.values()
                           if v.top_level and v.causality == "output"],
        "input_defaults": [evaluate(v.start, defaults, 0.0) for v in plan.inputs],
        "experiment": dict(structured.flat.experiment),
        "state_groups": _state_groups(structured),
        "discrete": [sum(1 for v in plan.params if v.variability != Variability.DISCRETE), len(plan.params)],
        "relations": [len(plan.params), len(plan.params) + n_relations],
    }
    return f"METADATA = json.loads({json.dumps(meta)!r})"


MAKE_SYSTEM = '''\
def make_system(source=""):
    """The DAESystem of this model."""
    from dataclasses import replace

    try:
        from mphlang.runtime.system import AssertInfo, DAESystem, EventIndicator, SparsityPattern
    except ImportError:  # a standalone copy written by `mph compile`
        from mphlang_runtime.system import AssertInfo, DAESystem, EventIndicator, SparsityPattern
    meta = METADATA
    n = len(meta["names"])

    def pattern(rc, rows):
        return SparsityPattern(np.array(rc[0], dtype=np.int64), np.array(rc[1], dtype=np.int64), (rows, n))

    fixed = np.zeros(n, dtype=bool)
    fixed[meta["fixed"]] = True
    p = param_update(np.array(meta["p"], dtype=float))
    n_init = 0 if init_residual is None else len(init_residual(
        0.0, np.zeros(n), np.zeros(n), p, np.array(meta["input_defaults"], dtype=float)))
    system = DAESystem(
        consistent_linear=JACOBIAN_CONSTANT_IN_SOLVED,
        names=list(meta["names"]), differential=np.array(meta["differential"], dtype=bool),
        residual=residual, jacobian=jacobian,
        jac_y_pattern=pattern(JACOBIAN_Y_PATTERN, n), jac_yp_pattern=pattern(JACOBIAN_YP_PATTERN, n),
        y0=start_values(p), yp0=np.zeros(n), fixed=fixed,
        param_names=list(meta["param_names"]), p=p, nominal=np.array(meta["nominal"], dtype=float),
        input_names=list(meta["input_names"]),
        input_defaults=np.array(meta["input_defaults"], dtype=float),
        output_names=list(meta["output_names"]), outputs=outputs, output_signals=list(meta["output_signals"]),
        init_residual=init_residual, init_jacobian=init_jacobian,
        init_y_pattern=None if init_residual is None else pattern(INIT_JACOBIAN_Y_PATTERN, n_init),
        init_yp_pattern=None if init_residual is None else pattern(INIT_JACOBIAN_YP_PATTERN, n_init),
        param_update=param_update, start_values=start_values, refine_start=refine_start, source=source,
        experiment=dict(meta["experiment"]), state_groups=list(meta["state_groups"]),
        event_indicators=[EventIndicator(d, loc) for d, loc in INDICATOR_INFO],
        indicators=indicators if INDICATOR_INFO else None,
        asserts=[AssertInfo(*info) for info in ASSERT_INFO],
        assert_values=assert_values if ASSERT_INFO else None,
        when_conditions=when_conditions if WHEN_INFO else None, when_actions=list(WHEN_ACTIONS),
        when_info=list(WHEN_INFO), next_time_event=next_time_event, discrete=tuple(meta["discrete"]),
        relations=tuple(meta["relations"]), relation_values=relation_values,
    )
    if simplified_residual is not None:  # the model has homotopy(): its simplified system, same layout
        system.simplified = replace(
            system, residual=simplified_residual, jacobian=simplified_jacobian,
            jac_y_pattern=pattern(SIMPLIFIED_JACOBIAN_Y_PATTERN, n),
            jac_yp_pattern=pattern(SIMPLIFIED_JACOBIAN_YP_PATTERN, n),
            init_residual=simplified_init_residual, init_jacobian=simplified_init_jacobian,
            init_y_pattern=None if init_residual is None else pattern(SIMPLIFIED_INIT_JACOBIAN_Y_PATTERN, n_init),
            init_yp_pattern=None if init_residual is None else pattern(SIMPLIFIED_INIT_JACOBIAN_YP_PATTERN, n_init))
    return system
'''
"""Appended to every generated module: builds the DAESystem from the functions above."""
