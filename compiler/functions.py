"""User functions: inlined when their algorithm is straight-line, kept as code otherwise.

A function whose `algorithm` holds only assignments to whole variables and
`if` statements (nested freely) is *inlined*: its body is executed
symbolically on the call's argument expressions, an `if` becoming a
`Piecewise` per assigned variable, so the result stays differentiable for
index reduction. Any other body (`for`, `while`, `return`, subscripted
targets, several outputs assigned together, ...) is *kept*: the function is
checked into a `FlatFunction` (`compiler/funcbody.py`) for code generation,
and each element of its outputs becomes the uninterpreted application
`<key>(k, flat arguments...)` of its call signature (`flat.FunctionCall`;
`symbolic.kept_call_key`). `call_outputs` gives every output of a call, for
`(a, b) = f(x)`; `call_function` the first one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import symengine as se

from ..lang import ast
from ..lang.diagnostics import Note
from . import symbolic
from .flat import FunctionCall
from .funcbody import MODEL_ONLY, FunctionTable, check_function
from .funcgen import run_now
from .depth import DepthMeter
from .instantiate import StructuralError
from .lookup import ClassRef, closest
from .records import RECORD_KINDS, field_of
from .symbolic import RecordValue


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
    for comp, owner, _via in info.components:
        causality = comp.prefix.causality or builder._declared_type(comp, owner)[3].causality  # `type In = input Real`
        target = {"input": inputs, "output": outputs}.get(causality, local)
        target.append(comp)
    statements = tuple(s for section, _ in info.algorithms for s in section.statements)
    _check_model_only(statements, {c.name for c in inputs + outputs + local})
    result = FunctionInfo(cls, tuple(inputs), tuple(outputs), tuple(local), statements,
                          all(_inlinable(s) for s in statements))
    _INFOS[id(cls)] = result
    return result


def _check_model_only(statements, variables: set[str]) -> None:
    """EF107 at the first use of `time` or of a model operator (`der`, `pre`, ...) in a function's
    algorithm: a function is a mathematical mapping of its inputs (MLS 12.2), inlined or not."""
    for node in (n for statement in statements for n in ast.descendants(statement)):
        if isinstance(node, ast.ComponentRef) and not node.is_global and len(node.parts) == 1 \
                and node.parts[0].name == "time" and "time" not in variables:
            raise StructuralError("EF107", "`time` is not available inside a function (MLS 12.2): pass it as "
                                  "an input", node.span)
        if isinstance(node, ast.Call) and not node.func.is_global and len(node.func.parts) == 1 \
                and node.func.parts[0].name in MODEL_ONLY:
            raise StructuralError("EF107", f"`{node.func.parts[0].name}` is not allowed in a function (MLS 12.2)",
                                  node.span)


def _inlinable(statement: ast.Statement) -> bool:
    if isinstance(statement, ast.Assignment):  # a whole variable, or a field of a record (`r.a := x`)
        return len(statement.targets) == 1 and statement.targets[0] is not None \
            and not any(part.subscripts for part in statement.targets[0].parts)
    if isinstance(statement, ast.IfStatement):
        bodies = [body for _, body in statement.branches] + [statement.else_body]
        return all(_inlinable(s) for body in bodies for s in body)
    return False


def call_function(builder, node: ast.Call, args: list, named: dict, lexical: ClassRef | None,
                  structural: bool = False, kept: FunctionTable | None = None, scope: str | None = None):
    """The value of user-function call `node` with converted positional `args`: its first output.
    `scope`: the instance the call is written in (its redeclared packages name other functions)."""
    return call_outputs(builder, node, args, named, lexical, structural, kept, wanted=1, scope=scope)[0]


def call_outputs(builder, node: ast.Call, args: list, named: dict, lexical: ClassRef | None,
                 structural: bool = False, kept: FunctionTable | None = None, wanted: int = 1,
                 scope: str | None = None) -> list:
    """The values of the first `wanted` outputs of user-function call `node`."""
    cls = _called_class(builder, node, lexical, scope)
    if cls.restriction in RECORD_KINDS:
        if wanted > 1:
            raise StructuralError("EF105", f"the record constructor `{cls.full_name}` has one output", node.span)
        return [record_constructor(builder, cls, node, args, named)]
    info = _called_function(builder, node, lexical, scope)
    if len(info.outputs) < wanted:
        raise StructuralError("EF105", f"`{info.cls.full_name}` has {len(info.outputs)} output(s), "
                              f"{wanted} are asked for", node.span)
    env = _bind_arguments(builder, info, node, args, named, kept)
    if info.inlinable:
        _run(builder, info, info.statements, env, kept)
        return [_checked_depth(_output(info, env, node, k), info.cls, node) for k in range(wanted)]
    if structural:
        return _outputs_now(builder, info, node, env)[:wanted]
    if kept is None:
        raise StructuralError("EF105", f"function `{info.cls.full_name}` cannot be called here (its body is "
                              "not straight-line, so it is not inlined)", node.span)
    return kept_outputs(builder, info, node, env, kept)[:wanted]


def record_constructor(builder, cls: ClassRef, node: ast.Call, args: list, named: dict) -> RecordValue:
    """`R(a = 1, b = 2)`: the record value whose fields are the arguments, positional in declaration
    order, then the fields' own bindings (MLS 12.6: the constructor's inputs are the record's
    public fields that are not constants; the others keep their bindings)."""
    components = [comp for comp, _owner, _via in builder.class_info(cls).components]
    settable = tuple(c for c in components if not c.protected and c.prefix.variability != "constant")
    fixed = tuple(c for c in components if c not in settable)
    info = FunctionInfo(cls, settable, (), fixed, (), True)
    env = _bind_arguments(builder, info, node, args, named, None)
    return RecordValue(cls.full_name, {c.name: env[c.name] for c in components if c.name in env},
                       frozenset(c.name for c in components if c.prefix.variability == "constant"))


def _called_class(builder, node: ast.Call, lexical: ClassRef | None, scope: str | None = None) -> ClassRef:
    """The class a call names (a function or a record), EN002 when there is none."""
    cls = builder.class_seen_from(node.func, scope, lexical)
    if cls is None and len(node.func.parts) > 1 and not node.func.is_global:
        cls = _through_component(builder, node.func, lexical)
    if cls is None:
        candidates = builder.world.candidates(None, lexical) + sorted(symbolic.BUILTIN_NAMES)
        suggestions = closest(node.func.dotted, candidates)
        notes = (Note(f"did you mean {' or '.join(f'`{s}`' for s in suggestions)}?"),) if suggestions else ()
        raise StructuralError("EN002", f"unknown function `{node.func.dotted}`", node.func.span, notes)
    return cls


def _through_component(builder, ref: ast.ComponentRef, lexical: ClassRef | None) -> ClassRef | None:
    """`a.f(x)`, `a.B.C.f(x)`: a function named through a component, looked up in the component's
    class (MLS 5.3.2: the component is a scalar, and every later part names a class)."""
    found = builder.world.lookup_first(ref.parts[0].name, lexical)
    if found is None or found.component is None:
        return None
    comp = found.component
    if comp.dims or comp.type_dims or ref.parts[0].subscripts:
        raise StructuralError("EN002", f"`{ref.dotted}`: a function is named through a scalar component only, "
                              f"and `{comp.name}` is an array (MLS 5.3.2)", ref.span)
    if comp.condition is not None:
        raise StructuralError("EI032", f"`{comp.name}` is a conditional component: it cannot be used to look up "
                              f"`{ref.dotted}` (MLS 4.4.5)", ref.span)
    cls = builder.world.resolve_class_ref(comp.type_name, found.owner, comp.type_name.span, quiet=True)
    if cls is None:
        return None
    cls = builder.resolve_type(cls, ref.span)[0]
    for part in ref.parts[1:]:
        member = builder.world.member(cls, part.name)
        if member is None or member.cls is None or part.subscripts:
            return None  # a component after the first part: not a function name (MLS 5.3.2)
        if member.cls.cdef is not None and member.cls.cdef.protected:
            raise StructuralError("EN006", f"`{part.name}` is protected in `{cls.full_name}`: it can be used only "
                                  "inside that class (MLS §4.1)", ref.span)
        cls = member.cls
    return cls


def _called_function(builder, node: ast.Call, lexical: ClassRef | None, scope: str | None = None) -> FunctionInfo:
    cls = _called_class(builder, node, lexical, scope)
    if cls.cdef is not None and isinstance(cls.cdef.body, ast.ShortClassBody) and cls.restriction == "function":
        base, mods, _prefix, dims = builder.resolve_type(cls, node.span)
        if not mods and not dims and base.restriction == "function":
            cls = base  # `function f1 = f2;`: f1 is f2
    builder.world.require_supported(cls, node.func.span)
    if cls.restriction != "function":
        raise StructuralError("EN002", f"`{node.func.dotted}` is a {cls.restriction}, not a function", node.span)
    info = function_info(builder, cls)
    if not info.outputs:
        raise StructuralError("EF105", f"function `{cls.full_name}` has no output", node.span)
    return info


def kept_outputs(builder, info: FunctionInfo, node: ast.Call, env: dict, kept: FunctionTable) -> list:
    """Every output of a call of a kept function: arrays of `<key>(k, flat args...)` applications."""
    function = check_function(builder, info.cls, kept)
    values = [symbolic.as_number(env[c.name]) for c in info.inputs]
    for comp, value, variable in zip(info.inputs, values, function.inputs()):
        if isinstance(value, str):
            raise StructuralError("EF105", f"String input `{comp.name}` of the kept function "
                                  f"`{info.cls.full_name}` is not supported", node.span)
        if np.ndim(value) != len(variable.dims):
            raise StructuralError("EF105", f"input `{comp.name}` of `{info.cls.full_name}` has {len(variable.dims)} "
                                  f"dimension(s), the argument {np.ndim(value)}", node.span)
    shapes = tuple(tuple(np.shape(v)) for v in values)
    outputs = tuple(_output_shape(builder, info, comp, env, node) for comp in info.outputs)
    key = symbolic.kept_call_key(function.name, shapes)
    kept.calls[key] = FunctionCall(function.name, shapes, outputs)
    flat_args = [a for v in values for a in (v.flat if isinstance(v, np.ndarray) else [v])]
    apply, results, k = symbolic.function(key), [], 0
    for shape in outputs:
        size = int(np.prod(shape)) if shape else 1
        elements = [apply(se.Integer(k + i), *flat_args) for i in range(size)]
        k += size
        results.append(np.array(elements, dtype=object).reshape(shape) if shape else elements[0])
    return results


def _outputs_now(builder, info: FunctionInfo, node: ast.Call, env: dict) -> list:
    """The outputs of a kept function evaluated while flattening (its arguments must be known numbers)."""
    table = FunctionTable()
    function = check_function(builder, info.cls, table)
    args = [_numeric(env[v.name], v.type_name, node) for v in function.inputs()]
    try:
        results = run_now(table.functions, function.name, args)
    except (ValueError, ArithmeticError, IndexError, TypeError) as exc:
        raise StructuralError("EI005", f"evaluating `{function.name}` while flattening failed: {exc}",
                              node.span) from None
    return [_symbolic(value, v.type_name) for value, v in zip(results, function.outputs())]


def _numeric(value, type_name: str, node: ast.Call):
    """A known argument as a Python number or numpy array of the input's type."""
    try:
        array = np.array(symbolic.as_number(value), dtype=float)
    except (TypeError, RuntimeError) as err:
        raise StructuralError("EI003", f"the arguments of `{node.func.dotted}` must be known while flattening "
                              f"here, got `{value}`", node.span) from err
    if type_name in ("Integer", "Boolean"):
        array = array.astype(np.int64 if type_name == "Integer" else bool)
    return array if array.ndim else array.item()


