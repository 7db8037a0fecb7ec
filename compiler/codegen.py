"""`generate(structured) -> CompiledModel`: the Python back end, a printer of the SolveIR.

`solveir.build` causalises the structure stage's system; this module prints
the SolveIR as a standalone Python module (numpy plus
`mphlang.runtime.system`); `mph compile` writes it to disk and the API
caches it, keyed by the model's sources. Layout of the vectors the
functions take (the IR's typed vectors, as the Python realisation packs them):

- `y`, `yp`: the solver's unknowns and their derivatives,
- `p`: the parameters and constants, then the discrete variables, then the
  held relations (one array: the runtime writes the last two at events);
  `param_update(p)` recomputes parameters bound to other parameters,
- `u`: the top-level inputs, `t`: time.

The Jacobian entries come from the IR (exact symbolic derivatives in fixed
patterns); common subexpressions of all entries are shared (symengine
`cse`). Expressions of one shape (one source equation over a component
array or a `for` loop) are evaluated by one numpy statement over slices or
index arrays (`vectorize.py`); the rest stays scalar Python with shared
subexpressions, reading only the elements it uses.
"""

from __future__ import annotations

import gc
import json
from contextlib import contextmanager
from dataclasses import dataclass

import symengine as se

from ..lang.diagnostics import error
from . import solveir, symbolic
from . import symengine_api as api
from .compiled import CompiledModel, load_source
from .delaygen import delay_calls, delay_source
from .eventcode import event_source
from .funcgen import function_source
from .pycode import PRELUDE, Printer, UnsupportedExpression
from .vectorize import ARRAYS_LINE, GatheredLeaves, IndexTable, group_by_shape, group_statement, needs_errstate
from .structure.explicit import solver_system
from .structure.structured import StructuredDAE


@dataclass(frozen=True)
class Names:
    """Where every name of the IR lives in the generated code (flat name -> `y[3]`, `p[12]`, ...)."""

    code_of: dict

    def __call__(self, name: str) -> str:
        code = self.code_of.get(name)
        if code is not None:
            return code
        if name.startswith("pre(") and name[4:-1] in self.code_of:
            return self.code_of[name[4:-1]]  # continuous time: pre(x) is x
        raise UnsupportedExpression(f"the symbol `{name}` has no place in the generated code")


def names_of(ir: solveir.SolveIR) -> Names:
    """The code of every symbol: y, y', p (parameters, discrete), u, time, and the state links' y_j."""
    code = {"time": "t"}
    code.update({u.name: f"y[{i}]" for i, u in enumerate(ir.unknowns)})
    derivative_of = dict(ir.derivatives)
    code.update({name: f"yp[{i}]" for name, i in ir.derivatives})
    for j, unknown in enumerate(ir.unknowns):
        if unknown.name in derivative_of:  # a state that is the derivative of another state
            code[f"{unknown.name}#y"] = f"y[{j}]"
    for k, name in enumerate([q.name for q in ir.parameters] + [d.name for d in ir.discrete]):
        code[name] = f"p[{k}]"
    code.update({v.name: f"u[{k}]" for k, v in enumerate(ir.inputs)})
    return Names(code)


def relation_offset(ir: solveir.SolveIR) -> int:
    """Index in p of the first held relation (after the parameters and the discrete variables)."""
    return len(ir.parameters) + len(ir.discrete)


def generate(structured: StructuredDAE, explicit: bool = True) -> CompiledModel:
    """Generate and load the code of `structured` (see module docstring).

    With `explicit`, algebraic unknowns solvable in closed form are first
    removed from the system and computed as outputs (`eliminate_explicit`).
    """
    with _cyclic_gc_paused():
        reduced = solver_system(structured, explicit)
        ir = solveir.build_reduced(reduced, structured)
        source = print_python(ir)
        namespace = load_source(source, structured.flat.name)
        system = namespace["make_system"](source)
        return CompiledModel(source, system, structured, generated=reduced, ir=ir)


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


def print_python(ir: solveir.SolveIR) -> str:
    """The generated module of `ir` (see module docstring)."""
    names = names_of(ir)
    offset = relation_offset(ir)
    functions, calls = function_source(ir.functions, ir.calls)
    calls.update(delay_calls(ir))
    printer = Printer(names, calls, frozen={r.expression: f"p[{offset + k}]" for k, r in enumerate(ir.relations)})
    try:
        parts = [
            PRELUDE + "import json\n",
            functions,
            _function("residual", [eq.residual for eq in ir.equations], printer),
            _jacobian_function("jacobian", ir.jacobian, len(ir.unknowns), printer),
            _function("outputs", [output.value for output in ir.outputs], printer),
            _init_functions(ir, printer),
            _simplified_functions(ir, printer),
            _start_function(ir, printer),
            _refine_function(ir, printer),
            _param_update_function(ir, printer),
            _parameter_jacobian_source(ir, printer),
            event_source(ir, names, _function, calls),
            _relation_values_function(ir, names, calls),
            delay_source(ir, names, _function, printer),
            _metadata(ir),
            MAKE_SYSTEM,
        ]
    except (UnsupportedExpression, symbolic.NotDifferentiable) as exc:
        raise error("EC001", f"code generation failed: {exc}") from None
    return "\n\n".join(parts)


