"""Algorithm sections of models and blocks (MLS chapter 11), flattened into equations and `when` clauses.

An algorithm section is one block of equations: its outputs are the
variables it assigns (a whole array when one element is assigned), computed
from everything else it reads (MLS 11.1.2). At the start of each execution
an output holds its start value (MLS 11.1.2: continuous ones; see
`initial_value` for discrete ones outside `when`), so a branch that does not
assign it leaves that value.

- The statements outside `when` are *executed symbolically*: assignments in
  order, `if` on a known condition picked and on a time-varying one turned
  into a `Piecewise` per output, `for` over a known range unrolled, `assert`
  guarded by the conditions of the `if`s around it, `terminate` in an `if`
  as a `when` on that condition. Each output then gets one equation
  `v = (its final value)`; the structure stage solves them as any other
  equations, in one BLT block where they depend on each other.
- What cannot be unrolled while flattening (`while`, `break`, `return`, a
  loop over a range that is not a parameter) makes the statements a
  generated function instead (`compiler/funcbody.check_statements`), of the
  variables read and the outputs' initial values; each output element equals
  one element of its result.
- Each `when` statement becomes a `FlatWhen`: the assignments of a branch,
  executed in order, give one action per variable with its final value;
  every branch assigns every variable any branch assigns (MLS 11.2.7.1).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import symengine as se

from ..lang import ast
from . import astutil, symbolic
from . import symengine_api as api
from .flat import FlatEquation, FlatWhen, FunctionCall, FunctionVariable, Origin, OriginKind, WhenAction
from .funcbody import check_statements
from .instantiate import Instance, StructuralError


class NeedsFunction(Exception):
    """A statement the symbolic execution cannot unroll: the section becomes a generated function."""


def flatten_algorithm(fl, section: ast.AlgorithmSection, scope, owner) -> None:
    """Equations (or initial equations), `when` clauses and asserts of one algorithm section."""
    whens = [s for s in section.statements if isinstance(s, ast.WhenStatement)]
    rest = [s for s in section.statements if not isinstance(s, ast.WhenStatement)]
    if whens and section.initial:
        raise StructuralError("EF007", "`when` is not allowed in an initial algorithm (MLS 11.2.7)", whens[0].span)
    when_targets: set[str] = set()
    for statement in whens:
        fl.guarded(lambda st=statement: _when_statement(fl, st, scope, when_targets))
    if not rest:
        return
    outputs = _outputs(fl, rest, scope, when_targets)
    run = _Execution(fl, scope, outputs, section.initial)
    try:
        run.block(rest)
    except NeedsFunction:
        _as_function(fl, section, rest, scope, owner, outputs)
        return
    run.commit(section)


def _outputs(fl, statements, scope, excluded: set[str] = frozenset()) -> dict[str, Instance]:
    """The leaves the statements assign, whole arrays for assigned elements, in order of first assignment;
    a leaf of `excluded` (assigned in a `when` of the same section) is an error."""
    found: dict[str, Instance] = {}
    for ref in _assigned_refs(statements):
        for leaf in _leaves(fl.builder.locate(_widened(ref), scope.path, scope.lexical, scope.loop, None), ref):
            if leaf.path in excluded:
                raise StructuralError("EF007", f"`{leaf.path}` is assigned both inside and outside `when` in one "
                                      "algorithm", ref.span)
            if leaf.variability in ("parameter", "constant"):
                raise StructuralError("EF007", f"`{leaf.path}` is a {leaf.variability} and cannot be assigned "
                                      "in an algorithm", ref.span)
            found.setdefault(leaf.path, leaf)
    return found


def _assigned_refs(statements):
    for st in statements:
        if isinstance(st, ast.Assignment):
            yield from (t for t in st.targets if t is not None)
        elif isinstance(st, ast.IfStatement):
            for _, body in st.branches:
                yield from _assigned_refs(body)
            yield from _assigned_refs(st.else_body)
        elif isinstance(st, (ast.ForStatement, ast.WhileStatement)):
            yield from _assigned_refs(st.body)


def _widened(ref: ast.ComponentRef) -> ast.ComponentRef:
    """`ref` with every subscript replaced by `:` (the whole array it assigns into)."""
    parts = tuple(replace(p, subscripts=tuple(ast.Colon(span=s.span) for s in p.subscripts)) for p in ref.parts)
    return replace(ref, parts=parts)


def _leaves(target, ref) -> list[Instance]:
    """The scalar variables a located target stands for, in array order."""
    items = list(target.flat) if isinstance(target, np.ndarray) else [target]
    leaves = []
    for item in items:
        if not isinstance(item, Instance):
            raise StructuralError("EF007", f"`{ref.dotted}` is not a variable that can be assigned", ref.span)
        leaves += list(item.leaves())
    return leaves


# ---------------------------------------------------------------- the symbolic execution


class _Execution:
    """Statements executed on symbolic values: `env` holds what each output was last assigned."""

    def __init__(self, fl, scope, outputs: dict[str, Instance], initial: bool) -> None:
        self.fl = fl
        self.scope = scope.with_env(self.current)
        self.outputs = outputs
        self.initial = initial
        self.env: dict[str, object] = {}
        self.spans: dict[str, object] = {}
        self.guard = se.true
        """The conditions of the time-varying `if`s around the statement being executed."""
        self.asserts: list = []
        self.whens: list[FlatWhen] = []

    def current(self, leaf: Instance):
        """The value of `leaf` at this point of the algorithm (None: it is no output, its symbol)."""
        if leaf.path in self.env:
            return self.env[leaf.path]
        if leaf.path in self.outputs:
            return initial_value(self.fl, leaf)
        return None

    def value_of(self, leaf: Instance):
        """The value of `leaf` here: what was assigned, its initial value, or its symbol."""
        value = self.current(leaf)
        return symbolic.var(leaf.path) if value is None else value

    def convert(self, expr, scope=None):
        scope = scope or self.scope
        return self.fl.convert(_held_operators(self.fl, expr, scope), scope)

    def commit(self, section: ast.AlgorithmSection) -> None:
        """One equation per output: `v = (its value at the end)`."""
        kind = OriginKind.INITIAL if self.initial else OriginKind.COMPONENT
        target = self.fl.initial if self.initial else self.fl.equations
        origin = Origin(kind, self.scope.path, "algorithm")
        for path, leaf in self.outputs.items():
            symbol = symbolic.var(path)
            value = symbolic.as_number(self.current(leaf))
            target.append(FlatEquation(symbol - value, origin, self.spans.get(path, section.span),
                                       f"{symbol} := {value}", lhs=symbol, rhs=value))
        self.fl.asserts += self.asserts
        self.fl.whens += self.whens

    # ------------------------------------------------------------ statements

    def block(self, statements, scope=None) -> None:
        for statement in statements:
            try:
                self.statement(statement, scope or self.scope)
            except StructuralError as err:
                if err.diagnostic.code == "EI003":  # a subscript or range of variables: run it as code
                    raise NeedsFunction() from None
                raise

    def statement(self, st, scope) -> None:
        if isinstance(st, ast.Assignment):
            self.assign(st, scope)
        elif isinstance(st, ast.IfStatement):
            self.if_statement(st, scope)
        elif isinstance(st, ast.ForStatement):
            self.for_statement(st, scope)
        elif isinstance(st, ast.CallStatement):
            self.call(st, scope)
        elif isinstance(st, ast.Return):
            raise StructuralError("EF007", "`return` is only allowed in a function (MLS 11.2.6)", st.span)
        elif isinstance(st, ast.WhileStatement):
            self.fl.check_condition(st.condition, scope, "while")
            raise NeedsFunction()
        elif isinstance(st, ast.Break):
            raise NeedsFunction()
        else:
            raise StructuralError("EF007", "`when` statements must not be nested in other statements "
                                  "(MLS 11.2.7)", st.span)

    def assign(self, st: ast.Assignment, scope) -> None:
        if len(st.targets) == 1:
            values = [self.convert(st.value, scope)]
        else:
            values = self.fl.call_outputs(_held_operators(self.fl, st.value, scope), scope, len(st.targets),
                                          st.span)
        for target, value in zip(st.targets, values):
            if target is None:
                continue
            located = self.fl.builder.locate(target, scope.path, scope.lexical, scope.loop,
                                             lambda e, end, s=scope: self.fl.builder._index(
                                                 e, s.path, s.lexical, s.loop, end))
            leaves = _leaves(located, target)
            items = list(value.flat) if isinstance(value, np.ndarray) else [value]
            if len(items) != len(leaves):
                raise StructuralError("EF008", f"`{target.dotted}` has {len(leaves)} element(s), the value "
                                      f"{len(items)}", st.span)
            for leaf, item in zip(leaves, items):
                self.env[leaf.path] = symbolic.as_number(item)
                self.spans[leaf.path] = st.span

    def if_statement(self, st: ast.IfStatement, scope) -> None:
        """A known condition picks its branch; time-varying ones merge the branches into Piecewise values."""
        outcomes, outer_env, outer_guard = [], self.env, self.guard
        for condition_node, body in list(st.branches) + [(None, st.else_body)]:
            if condition_node is not None:
                self.fl.check_condition(condition_node, scope, "if")
            self.env, self.guard = outer_env, outer_guard  # every condition sees the values before the `if`
            condition = se.true if condition_node is None else symbolic.as_condition(
                self.convert(condition_node, scope), condition_node.span)
            if condition == se.false:
                continue
            self.env, self.guard = dict(outer_env), se.And(outer_guard, condition)
            self.block(body, scope)
            outcomes.append((self.env, condition))
            if condition == se.true:
                break
        self.env, self.guard = outer_env, outer_guard
        names = [n for n in self.outputs if any(n in env for env, _ in outcomes)]
        for name in names:
            before = self.value_of(self.outputs[name])
            pieces = [(env.get(name, before), condition) for env, condition in outcomes]
            if pieces[-1][1] != se.true:
                pieces.append((before, se.true))
            values = {str(v) for v, _ in pieces}
            self.env[name] = pieces[0][0] if len(values) == 1 else symbolic.piecewise(pieces)

    def for_statement(self, st: ast.ForStatement, scope) -> None:
        def unroll(indices, current):
            if not indices:
                self.block(st.body, current)
                return
            index = indices[0]
            for value in self._range(index, st.body, current):
                unroll(indices[1:], current.with_index(index.name, value))
        unroll(list(st.indices), scope)

    def _range(self, index: ast.ForIndex, body, scope) -> list:
        if index.range is None:
            return list(self.fl._implicit_range(index, body, scope).flat)
        try:
            values = self.fl.tree.evaluate(index.range, scope.path, scope.lexical, scope.loop,
                                           f"the range of `for {index.name}`")
        except StructuralError as err:
            if err.diagnostic.code in ("EI003", "EI007"):
                raise NeedsFunction() from None  # a range of variables: run the loop as generated code
            raise
        if not isinstance(values, np.ndarray):
            raise StructuralError("EF108", f"the range of `for {index.name}` must be a vector, not a scalar",
                                  index.range.span)
        return list(values.flat)

    def call(self, st: ast.CallStatement, scope) -> None:
        name = st.call.func.dotted
        args = list(st.call.args)
        if name == "assert":
            self.asserts.append(self.fl.flat_assert(st.call, scope, st.span, self.guard))
        elif name == "terminate":
            message = symbolic.message_value(self.convert(args[0], scope)) if args else ""
            if self.guard == se.true:
                raise StructuralError("EF007", "`terminate` outside `when` or `if` would end the simulation "
                                      "at once", st.span)
            self.whens.append(FlatWhen(((self.guard, (WhenAction("terminate", message=message, span=st.span),)),),
                                       scope.path, st.span))
        elif name == "reinit":
            raise StructuralError("EF007", "`reinit` is only allowed inside `when`", st.span)
        else:
            self.convert(st.call, scope)  # a function called for nothing: checked, no effect


def initial_value(fl, leaf: Instance):
    """What an output of the statements outside `when` holds when the algorithm starts: its start
    value (0 without one).

    MLS 11.1.2 starts a discrete output at pre(v), a memory kept from event to event. Outside
    `when` a discrete variable here is a function of the continuous variables between events
    (`structure/discrete.py`), where pre(v) = v would make its definition refer to itself; so
    a path that leaves it unassigned gives its start value (assign it on every path, or in a
    `when`, to keep a value)."""
    variable = fl.variables.get(leaf.path)
    start = variable.start if variable is not None else None
    return symbolic.as_number(start) if start is not None else se.Integer(0)


_HELD = ("pre", "edge", "change")

SECTION_MARK = ".algorithm@"
"""Joins the owner's name and the line of an algorithm section into the name of its function."""