def _symbolic(value, type_name: str):
    """A computed output as a symengine number (or object array of them)."""
    if np.ndim(value):
        return symbolic._elementwise(lambda v: _symbolic(v, type_name), np.asarray(value, dtype=object))
    if type_name in ("Integer", "Boolean"):
        return symbolic.number(int(value) if type_name == "Integer" else bool(value))
    return symbolic.number(float(value))


def _output_shape(builder, info: FunctionInfo, comp: ast.Component, env: dict, node: ast.Call) -> tuple:
    """The sizes of output `comp` at this call (its declared sizes evaluated with the arguments)."""
    shape = []
    for dim in tuple(comp.dims) + tuple(comp.type_dims):
        if isinstance(dim, ast.Colon):
            raise StructuralError("EF105", f"output `{comp.name}` of `{info.cls.full_name}` has a `:` size; a "
                                  "call in an equation needs sizes known from the arguments", node.span)
        value = _evaluate(builder, info, dim, env, info.cls, None)
        try:
            shape.append(int(value))
        except (TypeError, RuntimeError) as err:
            raise StructuralError("EF105", f"the size of output `{comp.name}` of `{info.cls.full_name}` is not "
                                  f"known while flattening (`{value}`)", node.span) from err
    return tuple(shape)


def _bind_arguments(builder, info: FunctionInfo, node: ast.Call, args: list, named: dict, kept) -> dict:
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
            env[comp.name] = _evaluate(builder, info, binding, env, info.cls, kept)
        elif comp in info.inputs:
            raise StructuralError("EF105", f"input `{comp.name}` of `{info.cls.full_name}` is not given",
                                  node.span)
    return env