def _relation_values_function(ir: solveir.SolveIR, names: Names, kept: dict) -> str:
    """`relation_values(t, y, yp, p, u, initial=False)`: the values (1.0 or 0.0) of the held relations
    and `initial()` calls at a point; the runtime passes initial=True during the initialization.
    `kept`: the printer's calls of kept functions (`funcgen.function_source`)."""
    frozen = [r.expression for r in ir.relations]
    calls = {r: "initial" for r in frozen if api.is_call(r, "initial")}  # printed `(initial > 0.5)`
    values = [r if r in calls else se.Piecewise((1.0, r), (0.0, True)) for r in frozen]
    source = _function("relation_values", values, Printer(names, kept, frozen=calls))
    return source.replace("def relation_values(t, y, yp, p, u):", "def relation_values(t, y, yp, p, u, initial=False):")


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


def _jacobian_function(name: str, jac: solveir.Jacobian, n: int, printer: Printer) -> str:
    ey, ep = list(jac.y_values), list(jac.yp_values)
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
        f"{name.upper()}_Y_PATTERN = {_json_literal([list(jac.y_rows), list(jac.y_cols)])}",
        f"{name.upper()}_YP_PATTERN = {_json_literal([list(jac.yp_rows), list(jac.yp_cols)])}",
        "",
        "",
        f"def {name}(t, y, yp, p, u):",
        unpack,
        *_guarded(body, f"np.full({len(ey)}, nan), np.full({len(ep)}, nan)"),
    ])


def _parameter_jacobian_source(ir: solveir.SolveIR, printer: Printer) -> str:
    """`param_jacobian` and `init_param_jacobian`: the IR's dF/dp and d(initial equations)/dp.

    Values come in the order of PARAM_JACOBIAN_PATTERN = [rows, columns] (columns index p) like
    the other Jacobians; `make_system` puts both into `DAESystem.jac_p`.
    """
    empty = solveir.ParameterJacobian((), (), ())
    parts = []
    for name, jac in (("param_jacobian", ir.parameter_jacobian or empty),
                      ("init_param_jacobian", ir.init_parameter_jacobian or empty)):
        exprs = list(jac.values)
        table = IndexTable(f"_{name.upper()}_IX")
        body = _vector_body(exprs, "_v", printer, table) if exprs else None
        if body is None:
            lines, values = _body(exprs, printer)
            body, unpack = [*lines, f"    return np.array([{', '.join(values)}], dtype=float)"], _UNPACK
        else:
            body, unpack = [*body, "    return _v"], ARRAYS_LINE
        parts += [*_table_lines(table), f"{name.upper()}_PATTERN = {_json_literal([list(jac.rows), list(jac.cols)])}",
                  "", "", f"def {name}(t, y, yp, p, u):", unpack,
                  *_guarded(body, f"np.full({len(exprs)}, nan)"), "", ""]
    return "\n".join(parts).rstrip()


def _json_literal(data) -> str:
    """Code reading `data` from one JSON string: compiling a string is much faster than list displays."""
    return f"json.loads({json.dumps(data, separators=(',', ':'))!r})"


def _init_functions(ir: solveir.SolveIR, printer: Printer) -> str:
    init = ir.initialization
    if not init.equations:
        return "init_residual = None\ninit_jacobian = None\nINIT_JACOBIAN_Y_PATTERN = INIT_JACOBIAN_YP_PATTERN = None"
    return _function("init_residual", [eq.residual for eq in init.equations], printer) + "\n\n\n" + \
        _jacobian_function("init_jacobian", init.jacobian, len(ir.unknowns), printer)


def _simplified_functions(ir: solveir.SolveIR, printer: Printer) -> str:
    """`simplified_residual`/`simplified_jacobian` and `simplified_init_*`: the IR's homotopy start
    system, same layout; a part without homotopy shares the actual functions.

    Consistent initialization starts its continuation s*F_actual + (1 - s)*F_simplified
    from the solution of these (Modelica §3.7.4.4). Without homotopy they are None.
    """
    homotopy = ir.homotopy
    if homotopy is None:
        return "simplified_residual = simplified_jacobian = None"
    return "\n\n\n".join([_simplified_group("", homotopy.equations, homotopy.jacobian, ir, printer),
                           _simplified_group("init_", homotopy.init_equations, homotopy.init_jacobian, ir, printer)])