def is_section_function(name: str) -> bool:
    """Whether kept function `name` is an algorithm section (not a function the user declared)."""
    return SECTION_MARK in name
"""Operators on a variable itself, not on what the algorithm assigned to it so far."""


def _held_operators(fl, expr, scope):
    """`expr` with `pre(v)`, `edge(b)`, `change(v)` converted on the variables (not their assigned values)."""
    if isinstance(expr, ast.Call) and not expr.func.is_global and expr.func.dotted in _HELD:
        return astutil.Bound(fl.convert(expr, scope.with_env(None)), span=expr.span)
    return astutil.map_children(expr, lambda child: _held_operators(fl, child, scope))


# ---------------------------------------------------------------- when statements


def _when_statement(fl, st: ast.WhenStatement, scope, targets: set[str]) -> None:
    """A `when` statement as a FlatWhen; every branch assigns the union of the branches' variables."""
    branches = []
    for condition_node, body in st.branches:
        run = _WhenExecution(fl, scope)
        run.block(body, scope)
        branches += [(condition, run) for condition in fl.when_conditions(condition_node, scope)]
    assigned = list(dict.fromkeys(path for _, run in branches for path in run.env))
    twice = targets & set(assigned)
    if twice:
        raise StructuralError("EF007", f"`{sorted(twice)[0]}` is assigned in two `when` statements of one "
                              "algorithm", st.span)
    targets.update(assigned)
    for run in dict.fromkeys(run for _, run in branches):  # a vector condition shares its run
        fl.asserts += run.asserts
    flat_branches = tuple((condition, run.actions(assigned)) for condition, run in branches)
    fl.whens.append(FlatWhen(flat_branches, scope.path, st.span))


