"""User functions: inlined when their algorithm is straight-line, kept as calls otherwise.

A function whose `algorithm` holds only assignments to whole variables and
`if` statements (nested freely) is *inlined*: its body is executed
symbolically on the call's argument expressions, an `if` becoming a
`Piecewise` per assigned variable, so the result stays differentiable for
index reduction. Any other body (`for`, `while`, `return`, subscripted
targets, ...) is *kept*: the call becomes the uninterpreted
`symbolic.function(full_name)(args...)` and the definition goes into
`FlatModel.functions` for code generation. Only the first output is
returned (calls with several outputs are not in the language subset).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import symengine as se

from ..lang import ast
from ..lang.diagnostics import Note
from . import symbolic
from .instantiate import StructuralError
from .lookup import ClassRef, closest


@dataclass(frozen=True)
class FunctionInfo:
    """The interface and body of one user function."""

    cls: ClassRef
    inputs: tuple[ast.Component, ...]
    outputs: tuple[ast.Component, ...]
    locals: tuple[ast.Component, ...]
    statements: tuple[ast.Statement, ...]
    inlinable: bool


_INFOS: dict[int, FunctionInfo] = {}


def function_info(builder, cls: ClassRef) -> FunctionInfo:
    """The inputs, outputs, locals and statements of function `cls` (cached)."""
    if id(cls) in _INFOS and _INFOS[id(cls)].cls is cls:
        return _INFOS[id(cls)]
    info = builder.class_info(cls)
    inputs, outputs, local = [], [], []
    for comp, _owner, _via in info.components:
        target = {"input": inputs, "output": outputs}.get(comp.prefix.causality, local)
        target.append(comp)
    statements = tuple(s for section, _ in info.algorithms for s in section.statements)
    result = FunctionInfo(cls, tuple(inputs), tuple(outputs), tuple(local), statements,
                          all(_inlinable(s) for s in statements))
    _INFOS[id(cls)] = result
    return result


def _inlinable(statement: ast.Statement) -> bool:
    if isinstance(statement, ast.Assignment):
        return len(statement.targets) == 1 and statement.targets[0] is not None \
            and len(statement.targets[0].parts) == 1 and not statement.targets[0].parts[0].subscripts
    if isinstance(statement, ast.IfStatement):
        bodies = [body for _, body in statement.branches] + [statement.else_body]
        return all(_inlinable(s) for body in bodies for s in body)
    return False


def call_function(builder, node: ast.Call, args: list, named: dict, lexical: ClassRef | None,
                  structural: bool = False, kept: dict | None = None):
    """The value of user-function call `node` with converted positional `args`."""
    cls = builder.world.resolve_class_ref(node.func, lexical, node.func.span, quiet=True)
    if cls is None:
        candidates = builder.world.candidates(None, lexical) + sorted(symbolic.BUILTIN_NAMES)
        suggestions = closest(node.func.dotted, candidates)
        notes = (Note(f"did you mean {' or '.join(f'`{s}`' for s in suggestions)}?"),) if suggestions else ()
        raise StructuralError("EN002", f"unknown function `{node.func.dotted}`", node.func.span, notes)
    builder.world.require_supported(cls, node.func.span)
    if cls.restriction != "function":
        raise StructuralError("EN002", f"`{node.func.dotted}` is a {cls.restriction}, not a function", node.span)
    info = function_info(builder, cls)
    if not info.outputs:
        raise StructuralError("EF105", f"function `{cls.full_name}` has no output", node.span)
    env = _bind_arguments(builder, info, node, args, named)
    if info.inlinable:
        _run(builder, info, info.statements, env)
        return _output(info, env, node)
    if structural:
        raise StructuralError("EI005", f"function `{cls.full_name}` cannot be evaluated while flattening "
                              "(its body is not straight-line)", node.span)
    if kept is not None:
        kept[cls.full_name] = cls.cdef
    values = [symbolic.as_number(env[c.name]) for c in info.inputs]
    if any(isinstance(v, np.ndarray) for v in values):
        raise StructuralError("EF105", f"array arguments of the kept function `{cls.full_name}` are not supported",
                              node.span)
    return symbolic.function(cls.full_name)(*values)


def _bind_arguments(builder, info: FunctionInfo, node: ast.Call, args: list, named: dict) -> dict:
    """Inputs from positional and named arguments, then defaults and local bindings in order."""
    if len(args) > len(info.inputs):
        raise StructuralError("EF105", f"`{info.cls.full_name}` takes {len(info.inputs)} input(s), "
                              f"got {len(args)}", node.span)
    env: dict = {comp.name: value for comp, value in zip(info.inputs, args)}
    names = {c.name for c in info.inputs}
    for name, value in named.items():
        if name not in names:
            raise StructuralError("EF105", f"`{info.cls.full_name}` has no input `{name}`", node.span)
        env[name] = value
    for comp in info.inputs + info.outputs + info.locals:
        if comp.name in env:
            continue
        binding = comp.modification.binding if comp.modification is not None else None
        if binding is not None:
            env[comp.name] = _evaluate(builder, info, binding, env, info.cls)
        elif comp in info.inputs:
            raise StructuralError("EF105", f"input `{comp.name}` of `{info.cls.full_name}` is not given",
                                  node.span)
    return env


def _evaluate(builder, info: FunctionInfo, expr: ast.Expr, env: dict, lexical):
    """Convert `expr` with function variables from `env`, other names as package constants."""
    def resolve(ref: ast.ComponentRef):
        name = ref.parts[0].name
        if len(ref.parts) == 1 and name in env:
            value = env[name]
            if ref.parts[0].subscripts:
                return _subscript(builder, info, value, ref, env, lexical)
            return value
        target = builder.locate(ref, None, lexical, {}, lambda e, end: builder._index(e, None, lexical, {}, end))
        return builder.value_of_target(target, ref, f"a name in function `{info.cls.full_name}`")

    def call(node: ast.Call, args, named):
        return call_function(builder, node, args, named, lexical)

    return symbolic.to_symbolic(expr, resolve, call=call)


def _subscript(builder, info, value, ref: ast.ComponentRef, env: dict, lexical):
    if not isinstance(value, np.ndarray):
        raise StructuralError("EF102", f"`{ref.dotted}` is not an array", ref.span)
    index = []
    for sub, size in zip(ref.parts[0].subscripts, value.shape):
        converted = symbolic.to_symbolic(sub, lambda r: _evaluate(builder, info, r, env, lexical), end=size)
        try:
            index.append(int(converted) - 1)
        except (TypeError, RuntimeError) as err:
            raise StructuralError("EF102", "subscripts inside inlined functions must be known integers",
                                  sub.span) from err
    return value[tuple(index)]


def _run(builder, info: FunctionInfo, statements, env: dict) -> None:
    """Execute inlinable statements symbolically, updating `env`."""
    for statement in statements:
        if isinstance(statement, ast.Assignment):
            env[statement.targets[0].parts[0].name] = _evaluate(builder, info, statement.value, env, info.cls)
        else:
            _run_if(builder, info, statement, env)


def _run_if(builder, info: FunctionInfo, statement: ast.IfStatement, env: dict) -> None:
    """Each branch on its own copy of `env`; then every variable becomes a Piecewise over the branches."""
    outcomes = []
    for condition_node, body in statement.branches:
        condition = symbolic.as_condition(_evaluate(builder, info, condition_node, env, info.cls),
                                          condition_node.span)
        if condition == se.false:
            continue
        branch_env = dict(env)
        _run(builder, info, body, branch_env)
        outcomes.append((branch_env, condition))
        if condition == se.true:
            break
    else:
        else_env = dict(env)
        _run(builder, info, statement.else_body, else_env)
        outcomes.append((else_env, se.true))
    names = sorted({name for branch_env, _ in outcomes for name in branch_env})
    for name in names:
        values = [(branch_env.get(name), condition) for branch_env, condition in outcomes]
        if any(v is None for v, _ in values):
            continue  # assigned in some branches only and unset before: stays unset
        if len(values) == 1 or all(_same(v, values[0][0]) for v, _ in values):
            env[name] = values[0][0]
        else:
            env[name] = symbolic.piecewise(values)


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return False
    return a is b or a == b


def _output(info: FunctionInfo, env: dict, node: ast.Call):
    name = info.outputs[0].name
    if name not in env:
        raise StructuralError("EF105", f"output `{name}` of `{info.cls.full_name}` is never assigned", node.span)
    return env[name]