def _simplified_group(prefix: str, equations, jac, ir: solveir.SolveIR, printer: Printer) -> str:
    """`simplified_{prefix}residual` and `..._jacobian` with their patterns (aliases of the actual
    ones when the part has no homotopy: `equations` is None)."""
    name, upper = f"simplified_{prefix}", f"{prefix.upper()}JACOBIAN"
    if equations is None:
        return (f"{name}residual, {name}jacobian = {prefix}residual, {prefix}jacobian\n"
                f"SIMPLIFIED_{upper}_Y_PATTERN = {upper}_Y_PATTERN\n"
                f"SIMPLIFIED_{upper}_YP_PATTERN = {upper}_YP_PATTERN")
    return _function(f"{name}residual", [eq.residual for eq in equations], printer) + "\n\n\n" + \
        _jacobian_function(f"{name}jacobian", jac, len(ir.unknowns), printer)


def _start_function(ir: solveir.SolveIR, printer: Printer) -> str:
    """y0(p): start values of y (derivative unknowns and variables without start: 0)."""
    lines, values = _body([u.start for u in ir.unknowns], printer)
    items = ", ".join(values)
    return "\n".join(["def _start_values(p):", "    t = 0.0; y = yp = u = None; p = p.tolist()", *lines,
                      f"    return np.array([{items}], dtype=float)", "", "",
                      "def start_values(p):",
                      "    try:",
                      "        return _start_values(p)",
                      "    except (ArithmeticError, ValueError):  # 1/p with p = 0: no start values, not a crash",
                      f"        return np.full({len(ir.unknowns)}, nan)"])


def _refine_function(ir: solveir.SolveIR, printer: Printer) -> str:
    """refine_start(t, y, yp, p, u): better Newton guesses by one pass along the blocks.

    Each block of one equation that is linear in its unknown (coefficient
    free of unknowns) is solved exactly, v := v - r/(dr/dv), in block order,
    so later guesses see earlier results (e.g. a gap computed before the
    capacitance that divides by it). Other blocks keep their start values.
    """
    entries = _entries_by_position(ir.jacobian)
    unknowns = {u.name for u in ir.unknowns} | {name for name, _ in ir.derivatives}
    lines = ["def refine_start(t, y, yp, p, u):", _UNPACK, "    try:"]
    for block in ir.blocks:
        if len(block.equations) != 1:
            continue
        row, (kind, column) = block.equations[0], block.unknowns[0]
        coefficient = entries.get((row, kind, column))
        if coefficient is None or any(s.name in unknowns or s.name.endswith("#y") for s in coefficient.free_symbols):
            continue
        target = f"{kind}[{column}]"
        residual = ir.equations[row].residual
        lines.append(f"        {target} = {target} - ({printer.print(residual)}) / ({printer.print(coefficient)})")
    if lines[-1] == "    try:":
        lines.append("        pass")
    lines += ["    except (ZeroDivisionError, ValueError, OverflowError):", "        pass",
              "    return np.array(y, dtype=float), np.array(yp, dtype=float)"]
    return "\n".join(lines)


def _entries_by_position(jac: solveir.Jacobian) -> dict:
    """(row, "y" | "yp", column) -> derivative expression."""
    entries = {(r, "y", c): v for r, c, v in zip(jac.y_rows, jac.y_cols, jac.y_values)}
    entries.update({(r, "yp", c): v for r, c, v in zip(jac.yp_rows, jac.yp_cols, jac.yp_values)})
    return entries


def _param_update_function(ir: solveir.SolveIR, printer: Printer) -> str:
    """p -> p with every parameter bound to other parameters recomputed, in dependency order."""
    lines = ["def param_update(p):", "    p = np.array(p, dtype=float); q = p.tolist()"]
    local = Printer(lambda name: printer.names(name).replace("p[", "q["), printer.calls)
    for k, parameter in enumerate(ir.parameters):
        if parameter.binding is not None:
            lines.append(f"    q[{k}] = {local.print(parameter.binding)}")
    lines.append("    return np.array(q, dtype=float)")
    return "\n".join(lines)


def _metadata(ir: solveir.SolveIR) -> str:
    n_params = len(ir.parameters)
    meta = {
        "model": ir.model,
        "names": [u.name for u in ir.unknowns],
        "differential": [u.differential for u in ir.unknowns],
        "param_names": [q.name for q in ir.parameters] + [d.name for d in ir.discrete],
        "p": [q.value for q in ir.parameters] + [d.start for d in ir.discrete] + [0.0] * len(ir.relations),
        "nominal": [u.nominal for u in ir.unknowns],
        "fixed": list(ir.initialization.fixed),
        "input_names": [v.name for v in ir.inputs],
        "output_names": [output.name for output in ir.outputs],
        "output_signals": list(ir.output_signals),
        "input_defaults": [v.default for v in ir.inputs],
        "experiment": dict(ir.experiment),
        "state_sets": [{"pairs": [list(pair) for pair in s.pairs], "levels": [list(rows) for rows in s.levels],
                        "candidates": list(s.candidates), "below": list(s.below), "rank": list(s.rank),
                        "dummies": list(s.dummies)} for s in ir.state_sets],
        "discrete": [n_params, n_params + len(ir.discrete)],
        "relations": [relation_offset(ir), relation_offset(ir) + len(ir.relations)],
        "consistent_linear": ir.consistent_linear,
        "structural": {name: what for name, what in ir.structural},
    }
    return f"METADATA = json.loads({json.dumps(meta)!r})"