class _WhenExecution(_Execution):
    """The body of one `when` branch: assignments become actions, reads see earlier assignments."""

    def __init__(self, fl, scope) -> None:
        super().__init__(fl, scope, {}, False)
        self.reinits: list[WhenAction] = []
        self.terminations: list[WhenAction] = []

    def current(self, leaf: Instance):
        return self.env.get(leaf.path)

    def statement(self, st, scope) -> None:
        if isinstance(st, ast.CallStatement) and st.call.func.dotted in ("reinit", "terminate"):
            self._event_call(st, scope)
        elif isinstance(st, (ast.WhileStatement, ast.Break, ast.Return)):
            raise StructuralError("EF007", "`while`, `break` and `return` are not supported inside `when` "
                                  "(`return` only in functions)", st.span)
        elif isinstance(st, ast.IfStatement):
            self.outputs = {**self.outputs, **_outputs(self.fl, [st], scope)}
            super().statement(st, scope)
        else:
            super().statement(st, scope)

    def _event_call(self, st: ast.CallStatement, scope) -> None:
        args = st.call.args
        if self.guard != se.true:
            raise StructuralError("EF007", f"`{st.call.func.dotted}` inside an `if` within `when` is not "
                                  "supported", st.span)
        if st.call.func.dotted == "terminate":
            message = symbolic.message_value(self.convert(args[0], scope)) if args else ""
            self.terminations.append(WhenAction("terminate", message=message, span=st.span))
            return
        if len(args) != 2:
            raise StructuralError("EF007", "`reinit` takes a variable and a value", st.span)
        target = self.fl.convert(args[0], scope.with_env(None))
        if not api.is_symbol(target):
            raise StructuralError("EF007", "`reinit` needs a variable", st.span)
        value = symbolic.as_number(self.convert(args[1], scope))
        self.reinits.append(WhenAction("reinit", target.name, value, span=st.span))

    def actions(self, assigned: list[str]) -> tuple[WhenAction, ...]:
        """Every variable of `assigned` gets its final value (unassigned ones keep theirs)."""
        out = []
        for path in assigned:
            value = self.env.get(path, symbolic.pre(symbolic.var(path)))
            out.append(WhenAction("assign", path, value, span=self.spans.get(path)))
        return tuple(out + self.reinits + self.terminations)