def _evaluate(builder, info: FunctionInfo, expr: ast.Expr, env: dict, lexical, kept):
    """Convert `expr` with function variables from `env`, other names as package constants."""
    def resolve(ref: ast.ComponentRef):
        name = ref.parts[0].name
        if len(ref.parts) == 1 and name in env:
            value = env[name]
            if ref.parts[0].subscripts:
                return _subscript(builder, info, value, ref, env, lexical, kept)
            return value
        if name in env and isinstance(env[name], RecordValue) and not ref.parts[0].subscripts:
            value = env[name]  # `r.a.b`, `r.T[1, 2]` of a record input
            for part in ref.parts[1:]:
                value = field_of(value, part.name, ref.span)
                if part.subscripts:
                    value = _subscript(builder, info, value, ref, env, lexical, kept, part.subscripts)
            return value
        target = builder.locate(ref, None, lexical, {}, lambda e, end: builder._index(e, None, lexical, {}, end))
        return builder.value_of_target(target, ref, f"a name in function `{info.cls.full_name}`")

    def call(node: ast.Call, args, named):
        return call_function(builder, node, args, named, lexical, kept=kept)

    return symbolic.to_symbolic(expr, resolve, call=call)


def _subscript(builder, info, value, ref: ast.ComponentRef, env: dict, lexical, kept, subscripts=None):
    if not isinstance(value, np.ndarray):
        raise StructuralError("EF102", f"`{ref.dotted}` is not an array", ref.span)
    index = []
    for sub, size in zip(subscripts if subscripts is not None else ref.parts[0].subscripts, value.shape):
        converted = symbolic.to_symbolic(sub, lambda r: _evaluate(builder, info, r, env, lexical, kept), end=size)
        try:
            index.append(int(converted) - 1)
        except (TypeError, RuntimeError) as err:
            raise StructuralError("EF102", "subscripts inside inlined functions must be known integers",
                                  sub.span) from err
    return value[tuple(index)]


