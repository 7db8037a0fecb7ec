"""A user function kept as code, checked and resolved into a `FlatFunction` while flattening.

`check_function(builder, cls, table)` reads the function's declarations and
statements and rewrites every name so that code generation needs no lookup:

- a reference to an input, output or protected variable, or to an iterator,
  stays as written (its subscripts checked in turn);
- a package constant (`Modelica.Constants.pi`, `K[i]` of a constant array)
  becomes a `constant` variable of the function holding its value as a literal;
- a call names a built-in of `FUNCTION_BUILTINS` or another user function,
  which is checked in turn (recursion is allowed) and called by its full name.

What a function may not do is an `EF107` error at its line (MLS 12.2): assign
an input, use `der`, `pre`, `when`, `time` and the other operators of models.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..lang import ast
from ..lang.diagnostics import Note
from . import astutil
from . import symengine_api as api
from .flat import FlatFunction, FunctionCall, FunctionVariable
from .instantiate import StructuralError
from .lookup import ClassRef, closest

FUNCTION_BUILTINS = frozenset({
    "abs", "sign", "sqrt", "sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
    "exp", "log", "log10", "floor", "ceil", "integer", "div", "mod", "rem", "min", "max", "sum", "product",
    "size", "ndims", "zeros", "ones", "fill", "identity", "transpose", "cross", "outerProduct", "diagonal",
    "skew", "symmetric", "linspace", "cat", "scalar", "vector", "matrix", "array", "noEvent", "smooth", "homotopy",
    "String", "assert", "Integer",
})
"""The built-ins a kept function may call (compiler/funcgen.py prints each)."""

MODEL_ONLY = frozenset({"der", "pre", "edge", "change", "sample", "initial", "terminal", "reinit", "delay",
                        "terminate", "cardinality"})
"""Operators of models that have no meaning inside a function (MLS 12.2)."""


@dataclass
class FunctionTable:
    """The kept functions of one flattening and the call signatures the equations use."""

    functions: dict[str, FlatFunction] = field(default_factory=dict)
    calls: dict[str, FunctionCall] = field(default_factory=dict)


def check_function(builder, cls: ClassRef, table: FunctionTable) -> FlatFunction:
    """The FlatFunction of function `cls`, checked once per flattening (recursive calls allowed)."""
    name = cls.full_name
    if name in table.functions:
        return table.functions[name]
    checker = _Checker(builder, cls, table)
    table.functions[name] = checker.placeholder()  # seen: a recursive call finds it
    table.functions[name] = checker.run()
    return table.functions[name]


def check_statements(builder, lexical: ClassRef, table: FunctionTable, name: str,
                     variables: list[FunctionVariable], statements) -> FlatFunction:
    """A FlatFunction called `name` of these variables and statements, names looked up from class
    `lexical` (the generated function of a model's algorithm section, `compiler/algorithms.py`)."""
    checker = _Checker(builder, lexical, table, name)
    checker.variables = {v.name: v for v in variables}
    body = tuple(checker.statement(s) for s in statements)
    function = FlatFunction(name, tuple(variables) + tuple(checker.constants.values()), body,
                            span=statements[0].span if statements else None)
    table.functions[name] = function
    return function


class _Checker:
    """Checks one function: its variables first, then its statements."""

    def __init__(self, builder, cls: ClassRef, table: FunctionTable, name: str | None = None) -> None:
        self.builder = builder
        self.cls = cls
        self.table = table
        self.name = name or cls.full_name
        self.variables: dict[str, FunctionVariable] = {}
        self.constants: dict[str, FunctionVariable] = {}
        self.iterators: list[str] = []
        self.loops = 0

    def placeholder(self) -> FlatFunction:
        return FlatFunction(self.name, tuple(self._declarations()), span=self._span())

    def _span(self):
        return self.cls.cdef.span if self.cls.cdef is not None else None

    def run(self) -> FlatFunction:
        self.variables = {v.name: v for v in self._declarations()}
        checked = [replace(v, dims=tuple(self.expr(d) if d is not None else None for d in v.dims),
                           default=self.expr(v.default) if v.default is not None else None)
                   for v in self.variables.values()]
        info = self.builder.class_info(self.cls)
        body = tuple(self.statement(s) for section, _ in info.algorithms for s in section.statements)
        derivative, no_derivative = self._derivative()
        return FlatFunction(self.name, tuple(checked) + tuple(self.constants.values()), body,
                            derivative, no_derivative, self._span())

    # ------------------------------------------------------------ declarations

    def _declarations(self) -> list[FunctionVariable]:
        out = []
        for comp, owner, _via in self.builder.class_info(self.cls).components:
            type_cls, base, _mods, prefix, type_dims = self.builder._declared_type(comp, owner)
            if not base.is_builtin:
                raise StructuralError("EF107", f"`{comp.name}` of function `{self.name}` has type "
                                      f"`{type_cls.full_name}`: only Real, Integer, Boolean and String variables "
                                      "are supported in functions", comp.span)
            role = comp.prefix.causality or prefix.causality or "protected"
            dims = tuple(None if isinstance(d, ast.Colon) else d for d in tuple(comp.dims) + tuple(comp.type_dims)
                         + tuple(type_dims))
            binding = comp.modification.binding if comp.modification is not None else None
            out.append(FunctionVariable(comp.name, base.name, role, dims, binding, comp.span))
        return out

    def _derivative(self) -> tuple[str | None, tuple[str, ...]]:
        """`annotation(derivative(noDerivative = x) = f_der)`: the derivative's full name and unseeded inputs."""
        body = self.cls.cdef.body if self.cls.cdef is not None else None
        annotation = getattr(body, "annotation", None)
        for argument in annotation.arguments if annotation is not None else ():
            mod = argument.modification
            if argument.name != ("derivative",) or mod is None or not isinstance(mod.binding, ast.ComponentRef):
                continue
            if any(a.name == ("order",) for a in mod.arguments):
                continue  # derivative(order = 2) = ...: the chain of first derivatives is used instead
            target = self.builder.world.resolve_class_ref(mod.binding, self.cls.parent or self.cls,
                                                          mod.binding.span)
            check_function(self.builder, target, self.table)
            unseeded = tuple(print_name(a.modification.binding) for a in mod.arguments
                             if a.name in (("noDerivative",), ("zeroDerivative",)) and a.modification is not None
                             and isinstance(a.modification.binding, ast.ComponentRef))
            return target.full_name, unseeded
        return None, ()

    # ------------------------------------------------------------ statements

    def statement(self, st):
        handler = getattr(self, "_" + type(st).__name__, None)
        if handler is None:
            raise StructuralError("EF107", f"{type(st).__name__} is not allowed in a function", st.span)
        return handler(st)

    def _Assignment(self, st: ast.Assignment):
        targets = tuple(self._target(t) if t is not None else None for t in st.targets)
        value = self.expr(st.value)
        if len(targets) > 1 and not (isinstance(value, ast.Call) and self._is_user_call(value)):
            raise StructuralError("EF105", "`(a, b) := ...` needs a call of a function with several outputs",
                                  st.span)
        if len(targets) > 1 and len(targets) > len(self.table.functions[value.func.dotted].outputs()):
            raise StructuralError("EF105", f"`{value.func.dotted}` has fewer than {len(targets)} outputs", st.span)
        return replace(st, targets=targets, value=value)

    def _target(self, ref: ast.ComponentRef) -> ast.ComponentRef:
        name = ref.parts[0].name
        variable = self.variables.get(name)
        if len(ref.parts) == 1 and name in self.iterators:
            raise StructuralError("EF107", f"the iterator `{name}` cannot be assigned", ref.span)
        if variable is None or len(ref.parts) > 1:
            return self.expr(ref)  # reports the unknown name
        if variable.role == "input":
            raise StructuralError("EF107", f"`{name}` is an input of `{self.name}` and cannot be "
                                  "assigned (MLS 12.2)", ref.span)
        return self.expr(ref)

    def _CallStatement(self, st: ast.CallStatement):
        return replace(st, call=self.expr(st.call))

    def _IfStatement(self, st: ast.IfStatement):
        branches = tuple((self._condition(c, "if"), self._body(b)) for c, b in st.branches)
        return replace(st, branches=branches, else_body=self._body(st.else_body))

    def _ForStatement(self, st: ast.ForStatement):
        indices = tuple(replace(i, range=self.expr(i.range) if i.range is not None else None) for i in st.indices)
        self.iterators += [i.name for i in indices]
        self.loops += 1
        try:
            body = self._body(st.body)
        finally:
            self.loops -= 1
            del self.iterators[len(self.iterators) - len(indices):]
        return replace(st, indices=indices, body=body)

    def _WhileStatement(self, st: ast.WhileStatement):
        self.loops += 1
        try:
            return replace(st, condition=self._condition(st.condition, "while"), body=self._body(st.body))
        finally:
            self.loops -= 1

    def _condition(self, node, what: str):
        """A checked condition; EF108 when it is plainly no Boolean scalar (MLS 11.2.4, 11.2.5)."""
        kind = self._kind(node)
        if kind not in (None, "Boolean"):
            raise StructuralError("EF108", f"the condition of `{what}` must be a Boolean scalar, not "
                                  f"{'an array' if kind == 'array' else 'a ' + kind}", node.span)
        return self.expr(node)

    def _kind(self, node) -> str | None:
        if isinstance(node, ast.Number):
            return "Integer" if node.is_integer else "Real"
        if isinstance(node, (ast.ArrayConstructor, ast.Matrix, ast.Range)):
            return "array"
        if isinstance(node, ast.BinaryOp) and node.op not in ("and", "or", "<", "<=", ">", ">=", "==", "<>"):
            return "Real"
        if isinstance(node, ast.ComponentRef) and len(node.parts) == 1 and not node.parts[0].subscripts:
            variable = self.variables.get(node.parts[0].name)
            if variable is not None:
                return "array" if variable.dims else variable.type_name
        return None

    def _WhenStatement(self, st):
        raise StructuralError("EF107", "`when` is not allowed in a function (MLS 12.2)", st.span)

    def _Return(self, st):
        return st

    def _Break(self, st):
        if not self.loops:
            raise StructuralError("EF107", "`break` outside of a loop", st.span)
        return st

    def _body(self, statements) -> tuple:
        return tuple(self.statement(s) for s in statements)

    # ------------------------------------------------------------ expressions

    def expr(self, node):
        if isinstance(node, ast.ComponentRef):
            return self._ref(node)
        if isinstance(node, ast.Call):
            return self._call(node)
        if isinstance(node, ast.Comprehension):
            return self._comprehension(node)
        return astutil.map_children(node, self.expr)

    def _ref(self, ref: ast.ComponentRef) -> ast.ComponentRef:
        first = ref.parts[0]
        local = not ref.is_global and (first.name in self.variables or first.name in self.iterators)
        if local and len(ref.parts) > 1:
            raise StructuralError("EF107", f"`{ref.dotted}`: records are not supported in functions", ref.span)
        if local:
            return replace(ref, parts=(self._part(first),))
        if not ref.is_global and len(ref.parts) == 1 and first.name == "time":
            raise StructuralError("EF107", "`time` is not available inside a function (MLS 12.2): pass it as "
                                  "an input", ref.span)
        return self._constant(ref)

    def _part(self, part: ast.RefPart) -> ast.RefPart:
        return replace(part, subscripts=tuple(self.expr(s) for s in part.subscripts))

    def _constant(self, ref: ast.ComponentRef) -> ast.ComponentRef:
        """A package constant as a `constant` variable of the function; its subscripts stay."""
        last = ref.parts[-1]
        bare = replace(ref, parts=ref.parts[:-1] + (replace(last, subscripts=()),))
        key = ("." if ref.is_global else "") + bare.dotted
        if key not in self.constants:
            target = self.builder.locate(bare, None, self.cls, {}, None)
            value = self.builder.value_of_target(target, bare, f"a constant in function `{self.name}`")
            self.constants[key] = _constant_variable(key, value, ref.span)
        return ast.ComponentRef((ast.RefPart(key, tuple(self.expr(s) for s in last.subscripts), span=last.span),),
                                span=ref.span)

    def _comprehension(self, node: ast.Comprehension):
        indices = tuple(replace(i, range=self.expr(i.range) if i.range is not None else None) for i in node.indices)
        self.iterators += [i.name for i in indices]
        try:
            value = self.expr(node.value)
        finally:
            del self.iterators[len(self.iterators) - len(indices):]
        return replace(node, value=value, indices=indices)

    def _call(self, node: ast.Call) -> ast.Call:
        name = node.func.dotted
        plain = not node.func.is_global and len(node.func.parts) == 1
        if plain and name in MODEL_ONLY:
            raise StructuralError("EF107", f"`{name}` is not allowed in a function (MLS 12.2)", node.span)
        args = tuple(self.expr(a) for a in node.args)
        named = tuple(replace(n, value=self._named_value(name, n)) for n in node.named_args)
        if plain and name in FUNCTION_BUILTINS:
            return replace(node, args=args, named_args=named)
        callee = self._callee(node)
        inputs = {v.name for v in callee.inputs()}
        for argument in named:
            if argument.name not in inputs:
                raise StructuralError("EF105", f"`{callee.name}` has no input `{argument.name}`", argument.span)
        if len(args) > len(inputs):
            raise StructuralError("EF105", f"`{callee.name}` takes {len(inputs)} input(s), got {len(args)}",
                                  node.span)
        return ast.Call(ast.ComponentRef((ast.RefPart(callee.name),), span=node.func.span), args, named,
                        span=node.span)

    def _named_value(self, name: str, argument: ast.NamedArg):
        value = argument.value
        if name == "assert" and argument.name == "level" and isinstance(value, ast.ComponentRef):
            level = value.parts[-1].name
            if value.dotted in ("AssertionLevel.warning", "AssertionLevel.error"):
                return ast.String(level, span=value.span)
        return self.expr(value)

    def _callee(self, node: ast.Call) -> FlatFunction:
        world = self.builder.world
        cls = world.resolve_class_ref(node.func, self.cls, node.func.span, quiet=True)
        if cls is None:
            suggestions = closest(node.func.dotted, world.candidates(None, self.cls) + sorted(FUNCTION_BUILTINS))
            notes = (Note(f"did you mean {' or '.join(f'`{s}`' for s in suggestions)}?"),) if suggestions else ()
            raise StructuralError("EN002", f"unknown function `{node.func.dotted}`", node.func.span, notes)
        if cls.restriction != "function":
            raise StructuralError("EN002", f"`{node.func.dotted}` is a {cls.restriction}, not a function", node.span)
        return check_function(self.builder, cls, self.table)

    def _is_user_call(self, call: ast.Call) -> bool:
        return call.func.dotted in self.table.functions


def _constant_variable(name: str, value, span) -> FunctionVariable:
    literal = value_literal(value, span)
    dims = tuple(ast.Number(n, True) for n in np.shape(value)) if isinstance(value, np.ndarray) else ()
    type_name = "String" if isinstance(value, str) else "Real"
    return FunctionVariable(name, type_name, "constant", dims, literal, span)


def value_literal(value, span=None) -> ast.Expr:
    """An AST literal of a value known while flattening (numbers, strings, arrays of them)."""
    if isinstance(value, str):
        return ast.String(value, span=span)
    if isinstance(value, np.ndarray):
        return ast.ArrayConstructor(tuple(value_literal(v, span) for v in value), span=span)
    if api.is_boolean_atom(value):
        return ast.Boolean(api.kind(value) == api.TRUE, span=span)
    literal = astutil.literal(value, span)
    if isinstance(literal, astutil.Bound):
        raise StructuralError("EI005", f"`{value}` is not a constant known while flattening", span)
    return literal


def print_name(ref: ast.ComponentRef) -> str:
    """The dotted name of a reference."""
    return ref.dotted