# ---------------------------------------------------------------- the generated-function path


def _as_function(fl, section, statements, scope, owner, outputs: dict[str, Instance]) -> None:
    """The statements as a generated function of what they read and the outputs' initial values;
    one equation per output element: it equals its element of the function's result."""
    names = _Renamer(fl, scope)
    body = tuple(names.statement(s) for s in statements)
    variables, flat_args, shapes, results = [], [], [], []
    for name, (leaves, shape) in names.found.items():
        type_name = leaves[0].cls.name if leaves else "Real"
        dims = tuple(ast.Number(n, True) for n in shape)
        if leaves and all(leaf.path in outputs for leaf in leaves):
            variables.append(FunctionVariable(name + "$start", type_name, "input", dims))
            variables.append(FunctionVariable(name, type_name, "output", dims,
                                              ast.ComponentRef((ast.RefPart(name + "$start"),))))
            flat_args += [initial_value(fl, leaf) for leaf in leaves]
            results.append((shape, leaves))
        else:
            variables.append(FunctionVariable(name, type_name, "input", dims))
            flat_args += [symbolic.var(leaf.path) for leaf in leaves] if leaves else [symbolic.TIME]
        shapes.append(tuple(shape))
    function_name = f"{owner.full_name}{SECTION_MARK}{section.span.line if section.span else 0}"
    function = check_statements(fl.builder, owner, fl.kept, function_name, variables, body)
    key = symbolic.kept_call_key(function.name, shapes)
    fl.kept.calls[key] = FunctionCall(function.name, tuple(shapes), tuple(shape for shape, _ in results))
    apply = symbolic.function(key)
    target = fl.initial if section.initial else fl.equations
    origin = Origin(OriginKind.INITIAL if section.initial else OriginKind.COMPONENT, scope.path, "algorithm")
    leaves = [leaf for _, group in results for leaf in group]
    for k, leaf in enumerate(leaves):
        symbol, value = symbolic.var(leaf.path), apply(se.Integer(k), *flat_args)
        target.append(FlatEquation(symbol - value, origin, section.span, f"{symbol} := {value}",
                                   lhs=symbol, rhs=value))