def _run(builder, info: FunctionInfo, statements, env: dict, kept) -> None:
    """Execute inlinable statements symbolically, updating `env`."""
    for statement in statements:
        if isinstance(statement, ast.Assignment):
            target = statement.targets[0]
            if any(c.name == target.parts[0].name for c in info.inputs):
                raise StructuralError("EF107", f"`{target.dotted}` is an input of `{info.cls.full_name}` and "
                                      "cannot be assigned (MLS 12.2)", target.span)
            value = _evaluate(builder, info, statement.value, env, info.cls, kept)
            if len(target.parts) > 1:
                value = _with_field(builder, info, env, target, value)
            env[target.parts[0].name] = value
        else:
            _run_if(builder, info, statement, env, kept)


def _with_field(builder, info: FunctionInfo, env: dict, target: ast.ComponentRef, value) -> RecordValue:
    """The record variable `target.parts[0]` with field `target.parts[1:]` set to `value` (a record
    not assigned before starts from its fields' declared values)."""
    name = target.parts[0].name
    record = env.get(name)
    if record is None:
        record = _record_start(builder, info, name, target)
    if not isinstance(record, RecordValue):
        raise StructuralError("EF102", f"`{name}` is not a record: `{target.dotted}` cannot be assigned",
                              target.span)
    return _replace_field(record, [p.name for p in target.parts[1:]], value, target)


def _replace_field(record: RecordValue, path: list[str], value, target: ast.ComponentRef) -> RecordValue:
    head = path[0]
    if head not in record.fields and head not in record.declared:
        raise StructuralError("EF102", f"the record `{record.type_name}` has no field `{head}`", target.span)
    if len(path) > 1:
        inner = record.fields.get(head)
        if not isinstance(inner, RecordValue):
            raise StructuralError("EF102", f"`{head}` of `{target.parts[0].name}` is not a record", target.span)
        value = _replace_field(inner, path[1:], value, target)
    fields = dict(record.fields)
    fields[head] = value
    return RecordValue(record.type_name, fields, record.constants, record.declared)