MAKE_SYSTEM = '''\
def make_system(source=""):
    """The DAESystem of this model."""
    from dataclasses import replace

    try:
        from mphlang.runtime.system import AssertInfo, DAESystem, EventIndicator, ParameterJacobian, SparsityPattern, StateSet
        from mphlang.runtime.stateselect import realise
    except ImportError:  # a standalone copy written by `mph compile`
        from mphlang_runtime.system import AssertInfo, DAESystem, EventIndicator, ParameterJacobian, SparsityPattern, StateSet
        from mphlang_runtime.stateselect import realise
    meta = METADATA
    n = len(meta["names"])

    def pattern(rc, rows):
        return SparsityPattern(np.array(rc[0], dtype=np.int64), np.array(rc[1], dtype=np.int64), (rows, n))

    state_sets = [StateSet(np.array(s["pairs"], dtype=np.int64).reshape(-1, 2),
                           tuple(np.array(rows, dtype=np.int64) for rows in s["levels"]),
                           np.array(s["candidates"], dtype=np.int64), np.array(s["below"], dtype=np.int64),
                           np.array(s["rank"], dtype=np.int64), np.array(s["dummies"], dtype=np.int64))
                  for s in meta["state_sets"]]

    fixed = np.zeros(n, dtype=bool)
    fixed[meta["fixed"]] = True
    p = param_update(np.array(meta["p"], dtype=float))
    n_init = 0 if init_residual is None else len(init_residual(
        0.0, np.zeros(n), np.zeros(n), p, np.array(meta["input_defaults"], dtype=float)))
    system = DAESystem(
        consistent_linear=bool(meta["consistent_linear"]),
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
        experiment=dict(meta["experiment"]), state_sets=state_sets,
        event_indicators=[EventIndicator(d, loc) for d, loc in INDICATOR_INFO],
        indicators=indicators if INDICATOR_INFO else None,
        asserts=[AssertInfo(m, loc, kind, text) for (m, loc, kind), text in zip(ASSERT_INFO, ASSERT_TEXTS)],
        assert_values=assert_values if ASSERT_INFO else None,
        when_conditions=when_conditions if WHEN_INFO else None, when_actions=list(WHEN_ACTIONS),
        when_info=list(WHEN_INFO), next_time_event=next_time_event, discrete=tuple(meta["discrete"]),
        relations=tuple(meta["relations"]), relation_values=relation_values,
        structural_params=dict(meta.get("structural", {})),
        jac_p=ParameterJacobian(
            param_jacobian, SparsityPattern(np.array(PARAM_JACOBIAN_PATTERN[0], dtype=np.int64),
                                            np.array(PARAM_JACOBIAN_PATTERN[1], dtype=np.int64), (n, len(p))),
            init_param_jacobian, SparsityPattern(np.array(INIT_PARAM_JACOBIAN_PATTERN[0], dtype=np.int64),
                                                 np.array(INIT_PARAM_JACOBIAN_PATTERN[1], dtype=np.int64),
                                                 (n_init, len(p)))),
        delays=DELAYS, delay_values=delay_values, delay_limit=delay_limit,
    )
    simplified = None
    if simplified_residual is not None:  # the model has homotopy(): its simplified system, same layout
        simplified = realise(replace(
            system, residual=simplified_residual, jacobian=simplified_jacobian,
            jac_y_pattern=pattern(SIMPLIFIED_JACOBIAN_Y_PATTERN, n),
            jac_yp_pattern=pattern(SIMPLIFIED_JACOBIAN_YP_PATTERN, n),
            init_residual=simplified_init_residual, init_jacobian=simplified_init_jacobian,
            init_y_pattern=None if init_residual is None else pattern(SIMPLIFIED_INIT_JACOBIAN_Y_PATTERN, n_init),
            init_yp_pattern=None if init_residual is None else pattern(SIMPLIFIED_INIT_JACOBIAN_YP_PATTERN, n_init)))
    system = realise(system)  # with state sets: the rows of the start choice appended to F
    system.simplified = simplified
    return system
'''
"""Appended to every generated module: builds the DAESystem from the functions above."""