class _Renamer:
    """Rewrites the instance variables a statement list names into local names of a function."""

    def __init__(self, fl, scope) -> None:
        self.fl = fl
        self.scope = scope
        self.found: dict[str, tuple[list[Instance], tuple[int, ...]]] = {}
        self.iterators: list[str] = []

    def statement(self, st):
        if isinstance(st, ast.ForStatement):
            indices = tuple(replace(i, range=self.expr(i.range) if i.range is not None else None)
                            for i in st.indices)
            self.iterators += [i.name for i in indices]
            body = tuple(self.statement(s) for s in st.body)
            del self.iterators[len(self.iterators) - len(indices):]
            return replace(st, indices=indices, body=body)
        if isinstance(st, ast.Assignment):
            return replace(st, targets=tuple(self.expr(t) if t is not None else None for t in st.targets),
                           value=self.expr(st.value))
        return astutil.map_children(st, self._child)

    def _child(self, node):
        if isinstance(node, (ast.ForStatement, ast.Assignment, ast.IfStatement, ast.WhileStatement)):
            return self.statement(node)
        return self.expr(node)

    def expr(self, node):
        if isinstance(node, ast.ComponentRef):
            return self._ref(node)
        if isinstance(node, ast.Call):
            return replace(node, args=tuple(self.expr(a) for a in node.args),
                           named_args=tuple(replace(n, value=self.expr(n.value)) for n in node.named_args))
        if isinstance(node, ast.Comprehension):
            self.iterators += [i.name for i in node.indices]
            try:
                return astutil.map_children(node, self.expr)
            finally:
                del self.iterators[len(self.iterators) - len(node.indices):]
        if isinstance(node, ast.Node):
            return astutil.map_children(node, self.expr)
        return node

    def _ref(self, ref: ast.ComponentRef):
        first = ref.parts[0]
        if not ref.is_global and len(ref.parts) == 1 and first.name in self.iterators:
            return ref
        if not ref.is_global and len(ref.parts) == 1 and first.name == "time" and not first.subscripts:
            self.found.setdefault("time", ([], ()))
            return ref
        scope = self.scope
        try:
            located = self.fl.builder.locate(_widened(ref), scope.path, scope.lexical, scope.loop, None)
        except StructuralError:
            return ref  # a package constant or an unknown name: the function checker decides
        if not (isinstance(located, Instance) or isinstance(located, np.ndarray)):
            return ref
        if any(p.subscripts for p in ref.parts[:-1]):
            raise StructuralError("EF007", f"`{ref.dotted}`: subscripts before the last part of a name are not "
                                  "supported in an algorithm with `while` loops", ref.span)
        name = ".".join(p.name for p in ref.parts)
        if name not in self.found:
            leaves = _leaves(located, ref)
            shape = located.dims if isinstance(located, Instance) else located.shape
            self.found[name] = (leaves, tuple(shape))
        last = ref.parts[-1]
        return ast.ComponentRef((ast.RefPart(name, tuple(self.expr(s) for s in last.subscripts), span=last.span),),
                                span=ref.span)