def _record_start(builder, info: FunctionInfo, name: str, target: ast.ComponentRef) -> RecordValue:
    """The value of record variable `name` of the function before any assignment: its fields' bindings."""
    comp = next((c for c in info.outputs + info.locals if c.name == name), None)
    cls = builder.world.resolve_class_ref(comp.type_name, info.cls, comp.type_name.span) if comp is not None else None
    if cls is None or cls.restriction not in RECORD_KINDS:
        raise StructuralError("EF102", f"`{name}` is not a record: `{target.dotted}` cannot be assigned", target.span)
    components = [c for c, _owner, _via in builder.class_info(cls).components]
    values: dict = {}
    for field in components:
        binding = field.modification.binding if field.modification is not None else None
        if binding is not None:
            values[field.name] = _evaluate(builder, FunctionInfo(cls, (), (), tuple(components), (), True),
                                           binding, values, cls, None)
    return RecordValue(cls.full_name, values,
                       frozenset(c.name for c in components if c.prefix.variability == "constant"),
                       tuple(c.name for c in components))


def _run_if(builder, info: FunctionInfo, statement: ast.IfStatement, env: dict, kept) -> None:
    """Each branch on its own copy of `env`; then every variable becomes a Piecewise over the branches."""
    outcomes = []
    for condition_node, body in statement.branches:
        condition = symbolic.as_condition(_evaluate(builder, info, condition_node, env, info.cls, kept),
                                          condition_node.span)
        if condition == se.false:
            continue
        branch_env = dict(env)
        _run(builder, info, body, branch_env, kept)
        outcomes.append((branch_env, condition))
        if condition == se.true:
            break
    else:
        else_env = dict(env)
        _run(builder, info, statement.else_body, else_env, kept)
        outcomes.append((else_env, se.true))
    names = sorted({name for branch_env, _ in outcomes for name in branch_env})
    for name in names:
        values = [(branch_env.get(name), condition) for branch_env, condition in outcomes]
        if any(v is None for v, _ in values):
            continue  # assigned in some branches only and unset before: stays unset
        env[name] = _merged(values)


def _merged(values: list):
    """One value from the (value, condition) pairs of the branches of an `if`: a Piecewise, field by
    field for records (a field missing in some branch stays unset)."""
    if len(values) == 1 or all(_same(v, values[0][0]) for v, _ in values):
        return values[0][0]
    first = values[0][0]
    if isinstance(first, RecordValue) and all(isinstance(v, RecordValue) for v, _ in values):
        fields = {name: _merged([(v.fields[name], c) for v, c in values]) for name in first.fields
                  if all(name in v.fields for v, _ in values)}
        return RecordValue(first.type_name, fields, first.constants, first.declared)
    return symbolic.piecewise(values)


def _same(a, b) -> bool:
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return False
    return a is b or a == b


_DEPTHS = DepthMeter()


def _checked_depth(value, cls: ClassRef, node: ast.Call):
    """`value`, unless inlining made it deeper or larger than the limits (EI014)."""
    excess = _DEPTHS.exceeds(value)
    if excess is None:
        return value
    measure, most = excess
    what = f"nested more than {most:,} levels deep" if measure == "depth" else f"more than {most:,} terms large"
    raise StructuralError("EI014", f"the inlined value of `{cls.full_name}(...)` is {what}", node.span,
                          (Note("nested calls multiply the function's body; compute the inner calls into "
                                f"variables, or raise MPH_MAX_EXPRESSION_{measure.upper()}"),))


def _output(info: FunctionInfo, env: dict, node: ast.Call, k: int = 0):
    name = info.outputs[k].name
    dims = info.outputs[k].dims + info.outputs[k].type_dims
    if name not in env and any(isinstance(d, ast.Number) and d.value == 0 for d in dims):
        return np.empty(0, dtype=object)  # `output Real residue[0]`: nothing to assign
    if name not in env:
        raise StructuralError("EF105", f"output `{name}` of `{info.cls.full_name}` is never assigned", node.span)
    value = env[name]
    if isinstance(value, RecordValue) and value.declared:  # built field by field: complete, in order
        missing = [f for f in value.declared if f not in value.fields]
        if missing:
            raise StructuralError("EF105", f"field `{missing[0]}` of output `{name}` of `{info.cls.full_name}` is "
                                  "never assigned", node.span)
        value = RecordValue(value.type_name, {f: value.fields[f] for f in value.declared}, value.constants)
    return value
